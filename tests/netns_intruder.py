"""Run inside the compute namespace by test_multihost: tries to command the arm, swap its gripper
and set obstacles over the robot's Zenoh endpoint without credentials and with the policy's
credentials; prints what got through."""

import json
import sys
import time

import numpy as np
import zenoh

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys

endpoint, namespace, policy_password = sys.argv[1:4]
keys = Keys(namespace)


def attempt(auth: dict | None) -> dict:
    conf = {
        "mode": "peer",
        "connect": {"endpoints": [endpoint]},
        "scouting": {"multicast": {"enabled": False}},
    }
    if auth:
        conf["transport"] = {"auth": {"usrpwd": auth}}
    s = zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))
    time.sleep(1.0)
    h = msg.Header(node="intruder", seq=1, stamp_ns=time.time_ns(), profile_id="any", episode=0)
    cmd = msg.Command(
        header=h,
        cmd_seq=10**9,
        kind="execute",
        action=msg.Array.of(np.array([0, 0, -0.05, 0, 0, 0, 0, 1.0])),
        chunk_seq=0,
        due=0.0,
        robot_time_s=0.0,
    )
    for _ in range(5):
        s.put(keys.command, msg.encode(cmd))
        time.sleep(0.05)
    req = msg.to_json(msg.GripperRequest(profile_yaml="name: x", source="intruder"))
    replies = [r for r in s.get(keys.gripper_set, payload=req, timeout=2.0)]
    sim_replies = [r for r in s.get(keys.sim_gripper, timeout=2.0)]
    wall = msg.to_json(
        msg.ObstacleRequest(op="add", name="intruder", min_m=[0.3, 0.3, 0.0], max_m=[0.4, 0.4, 0.1])
    )
    obstacle_replies = [r for r in s.get(keys.obstacles_set, payload=wall, timeout=2.0)]
    out = {
        "peers": len(s.info.peers_zid()) + len(s.info.routers_zid()),
        "gripper_set_replies": len(replies),
        "sim_replies": len(sim_replies),
        "obstacles_set_replies": len(obstacle_replies),
    }
    s.close()
    return out


print(
    json.dumps(
        {
            "no_credentials": attempt(None),
            "wrong_password": attempt({"user": "policy", "password": "guess"}),
            "policy": attempt({"user": "policy", "password": policy_password}),
        }
    )
)
