"""The MuJoCo emulator: grippers from profiles, calibration check, hot swap, expert, cameras,
physical honesty of the failure modes, dataset. Real MuJoCo, short episodes, small renders."""

import multiprocessing
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import mujoco
import numpy as np
import pytest
import zarr

from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import GripperProfile
from gadp_stack.data.collect import collect
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.sim.check import measure
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.expert import run_episode
from gadp_stack.sim.grippers import GripperBuildError
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.training.policy_data import provenance

pytestmark = pytest.mark.slow  # the emulator: cells built, episodes run

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "grippers"
SHIPPED = sorted(GRIPPER_DIR.glob("G*.yaml"))

ARM_LIMITS = spec_of(default_cell()).arm.limits  # the Panda cell's clamps


@pytest.fixture(scope="module")
def g0_sim():
    return PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_profile_builds_and_measures_within_its_tolerance(path):
    profile = GripperProfile.load(path)
    for m in measure(profile):
        assert abs(m.error_m) <= 1e-3, (
            f"{profile.name} {m.quantity}: profile {m.profile_m}, measured {m.measured_m}"
        )


def test_the_fingertip_reach_is_the_deepest_over_the_stroke(tmp_path):
    """The 2F-85's linkage swings its tips lower part-way closed than open: a profile giving the
    open hand's reach underestimates what the projection must keep above the table."""
    from gadp_stack.sim.check import calibration_sim, mismatches, stroke_reach

    g5 = GripperProfile.load(GRIPPER_DIR / "G5.yaml")
    sim = calibration_sim(g5)
    tcp = np.mean([sim.data.geom_xpos[g] for side in sim.cell.pads for g in side], axis=0)
    rows = stroke_reach(sim, tcp)
    open_reach, deepest = rows[0].below_m, max(r.below_m for r in rows)
    assert rows[0].width_m > rows[-1].width_m + 0.05, "the sweep must close the jaw"
    assert deepest > open_reach + 0.005
    open_hand = tmp_path / "G5-open-hand.yaml"
    text = (GRIPPER_DIR / "G5.yaml").read_text()
    open_hand.write_text(
        text.replace(
            f"fingertip_below_tcp_m: {g5.fingertip_below_tcp_m}", f"fingertip_below_tcp_m: {open_reach:.4f}"
        )
    )
    underestimated = GripperProfile.load(open_hand)
    assert underestimated.fingertip_below_tcp_m < g5.fingertip_below_tcp_m
    assert [m.quantity for m in mismatches(underestimated, measure(underestimated))] == [
        "fingertip_below_tcp_m"
    ]


def test_sim_check_command_passes_shipped_and_flags_an_inconsistent_profile():
    def run(*a):
        return subprocess.run(
            [sys.executable, "-m", "gadp_stack.cli", "sim", "check", *a],
            capture_output=True,
            text=True,
            cwd=REPO_ROOT,
            timeout=300,
            env={"COLUMNS": "200", "PATH": ""},
        )

    ok = run("G0", "G5")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    # valid-minimal's finger length does not give its stated TCP length: a calibration error.
    bad = run(str(FIXTURES / "valid-minimal.yaml"))
    assert bad.returncode == 1 and "MISMATCH" in bad.stdout
    refused = run(str(FIXTURES / "invalid-nan.yaml"))
    assert refused.returncode == 1 and "tcp_length_m" in refused.stdout


def test_swap_keeps_the_arm_and_object_state_and_the_episode_goes_on(g0_sim):
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))
    sim.reset(seed=3)
    for _ in range(4):
        sim.step(np.array([0.0, 0.0, -0.02, 0, 0, 0, 1, 0]))
    mujoco.mj_forward(
        sim.model, sim.data
    )  # positions of the current state (mj_step leaves them one step behind)
    arm, t = sim.data.qpos[:7].copy(), sim.data.time
    obj, _ = sim.object_pose()
    flange = sim.data.site_xpos[sim.cell.flange_site].copy()
    sim.swap_gripper(GripperProfile.load(GRIPPER_DIR / "G5.yaml"))
    assert sim.profile.name == "G5"
    np.testing.assert_array_equal(sim.data.qpos[:7], arm)
    assert sim.data.time == t
    np.testing.assert_allclose(sim.object_pose()[0], obj, atol=1e-12)
    np.testing.assert_allclose(sim.data.site_xpos[sim.cell.flange_site], flange, atol=1e-9)
    before = sim.observe().tcp
    sim.step(np.array([0.0, 0.0, 0.02, 0, 0, 0, 1, 0]))
    assert sim.observe().tcp[2] > before[2] + 0.015 and not sim.stats.reflex


def test_an_unbuildable_profile_is_refused_and_the_mounted_gripper_keeps_working():
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G2.yaml"), SimConfig(render=False))
    text = (GRIPPER_DIR / "G5.yaml").read_text().replace("tcp_length_m: 0.16", "tcp_length_m: 0.12")
    short_robotiq = GripperProfile.from_yaml(text, source="short-2f85.yaml")
    with pytest.raises(GripperBuildError, match="tcp_length_m"):
        sim.swap_gripper(short_robotiq)
    assert sim.profile.name == "G2"
    z = sim.observe().tcp[2]
    sim.step(np.array([0.0, 0.0, -0.02, 0, 0, 0, 1, 0]))
    assert sim.observe().tcp[2] < z - 0.015


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_actions_never_reach_a_motor(g0_sim, bad):
    g0_sim.reset(seed=0)
    ctrl = g0_sim.data.ctrl.copy()
    action = np.zeros(8)
    action[2] = bad
    with pytest.raises(ValueError, match="not finite"):
        g0_sim.step(action)
    np.testing.assert_array_equal(g0_sim.data.ctrl, ctrl)


def expert_outcomes(seeds: range) -> list[dict]:
    """The expert's G0 episodes of `seeds` in one emulator (in a worker process: importable)."""
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))
    try:
        return [run_episode(sim, seed) for seed in seeds]
    finally:
        sim.close()


def test_the_expert_succeeds_on_at_least_95_percent_of_50_fixed_pose_g0_episodes(monkeypatch):
    # Two processes, one per core of the test machine: an episode depends on its seed alone. One
    # OpenBLAS thread each, as `gadp eval` gives its workers (more only spin against the other).
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    halves = (range(0, 25), range(25, 50))
    with ProcessPoolExecutor(len(halves), mp_context=multiprocessing.get_context("spawn")) as pool:
        outcomes = [o for half in pool.map(expert_outcomes, halves) for o in half]
    assert [o["seed"] for o in outcomes] == list(range(50))
    wins = sum(o["success"] for o in outcomes)
    assert wins >= 48, f"{wins}/50"
    assert all(o["collisions"] == 0 and o["min_clearance_m"] > 0.005 for o in outcomes)


def test_the_g0_plan_closes_on_air_with_a_short_gripper_and_strikes_the_table_with_a_long_one():
    """The paper's failure modes: without mapping and projection, replaying G0's plan fails."""
    short = PandaSim(GripperProfile.load(GRIPPER_DIR / "G4.yaml"), SimConfig(render=False))
    outcome = run_episode(short, 0)
    assert not outcome["success"] and not outcome["reflex"] and not short.stats.lifted
    long = PandaSim(GripperProfile.load(GRIPPER_DIR / "G1.yaml"), SimConfig(render=False))
    outcome = run_episode(long, 0)
    assert not outcome["success"] and outcome["reflex"] and outcome["collisions"] >= 1
    assert outcome["min_clearance_m"] <= 0.0


def test_a_calibration_error_moves_the_controlled_tcp_and_leaves_the_hand_as_built():
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    error = 0.005
    sims = [
        PandaSim(profile, SimConfig(render=False, scene=SceneConfig(tcp_length_error_m=e)))
        for e in (0.0, error)
    ]
    for sim in sims:  # the same joint configuration in both
        sim.data.qpos[:] = sims[0].data.qpos
        mujoco.mj_forward(sim.model, sim.data)
    nominal, perturbed = sims
    tcp = [s.data.site_xpos[s.cell.tcp_site] for s in sims]
    # The gripper is truly `error` longer than the TCP the arm controls and reports: that TCP
    # sits `error` up the tool axis (which points down) from the nominal one.
    tool_axis = nominal.data.site_xmat[nominal.cell.flange_site].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(tcp[1] - tcp[0], -error * tool_axis, atol=1e-9)
    fingers = [s.data.geom_xpos[s.cell.finger_geom_ids] for s in sims]
    np.testing.assert_allclose(fingers[0], fingers[1], atol=1e-12)
    with pytest.raises(ValueError, match="tcp_length_error_m"):
        SceneConfig(tcp_length_error_m=0.05)


def test_the_keepout_boxes_are_the_bin_the_scene_builds(g0_sim):
    m = g0_sim.model
    built = []
    for name in [f"bin_wall{i}" for i in range(4)] + ["bin_floor"]:
        g = m.geom(name).id
        centre = m.body_pos[m.geom_bodyid[g]] + m.geom_pos[g]
        built.append((centre - m.geom_size[g], centre + m.geom_size[g]))
    assert len(g0_sim.keepout_boxes) == 5
    for (lo, hi), (blo, bhi) in zip(g0_sim.keepout_boxes, built, strict=True):
        np.testing.assert_allclose(lo, blo, atol=1e-12)
        np.testing.assert_allclose(hi, bhi, atol=1e-12)
    # The bin is all its body holds: no geom of it is left out of the keep-out boxes.
    assert int((m.geom_bodyid == m.body("bin").id).sum()) == 5


def test_randomised_poses_depend_only_on_the_seed():
    cfg = SimConfig(render=False, scene=SceneConfig(randomize_object=True))
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), cfg)
    a = [sim.reset(s) and sim.object_pose()[0][:2].copy() for s in (1, 2, 1)]
    np.testing.assert_array_equal(a[0], a[2])
    assert np.linalg.norm(a[0] - a[1]) > 1e-4


def test_the_point_cloud_puts_the_block_where_it_is():
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=True))
    obs = sim.reset(seed=0)
    pc = obs.point_cloud
    assert pc.shape == (2048, 3) and pc.dtype == np.float32
    pos, _ = sim.object_pose()
    top = pc[(np.linalg.norm(pc[:, :2] - pos[:2], axis=1) < 0.04) & (np.abs(pc[:, 2] - 0.05) < 0.01)]
    assert len(top) > 20
    assert abs(np.median(top[:, 2]) - 2 * 0.025) < 0.002, "top face height"
    assert np.linalg.norm(top[:, :2].mean(axis=0) - pos[:2]) < 0.006, "top face centre"
    assert np.all(pc[:, 2] >= 0.0), "the table plane is cropped away"


def test_collect_writes_a_replay_buffer(tmp_path):
    cfg = SimConfig(render=True, point_count=128, scene=SceneConfig(front_size=(60, 80), wrist_size=(24, 32)))
    out = tmp_path / "demos.zarr"
    outcomes = collect(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), 2, out, cfg)
    root = zarr.open_group(str(out), mode="r")
    ends = root["meta/episode_ends"][:]
    n = int(ends[-1])
    assert len(ends) == 2 and ends[0] < ends[1]
    assert root["data/point_cloud"].shape == (n, 128, 3)
    assert root["data/wrist_rgb"].shape == (n, 24, 32, 3) and root["data/wrist_rgb"].dtype == np.uint8
    assert root["data/state"].shape == (n, 7) and root["data/action"].shape == (n, 8)
    assert np.all(np.diff(root["data/timestamp"][: ends[0]]) > 0)
    assert list(root["meta/episode_success"][:]) == [o["success"] for o in outcomes]
    assert [e["gripper"] for e in root.attrs["episodes"]] == ["G0", "G0"]
    assert root.attrs["wrist_self_filter"] is True and provenance(out)["wrist_self_filter"] is True
    # Diffusion Policy's ReplayBuffer (zarr 2.x) opens zarr format 2 stores: a `.zgroup` root with
    # `data/` and `meta/` groups, `meta/episode_ends`, every array of `data/` as long as its last
    # end. Read the way it reads one episode: `data[key][start:end]` between consecutive ends.
    assert (out / ".zgroup").is_file() and (out / "data" / ".zgroup").is_file()
    assert (out / "meta" / "episode_ends" / ".zarray").is_file()
    assert not (out / "zarr.json").exists(), "a zarr format 3 store, which zarr 2.x cannot open"
    buffer = zarr.open(str(out), mode="r", zarr_format=2)
    starts = np.concatenate([[0], ends[:-1]])
    for key in ("point_cloud", "state", "action", "wrist_rgb", "wrist_depth"):
        assert buffer["data"][key].shape[0] == n
        for s, e in zip(starts, ends, strict=True):
            assert buffer["data"][key][s:e].shape[0] == e - s > 0


def test_procedural_demonstrations_build_each_episodes_own_shape(tmp_path):
    """`gadp collect --object procedural`: each seed draws its shape (kinds in turn), the expert
    picks it with the narrow side across the jaws, and the record names the kind and sizes."""
    from dataclasses import asdict

    from gadp_stack.data.collect import demo_shape
    from gadp_stack.sim.scene import PROCEDURAL_OBJECT, SHAPE_KINDS, ProceduralShape

    assert [demo_shape(s).kind for s in range(6)] == [*SHAPE_KINDS, *SHAPE_KINDS]
    assert demo_shape(7) == demo_shape(7) and demo_shape(7) != demo_shape(10)
    cfg = SimConfig(
        render=True,
        point_count=128,
        scene=SceneConfig(
            object=PROCEDURAL_OBJECT,
            randomize_object=True,
            shape=ProceduralShape.box(0.04, 0.04, 0.04),
            front_size=(60, 80),
            wrist_size=(24, 32),
        ),
    )
    out = tmp_path / "shapes.zarr"
    outcomes = collect(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), 3, out, cfg, first_seed=3)
    records = zarr.open_group(str(out), mode="r").attrs["episodes"]
    assert [r["object"] for r in records] == list(SHAPE_KINDS)
    assert [r["shape"] for r in records] == [asdict(demo_shape(s)) for s in (3, 4, 5)]
    assert all(o["success"] for o in outcomes), [o["cause"] for o in outcomes]


def test_a_swap_that_fails_while_mounting_leaves_the_old_cell_whole(monkeypatch):
    import gadp_stack.sim.cells as cells

    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=True))
    model = sim.model

    def broken(*_):
        raise RuntimeError("compile failed")

    monkeypatch.setattr(cells, "build_scene", broken)
    with pytest.raises(RuntimeError, match="compile failed"):
        sim.swap_gripper(GripperProfile.load(GRIPPER_DIR / "G5.yaml"))
    assert sim.model is model and sim.profile.name == "G0"
    obs = sim.step(np.array([0.0, 0.0, -0.02, 0, 0, 0, 1, 0]))
    assert obs.point_cloud is not None and not sim.stats.reflex


def test_a_swap_back_reuses_the_cached_cell_and_the_arm_keeps_its_pose():
    g0, g3 = GripperProfile.load(GRIPPER_DIR / "G0.yaml"), GripperProfile.load(GRIPPER_DIR / "G3.yaml")
    sim = PandaSim(g0, SimConfig(render=True))
    sim.prepare([g3])
    g0_model = sim.model
    sim.step(np.array([0.0, 0.0, -0.03, 0, 0, 0, 1, 0]))
    flange = sim.data.site_xpos[sim.cell.flange_site].copy()
    sim.swap_gripper(g3)
    assert sim.profile.name == "G3" and len(sim._cells.cells) == 2
    assert np.allclose(sim.data.site_xpos[sim.cell.flange_site], flange, atol=1e-6)
    sim.step(np.array([0.0, 0.0, 0.02, 0, 0, 0, 1, 0]))
    flange = sim.data.site_xpos[sim.cell.flange_site].copy()
    sim.swap_gripper(g0)
    assert sim.model is g0_model, "swapping back rebuilt the cell"
    assert np.allclose(sim.data.site_xpos[sim.cell.flange_site], flange, atol=1e-6)
    obs = sim.step(np.array([0.0, 0.0, -0.02, 0, 0, 0, 1, 0]))
    assert obs.point_cloud is not None and not sim.stats.reflex
    sim.close()


def test_a_table_height_error_raises_the_table_object_and_bin_and_the_clearance_reads_the_true_table():
    profile = GripperProfile.load(GRIPPER_DIR / "G0.yaml")
    error = 0.004
    sims = [
        PandaSim(profile, SimConfig(render=False, scene=SceneConfig(table_height_error_m=e)))
        for e in (0.0, error)
    ]
    for sim in sims:
        sim.reset(0)
    nominal, raised = sims
    assert raised.table_top_z == error
    # What the cell declares to the planner is the calibrated geometry, not the true table.
    assert raised.constraints() == nominal.constraints()
    assert not hasattr(raised.constraints(), "table_top_z")
    # The object rests on the true table and the bin stands on it: both sit `error` higher.
    np.testing.assert_allclose(raised.object_pose()[0][2] - nominal.object_pose()[0][2], error, atol=2e-4)
    bin_body = raised.model.body("bin").id
    assert raised.model.body_pos[bin_body][2] - nominal.model.body_pos[bin_body][2] == pytest.approx(error)
    # Same arm pose, the fingers above the table: the clearance is measured to the true top.
    assert nominal.fingertip_clearance() - raised.fingertip_clearance() == pytest.approx(error, abs=1e-6)
    with pytest.raises(ValueError, match="table_height_error_m"):
        SceneConfig(table_height_error_m=-0.03)


def test_the_tool_turns_about_its_own_axis_by_the_actions_yaw_only_when_tool_yaw_is_on():
    """Off (the default, as the demonstrations ran), an action's rotations are held. On, its yaw
    turns the tool about its downward axis, bounded per action and in all: the TCP stays, and the
    wrist camera, fixed to the hand, sees the jaw along the same image axis."""
    turn = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0])  # 1 rad asked: far over the bound
    held = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))
    start = held.reset(seed=0)
    after = held.step(turn)
    assert held.tool_yaw == 0.0 and after.proprio[5] == pytest.approx(start.proprio[5], abs=1e-3)
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(tool_yaw=True))
    try:
        start = sim.reset(seed=0)
        wrist = sim.wrist_camera_geometry()
        jaw, tips = wrist.jaw_direction_rad, wrist.fingertip_depth_m
        for k in range(1, 4):
            obs = sim.step(turn)
            assert sim.tool_yaw == pytest.approx(k * ARM_LIMITS.yaw_step_rad)
            assert obs.proprio[5] - start.proprio[5] == pytest.approx(sim.tool_yaw, abs=0.005)
            assert np.linalg.norm(obs.tcp - start.tcp) < 0.001
        wrist = sim.wrist_camera_geometry()
        assert wrist.jaw_direction_rad == pytest.approx(jaw, abs=1e-3)
        assert wrist.fingertip_depth_m == pytest.approx(tips, abs=1e-3)
        sim.swap_gripper(GripperProfile.load(GRIPPER_DIR / "G5.yaml"))  # the new hand keeps the yaw
        obs = sim.step(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
        assert obs.proprio[5] - start.proprio[5] == pytest.approx(3 * ARM_LIMITS.yaw_step_rad, abs=0.005)
        for _ in range(int(ARM_LIMITS.yaw_rad / ARM_LIMITS.yaw_step_rad) + 2):
            sim.step(turn)
        assert sim.tool_yaw == ARM_LIMITS.yaw_rad
        assert sim.reset(seed=0) is not None and sim.tool_yaw == 0.0
    finally:
        sim.close()


def test_with_tool_yaw_off_an_actions_rotations_change_nothing_across_a_swap_too():
    """The default emulator (as every committed evaluation and the stack run it) ignores a[3:6]
    bit for bit: the same episode with and without rotations asked, a swap included."""

    def run(rotation: float) -> np.ndarray:
        sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))
        sim.reset(seed=5)
        for k in range(4):
            if k == 2:
                sim.swap_gripper(GripperProfile.load(GRIPPER_DIR / "G5.yaml"))
            sim.step(np.array([0.01, 0.0, -0.01, rotation, -rotation, rotation, 1.0, 0.0]))
        return np.concatenate([sim.data.qpos, sim.data.qvel, sim.controller.q_des])

    assert np.array_equal(run(0.0), run(1.0))


@pytest.mark.parametrize("name", ["G0.yaml", "G5.yaml", "extra-long-narrow.yaml"])
def test_the_fingertip_depth_the_alignment_reads_is_where_the_built_fingertips_reach(name):
    """From the profile (the TCP's depth plus `fingertip_below_tcp_m`, the deepest reach over the
    stroke), against the deepest finger point of the open jaw the wrist camera looks along: equal
    within the 1 mm a profile may be off its build (`gadp sim check`'s tolerance) for fingers that
    slide straight; a 2F-85's open fingertips sit higher on their arc than their deepest reach,
    so there the profile's depth is the deeper (the tool settles earlier, never later)."""
    from gadp_stack.sim.geometry import lowest_points

    path = GRIPPER_DIR / name if name.startswith("G") else FIXTURES / name
    sim = PandaSim(GripperProfile.load(path), SimConfig())
    try:
        sim.reset(seed=0)
        cam = sim.cameras["wrist"].cam_id
        rot = sim.data.cam_xmat[cam].reshape(3, 3)
        tips = (lowest_points(sim.model, sim.data, sim.cell.finger_geom_ids) - sim.data.cam_xpos[cam]) @ rot
        built, profile = -tips[:, 2].min(), sim.wrist_camera_geometry().fingertip_depth_m
        if sim.profile.kind == "robotiq_2f85":
            assert built < profile
        else:
            assert profile == pytest.approx(built, abs=0.001)
    finally:
        sim.close()
