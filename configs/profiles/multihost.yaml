# Two hosts: `robot` runs the MuJoCo Panda (a real arm's driver in its place), perception, the
# controller and the recorder; `compute` runs the policy. Each host's supervisor runs an
# in-process Zenoh router; its nodes are clients of it on loopback. The compute router connects
# to the robot's over TCP with usrpwd credentials, and the robot's access control lets remote
# sessions do only what their role needs: nobody remote can put on the command keys or the sim's.
#   robot host:    gadp run configs/profiles/multihost.yaml --host robot --episodes 1
#   compute host:  gadp run configs/profiles/multihost.yaml --host compute
#   operator:      gadp gripper set G3 --profile configs/profiles/multihost.yaml --host operator
# Passwords come from the environment (GADP_*_PASSWORD); the credential dictionary (`user:password`
# lines) from the file named by GADP_ZENOH_USERS. A router that has usrpwd set demands credentials
# from every session, its own host's nodes too, so these present them (node_auth). The addresses are those of
# `scripts/netns.sh up` (the test hosts); change them to your hosts'.
version: 1
name: multihost
namespace: gadp
gripper: G0
checkpoint: ../../models/policy/cpu.safetensors
ggcnn: ../../models/ggcnn/ggcnn.safetensors
zenoh:
  robot:
    mode: router
    listen: ["tcp/10.77.0.2:7447", "tcp/127.0.0.1:7450"]
    multicast_scouting: false
    lease_ms: 1000
    auth: {dictionary_file: "${GADP_ZENOH_USERS}"}
    node_connect: ["tcp/127.0.0.1:7450"]
    node_auth: {user: robot, password_env: GADP_ROBOT_PASSWORD}
    access_control:
      enabled: true
      default_permission: deny
      rules:
        - {id: local_all, permission: allow, flows: [ingress, egress], key_exprs: ["gadp/**"],
           messages: [put, delete, declare_subscriber, query, declare_queryable, reply, liveliness_token, declare_liveliness_subscriber, liveliness_query]}
        - {id: chunks_in, permission: allow, flows: [ingress], messages: [put], key_exprs: ["gadp/*/policy/**"]}
        - {id: chunks_route, permission: allow, flows: [egress], messages: [declare_subscriber], key_exprs: ["gadp/*/policy/**"]}
        - {id: observe_subscribe, permission: allow, flows: [ingress], messages: [declare_subscriber],
           key_exprs: ["gadp/*/perception/**", "gadp/*/controller/status", "gadp/*/gripper/mounted", "gadp/*/obstacles/held"]}
        - {id: observe_data, permission: allow, flows: [egress], messages: [put],
           key_exprs: ["gadp/*/perception/**", "gadp/*/controller/status", "gadp/*/gripper/mounted", "gadp/*/obstacles/held"]}
        - {id: alive, permission: allow, flows: [ingress, egress], key_exprs: ["gadp/*/alive/**"],
           messages: [liveliness_token, declare_liveliness_subscriber, liveliness_query, reply]}
        - {id: gripper_set, permission: allow, flows: [ingress, egress], messages: [query, declare_queryable, reply], key_exprs: ["gadp/*/gripper/set"]}
        - {id: obstacles_set, permission: allow, flows: [ingress, egress], messages: [query, declare_queryable, reply], key_exprs: ["gadp/*/obstacles/set"]}
        - {id: watch_chunks, permission: allow, flows: [ingress], messages: [declare_subscriber], key_exprs: ["gadp/*/policy/**"]}
        - {id: watch_chunks_data, permission: allow, flows: [egress], messages: [put], key_exprs: ["gadp/*/policy/**"]}
        - {id: no_commands, permission: deny, flows: [ingress, egress], key_exprs: ["gadp/*/controller/cmd/**", "gadp/*/controller/cmd", "gadp/*/sim/**"],
           messages: [put, delete, query, reply, declare_subscriber, declare_queryable]}
      subjects:
        - {id: robot, usernames: [robot]}
        - {id: policy, usernames: [policy]}
        - {id: operator, usernames: [operator]}
      policies:
        - {id: robot_local, rules: [local_all], subjects: [robot]}
        - {id: compute, rules: [chunks_in, chunks_route, observe_subscribe, observe_data, alive], subjects: [policy, operator]}
        - {id: operate, rules: [gripper_set, obstacles_set, watch_chunks, watch_chunks_data], subjects: [operator]}
        - {id: remote_never_commands, rules: [no_commands], subjects: [policy, operator]}
  compute:
    mode: router
    listen: ["tcp/127.0.0.1:7451"]
    connect: ["tcp/10.77.0.2:7447"]
    multicast_scouting: false
    lease_ms: 1000
    auth: {user: policy, password_env: GADP_POLICY_PASSWORD, dictionary_file: "${GADP_ZENOH_USERS}"}
    node_connect: ["tcp/127.0.0.1:7451"]
    node_auth: {user: policy, password_env: GADP_POLICY_PASSWORD}
  operator:
    mode: client
    connect: ["tcp/10.77.0.2:7447"]
    multicast_scouting: false
    lease_ms: 1000
    auth: {user: operator, password_env: GADP_OPERATOR_PASSWORD}
rates: {action_period_s: 0.5, servo_hz: 100, state_hz: 50, controller_hz: 50, camera_hz: 5, heartbeat_hz: 5}
# The safety set (eps_safe, the bin's and the cell's keep-out boxes, the arm's bounds) is the
# cell's: configs/cells/panda.yaml.
cell: panda
projection: {mode: joint, enabled: true}
scheduler: {aggregation: latest_only, execution_offset_s: 0.25, max_starved_s: 2.0, resume_on_fresh_chunk: true, swap_at: action_boundary}
episode: {object: block, randomize: false, first_seed: 100000, max_actions: 90, timeout_s: 150}
processes:
  sim: {host: robot, restart: {policy: on-failure, max_restarts: 2, backoff_s: 1.0}}
  perception: {host: robot, restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}}
  controller: {host: robot, restart: {policy: on-failure, max_restarts: 2, backoff_s: 0.2}, inputs: {robot_state_timeout_s: 0.5}}
  recorder: {host: robot, restart: {policy: always, max_restarts: 3, backoff_s: 0.5}, inputs: {queue_depth: 8192}}
  policy: {host: compute, threads: 1, restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}, inputs: {chunk_timeout_s: 2.0}}
