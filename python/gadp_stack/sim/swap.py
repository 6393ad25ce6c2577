"""The hot swap's state transfer: the arm, the object, the clock and the joint command move from
the mounted cell to the next gripper's, whose jaw starts as the last action commanded it."""

from __future__ import annotations

import mujoco

from gadp_stack.sim.cells import GripperCell
from gadp_stack.sim.motion import open_fingers


def transfer_state(old: GripperCell, new: GripperCell, closed: bool) -> None:
    """Copies the physical state of `old` into `new` and re-bases `new`'s controller on it.
    A closed gripper's new fingers start at rest and its actuator closes them; an open one's
    start open."""
    od = old.data
    arm_q, arm_v = od.qpos[:7].copy(), od.qvel[:7].copy()
    a = old.object_qadr
    obj_q = od.qpos[a : a + 7].copy()
    obj_v = od.qvel[old.model.jnt_dofadr[old.model.joint("object_free").id] :][:6].copy()
    t, q_des = od.time, old.controller.q_des.copy()
    m, d = new.model, new.data
    mujoco.mj_resetData(m, d)  # a cached cell's data holds its last use
    d.time = t
    d.qpos[:7], d.qvel[:7] = arm_q, arm_v
    a = new.object_qadr
    d.qpos[a : a + 7] = obj_q
    d.qvel[m.jnt_dofadr[m.joint("object_free").id] :][:6] = obj_v
    if not closed:
        open_fingers(m, d, new.gripper)
    d.ctrl[new.actuator_id] = new.gripper.ctrl_close if closed else new.gripper.ctrl_open
    mujoco.mj_forward(m, d)
    new.controller.reset(d.qpos[:7])
    new.controller.q_des = q_des
