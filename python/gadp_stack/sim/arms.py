"""The arms a cell can hold, from packaged assets: each model's MJCF loaded and brought to the
emulator's names (joints `joint1`..`joint7`, links `link0` (the base, which never moves) ..
`link7`, the flange body `attachment` with its `attachment_site`), without the model's own
actuators: the scene adds the cell profile's joint servos. robosuite's MJCF files leave the
joints' drive properties to robosuite's loader, which sets them where a file does not; they are
set here as it sets them (`robosuite_joint_armature`, `ROBOSUITE_JOINT_FRICTIONLOSS_NM`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from gadp_stack.sim.assets import panda_arm_xml, robosuite_robot_xml

ARM_JOINTS = 7
# What robosuite's `RobotModel` gives every joint its robot's file leaves unset (robosuite 1.5.2,
# `models/robots/robot_model.py`): friction loss 0.1 N m and armature (the drive's reflected rotor
# inertia) 5 / (i + 1) kg m^2 on the i-th joint from the base (i from 0). The iiwa's and the Gen3's
# files state neither (their damping they state, and keep). Without the armature the light wrist
# links under stiff servos are numerically stiff at the emulator's 2 ms step: the Gen3's wrist
# oscillated through tens of degrees with the Panda's gains.
ROBOSUITE_JOINT_FRICTIONLOSS_NM = 0.1


def robosuite_joint_armature(i: int) -> float:
    """robosuite's loader's armature of the i-th joint from the base (kg m^2)."""
    return 5.0 / (i + 1)


@dataclass(frozen=True)
class ArmAsset:
    """One packaged arm: where its MJCF is, and which of its names are the emulator's."""

    xml: Path
    renamed_bodies: dict[str, str] = field(default_factory=dict)  # the asset's name -> the emulator's
    renamed_joints: dict[str, str] = field(default_factory=dict)
    flange_site_missing: bool = False  # add `attachment_site` at the flange body's origin
    flange_quat_wxyz: tuple[float, float, float, float] | None = None  # the flange's turn on the last link
    robosuite: bool = False  # a robosuite file: its loader's joint defaults apply


def _asset(model: str) -> ArmAsset:
    if model == "franka_panda":  # Menagerie's Panda without a hand already uses these names
        return ArmAsset(panda_arm_xml())
    if model == "kuka_iiwa7":
        # robosuite's iiwa: `fixed_base_link` holds link 0's meshes, `right_hand` is the flange, 4.4
        # cm out along link 7's axis. robosuite turns it a half turn about that axis; here it is not
        # turned (how an adapter clocks a gripper on the flange is the cell's choice), so that the
        # demonstrations' tool orientation lies mid-way in joint 7's range, not at its end.
        links = {f"link_{i}": f"link{i}" for i in range(1, ARM_JOINTS + 1)}
        return ArmAsset(
            robosuite_robot_xml("iiwa"),
            renamed_bodies={"fixed_base_link": "link0", **links, "right_hand": "attachment"},
            renamed_joints={f"joint_{i}": f"joint{i}" for i in range(1, ARM_JOINTS + 1)},
            flange_site_missing=True,
            flange_quat_wxyz=(1.0, 0.0, 0.0, 0.0),
            robosuite=True,
        )
    if model == "kinova_gen3":
        # robosuite's Kinova Gen3 (7 joints, 1, 3, 5 and 7 continuous): its links by their own
        # names, `fixed_base_link` the base, `right_hand` the flange on the bracelet.
        links = ("shoulder_link", "HalfArm1_Link", "HalfArm2_Link", "forearm_link")
        links += ("SphericalWrist1_Link", "SphericalWrist2_Link", "Bracelet_Link")
        return ArmAsset(
            robosuite_robot_xml("kinova3"),
            renamed_bodies={
                "fixed_base_link": "link0",
                **{name: f"link{i}" for i, name in enumerate(links, start=1)},
                "right_hand": "attachment",
            },
            renamed_joints={f"Actuator{i}": f"joint{i}" for i in range(1, ARM_JOINTS + 1)},
            flange_site_missing=True,
            robosuite=True,
        )
    raise ValueError(f"arm.model = {model!r}: no packaged asset for it")


def _named(element, asset: ArmAsset, kind: str, name: str):
    if element is None:  # MjSpec answers None for a name it does not hold
        raise ValueError(f"{asset.xml}: no {kind} {name!r} (this asset is not the model sim/arms.py knows)")
    return element


def load_arm(model: str) -> mujoco.MjSpec:
    """The arm of `model` (a cell profile's `arm.model`) as a fresh MjSpec in the emulator's names."""
    asset = _asset(model)
    spec = mujoco.MjSpec.from_file(str(asset.xml))
    for actuator in list(spec.actuators):  # torque motors or servos of its own: the scene's replace them
        spec.delete(actuator)
    for old, new in asset.renamed_bodies.items():
        _named(spec.body(old), asset, "body", old).name = new
    for old, new in asset.renamed_joints.items():
        _named(spec.joint(old), asset, "joint", old).name = new
    if asset.robosuite:  # the drive properties robosuite's loader adds to its files
        for i in range(ARM_JOINTS):
            joint = spec.joint(f"joint{i + 1}")
            joint.armature = robosuite_joint_armature(i)
            joint.frictionloss = ROBOSUITE_JOINT_FRICTIONLOSS_NM
    if asset.flange_quat_wxyz is not None:
        spec.body("attachment").quat = list(asset.flange_quat_wxyz)
    if asset.flange_site_missing:
        spec.body("attachment").add_site(name="attachment_site")
    return spec
