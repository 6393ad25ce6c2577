"""`gadp sim check`: build a gripper from its profile, measure it in the compiled model, and
compare with the profile. This is how a user calibrates a new gripper, and how the emulator
refuses a profile that does not describe the hand it builds (`verify_build`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from gadp_stack.core import ACTION_DIM, GripperProfile
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.geometry import geom_points, pad_centres
from gadp_stack.sim.grippers import build_gripper, lowest_point_z
from gadp_stack.sim.scene import SceneConfig

# The gripper is measured in free space: the object and the bin go to the table's far edges, out
# of reach of any finger the profile limits accept (10 cm thick fingertips on a 0.40 m TCP touch
# the default bin's wall at the home pose, and that contact would skew the measurement).
CALIBRATION_SCENE = SceneConfig(object_xy=(0.45, -0.55), bin_xy=(0.45, 0.55))
# Closing time for the closed-jaw measurement: two action periods, the jaw settles in one.
CLOSE_ACTIONS = 2
# Openings at which the fingertip reach is measured, as fractions of the stroke from open (0) to
# closed (1): a linkage such as the 2F-85's swings its tips lowest part-way through.
STROKE_FRACTIONS = tuple(k / 8 for k in range(9))
# Settling time per stroke sample, in servo ticks (0.3 s; the jaw crosses its whole stroke in 1 s).
STROKE_SETTLE_TICKS = 30
# Grip-force measurement: the fingertips this far above the table (clear of it, on the block's
# flanks), reached in at most this many actions (the emulator steps up to 5 cm per action).
SQUEEZE_CLEARANCE_M = 0.005
SQUEEZE_APPROACH_ACTIONS = 12


@dataclass(frozen=True)
class Measurement:
    """One measured quantity beside the profile's value (metres). `bound`: `equal` (within the
    tolerance either way), `at_least` (the profile may state more than the built hand, never less
    by more than the tolerance: a reach the projection keeps boxes away by), `at_most` (the
    profile may state less: a height above the TCP)."""

    quantity: str
    profile_m: float
    measured_m: float
    bound: Literal["equal", "at_least", "at_most"] = "equal"

    @property
    def error_m(self) -> float:
        return self.measured_m - self.profile_m

    def within(self, tolerance_m: float) -> bool:
        if self.bound == "at_least":
            return self.error_m <= tolerance_m
        if self.bound == "at_most":
            return self.error_m >= -tolerance_m
        return abs(self.error_m) <= tolerance_m


def calibration_sim(profile: GripperProfile, scene: SceneConfig = CALIBRATION_SCENE) -> PandaSim:
    """The cell a gripper is measured in: no rendering, nothing within the fingers' reach."""
    return PandaSim(profile, SimConfig(render=False, scene=scene))


def flange_frame(sim: PandaSim) -> tuple[np.ndarray, np.ndarray]:
    """The flange's position and rotation now (world)."""
    site = sim.cell.flange_site
    return sim.data.site_xpos[site].copy(), sim.data.site_xmat[site].reshape(3, 3).copy()


def hand_frame(sim: PandaSim) -> tuple[np.ndarray, np.ndarray]:
    """The hand's mounting frame now (world): the flange's, or a bent mount's bracket."""
    m, d = sim.model, sim.data
    bracket = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "adapter_mount")
    if bracket < 0:
        return flange_frame(sim)
    return d.xpos[bracket].copy(), d.xmat[bracket].reshape(3, 3).copy()


def measure(profile: GripperProfile, scene: SceneConfig = CALIBRATION_SCENE) -> list[Measurement]:
    """TCP length (the hand's mounting point to the midpoint of the pad centres, along the hand's
    axis) and jaw opening (between the pads' inner faces), with the arm at home and the gripper
    open and settled; the fingertip reach below that TCP, the deepest over the whole stroke
    (`stroke_reach`); and for a bent mount, where the mount puts the TCP and the pads
    (`mount_measurements`)."""
    sim = calibration_sim(profile, scene)
    d = sim.data
    origin, frame = hand_frame(sim)
    axis = frame[:, 2]
    pads = [g for side in sim.cell.pads for g in side]
    tcp = np.mean([d.geom_xpos[g] for g in pads], axis=0)
    width = sim.jaw_width()
    tcp_length = float(np.dot(tcp - origin, axis))
    mount = [] if profile.is_straight else mount_measurements(sim, profile, scene)
    rows = stroke_reach(sim, tcp)
    measured = [
        Measurement("tcp_length_m", profile.tcp_length_m, tcp_length),
        Measurement("max_width_m", profile.max_width_m, width),
        Measurement("fingertip_below_tcp_m", profile.fingertip_below_tcp_m, max(r.below_m for r in rows)),
        Measurement("reach.finger_m", profile.footprint_radius_m, max(r.finger_m for r in rows), "at_least"),
    ]
    body = profile.body_footprint_m
    if body is not None:
        measured += [
            Measurement("reach.body_m", body[0], max(r.body_m for r in rows), "at_least"),
            Measurement("reach.body_above_tcp_m", body[1], min(r.body_above_m for r in rows), "at_most"),
        ]
    return measured + mount


def _in_flange(sim: PandaSim, points: list[np.ndarray]) -> list[np.ndarray]:
    flange, rot = flange_frame(sim)
    return [(p - flange) @ rot for p in points]


def mount_measurements(sim: PandaSim, profile: GripperProfile, scene: SceneConfig) -> list[Measurement]:
    """A bent mount as built: the TCP (the pads' midpoint) in the flange frame against the
    profile's `tcp_in_flange`, and each pad centre against the same hand built straight and moved
    by the profile's mount (which checks the clocking too, that the TCP alone cannot show)."""
    left, right = _in_flange(sim, list(pad_centres(sim.data, sim.cell.pads)))
    tcp = (left + right) / 2
    stated = np.array(profile.tcp_in_flange())
    straight = calibration_sim(
        GripperProfile.from_yaml(straight_json(profile), f"{profile.name} straight"), scene
    )
    pads_straight = _in_flange(straight, list(pad_centres(straight.data, straight.cell.pads)))
    straight.close()
    pos, quat = profile.hand_in_flange()
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.array(quat))
    expected = [np.array(pos) + rot.reshape(3, 3) @ p for p in pads_straight]
    off = max(
        float(np.linalg.norm(built - want)) for built, want in zip((left, right), expected, strict=True)
    )
    return [
        *(Measurement(f"mount: TCP in the flange frame [{i}]", stated[i], tcp[i]) for i in range(3)),
        Measurement("mount: pad centres off the mount's (clock, tilt, offset)", 0.0, off),
    ]


def straight_json(profile: GripperProfile) -> str:
    """The profile's JSON without its mount: the same hand, sitting straight."""
    fields = json.loads(profile.to_json())
    fields.pop("mount", None)
    return json.dumps(fields)


@dataclass(frozen=True)
class StrokeSample:
    """The hand at one opening, in free space, against the open hand's TCP (metres): the lowest
    finger point's depth below it, the fingers' and the rest of the hand's farthest points from
    the tool axis, and the height of the rest's lowest point above the TCP."""

    fraction: float
    width_m: float
    below_m: float
    finger_m: float
    body_m: float
    body_above_m: float


def stroke_reach(sim: PandaSim, tcp: np.ndarray) -> list[StrokeSample]:
    """The hand over its stroke, open to closed, in free space, the tool pointing down (its axis
    vertical through `tcp`, the open hand's TCP). The profile's `fingertip_below_tcp_m` is the
    deepest finger point, the point the projection keeps above the table; its `reach` the farthest
    points from the axis, by which the projection grows keep-out boxes."""
    m, d = sim.model, sim.data
    # The tool axis, from the hand's mounting point towards the TCP (down at home).
    axis = hand_frame(sim)[1][:, 2]
    fingers = set(sim.cell.finger_geoms)
    body = [g for g in sorted(sim.cell.gripper_geoms) if g not in fingers]
    rows = []
    for fraction in STROKE_FRACTIONS:
        d.ctrl[sim.cell.actuator_id] = sim.gripper.ctrl_open + fraction * (
            sim.gripper.ctrl_close - sim.gripper.ctrl_open
        )
        for _ in range(STROKE_SETTLE_TICKS):
            sim.hold_tick()
        lowest = min(lowest_point_z(m, d, g) for g in sim.cell.finger_geoms)

        def about_axis(geoms: list[int]) -> tuple[np.ndarray, np.ndarray]:
            """Each point's distance from the tool axis, and its height above the TCP along it."""
            rel = np.vstack([geom_points(m, d, g) for g in geoms]) - tcp
            along = rel @ axis
            return np.linalg.norm(rel - along[:, None] * axis, axis=1), -along

        finger_reach, _ = about_axis(sorted(fingers))
        body_reach, body_height = about_axis(body)
        rows.append(
            StrokeSample(
                fraction,
                sim.jaw_width(),
                float(tcp[2] - lowest),
                float(finger_reach.max()),
                float(body_reach.max()),
                float(body_height.min()),
            )
        )
    return rows


def measure_squeeze(profile: GripperProfile) -> tuple[float, float]:
    """Normal force (N) of the left and the right pads on the fixed-pose block once the jaw has
    closed on it, the fingertips `SQUEEZE_CLEARANCE_M` above the table: the grip force."""
    sim = PandaSim(profile, SimConfig(render=False, scene=SceneConfig()))
    m, d = sim.model, sim.data
    block, _ = sim.object_pose()
    goal = np.array([block[0], block[1], profile.fingertip_below_tcp_m + SQUEEZE_CLEARANCE_M])
    move = np.zeros(ACTION_DIM)
    move[6] = 1.0  # open
    for _ in range(SQUEEZE_APPROACH_ACTIONS):
        move[:3] = goal - d.site_xpos[sim.cell.tcp_site]
        sim.step(move, frames=False)
    close = np.zeros(ACTION_DIM)
    close[7] = 1.0
    for _ in range(CLOSE_ACTIONS):
        sim.step(close, frames=False)
    force, squeeze = np.zeros(6), [0.0, 0.0]
    for i in range(d.ncon):
        c = d.contact[i]
        for pad, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            side = next((k for k in (0, 1) if pad in sim.cell.pads[k]), None)
            if side is not None and other in sim.cell.object_geoms:
                mujoco.mj_contactForce(m, d, i, force)
                squeeze[side] += float(force[0])
    return squeeze[0], squeeze[1]


def measure_closed(profile: GripperProfile) -> Measurement:
    """Jaw opening (between the pads' inner faces) after closing on nothing, beside min_width_m."""
    sim = calibration_sim(profile)
    close = np.zeros(ACTION_DIM)
    close[7] = 1.0  # the close command; no motion
    for _ in range(CLOSE_ACTIONS):
        sim.step(close)
    return Measurement("min_width_m", profile.min_width_m, sim.jaw_width())


def tolerance_m(profile: GripperProfile) -> float:
    return float(json.loads(profile.to_json())["calibration"]["tolerance_m"])


def mismatches(profile: GripperProfile, measurements: list[Measurement]) -> list[Measurement]:
    """The measurements that differ from the profile by more than its calibration tolerance."""
    tolerance = tolerance_m(profile)
    return [m for m in measurements if not m.within(tolerance)]


class BuildMismatchError(ValueError):
    """A profile that does not describe the hand the emulator builds from it: one quantity
    measured on the nominal hand (without the scene's calibration errors) differs from the
    profile's value by more than the profile's tolerance. Pickles with its fields (a worker
    process's refusal reaches the user as itself)."""

    def __init__(
        self, profile: str, field: str, profile_m: float, measured_m: float, tolerance_m: float
    ) -> None:
        self.profile, self.field = profile, field
        self.profile_m, self.measured_m, self.tolerance_m = profile_m, measured_m, tolerance_m
        super().__init__(
            f"{profile}: field `{field}` = {profile_m:.4f} m, but the emulator builds {measured_m:.4f} m "
            f"({(measured_m - profile_m) * 1e3:+.1f} mm), beyond the profile's tolerance of "
            f"{tolerance_m * 1e3:.1f} mm (`gadp sim check` measures it)"
        )

    def __reduce__(self):
        return type(self), (self.profile, self.field, self.profile_m, self.measured_m, self.tolerance_m)


def verify_build(profile: GripperProfile, scene: SceneConfig, source: str | None = None) -> None:
    """Refuses a profile whose hand fails `gadp sim check` beyond the profile's tolerance
    (`BuildMismatchError`), and a calibration error the hand cannot be built with
    (`GripperBuildError`). `source` names the profile's file in the message.

    The scene's calibration errors are deviations the emulator adds to the profile's hand on
    purpose, exactly as asked (the fingertips `fingertip_reach_error_m` longer, the arm's TCP
    `tcp_length_error_m` off the hand's): they are never held against the profile. The nominal hand
    is measured against the profile's values, which is the same test as measuring the hand built
    with the errors against the profile's values plus the errors, without depending on how an error
    moves the pad centres `gadp sim check` takes for the TCP (half a reach error, on a Franka pad)."""
    build_gripper(profile, scene.fingertip_reach_error_m)  # refuses a pad shortened to nothing
    tolerance = tolerance_m(profile)
    for m in measure(profile):
        if not m.within(tolerance):
            name = f"{profile.name} ({profile.id}{', ' + source if source else ''})"
            raise BuildMismatchError(name, m.quantity, m.profile_m, m.measured_m, tolerance)
