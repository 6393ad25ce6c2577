# One host: the MuJoCo Panda, perception, policy, controller and recorder as separate processes,
# Zenoh peers on loopback (the embedded default: multicast scouting, no router).
version: 1
name: sim-local
namespace: gadp
gripper: G0
checkpoint: ../../models/policy/cpu.safetensors
ggcnn: ../../models/ggcnn/ggcnn.safetensors
zenoh:
  local: {mode: peer, lease_ms: 3000}
rates: {action_period_s: 0.5, servo_hz: 100, state_hz: 50, controller_hz: 50, camera_hz: 5, heartbeat_hz: 5}
# The safety set (eps_safe, the bin's and the cell's keep-out boxes, the arm's bounds) is the
# cell's: configs/cells/panda.yaml.
cell: panda
projection: {mode: joint, enabled: true}
scheduler: {aggregation: latest_only, execution_offset_s: 0.25, max_starved_s: 2.0, resume_on_fresh_chunk: true, swap_at: action_boundary}
episode: {object: block, randomize: false, first_seed: 100000, max_actions: 90, timeout_s: 120}
render: {front_size: [240, 320], wrist_size: [120, 160], point_count: 2048}
record: {dir: runs, rerun: true, bus_log: true}
processes:
  sim: {restart: {policy: on-failure, max_restarts: 2, backoff_s: 1.0}}
  perception: {restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}}
  policy: {threads: 1, restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}, inputs: {chunk_timeout_s: 2.0}}
  controller: {restart: {policy: on-failure, max_restarts: 2, backoff_s: 0.2}, inputs: {robot_state_timeout_s: 0.5}}
  # The recorder keeps every message for the bus log: a deep queue rides out a slow rerun write.
  recorder: {restart: {policy: always, max_restarts: 3, backoff_s: 0.5}, inputs: {queue_depth: 8192}}
