"""The arms a cell can hold: each packaged model loads in the emulator's names, without actuators
of its own, and each shipped cell passes `gadp sim check --cell` (its home TCP and tool
orientation, the reach of its object region and bin, both cameras' views)."""

import numpy as np
import pytest

from gadp_stack.cell_profile import load_cell, spec_of
from gadp_stack.paths import CELL_DIR
from gadp_stack.sim.arms import ARM_JOINTS, load_arm
from gadp_stack.sim.controller import CartesianController

MODELS = ("franka_panda", "kuka_iiwa7", "kinova_gen3")
SHIPPED = sorted(p.stem for p in CELL_DIR.glob("*.yaml"))


@pytest.mark.parametrize("model", MODELS)
def test_every_model_loads_in_the_emulator_s_names_without_its_own_actuators(model):
    m = load_arm(model).compile()
    assert m.nu == 0
    assert [m.joint(j).name for j in range(ARM_JOINTS)] == [f"joint{i}" for i in range(1, ARM_JOINTS + 1)]
    for body in ("link0", *(f"link{i}" for i in range(1, ARM_JOINTS + 1)), "attachment"):
        m.body(body)  # raises KeyError when missing
    assert m.site_bodyid[m.site("attachment_site").id] == m.body("attachment").id


def test_every_shipped_cell_names_a_model_this_emulator_builds():
    assert {spec_of(load_cell(name)).arm.model for name in SHIPPED} <= set(MODELS)
    assert {"panda", "iiwa", "gen3"} <= set(SHIPPED)


def test_a_continuous_joint_is_not_clamped_by_the_ik():
    """The Gen3's joints 1, 3, 5 and 7 have no range: the IK must not clamp them to [0, 0]."""
    spec = load_arm("kinova_gen3")
    spec.body("attachment").add_site(name="tcp", pos=[0.0, 0.0, 0.2])
    m = spec.compile()
    assert not m.jnt_limited[0] and m.jnt_limited[1]
    arm = spec_of(load_cell("gen3")).arm
    controller = CartesianController(m, "tcp", arm)
    assert np.isinf(controller.q_range[0]).all() and np.isfinite(controller.q_range[1]).all()
    controller.reset(np.array(arm.home_joints_rad))
    start = controller.commanded_tcp()
    for _ in range(200):
        controller.servo(start + [0.0, 0.05, 0.0], 0.05)
    assert np.linalg.norm(controller.commanded_tcp() - start - [0.0, 0.05, 0.0]) < 1e-3


@pytest.mark.slow  # builds each cell in the emulator
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_cell_passes_its_check(name):
    from gadp_stack.sim.cell_check import check_cell

    rows = check_cell(load_cell(name))
    assert all(r.ok for r in rows), [r for r in rows if not r.ok]


@pytest.mark.parametrize("model", ("kuka_iiwa7", "kinova_gen3"))
def test_a_robosuite_arm_gets_the_joint_drive_properties_robosuite_s_loader_gives_it(model):
    """robosuite's files leave armature and friction loss out; its loader sets them (an arm
    without armature made the Gen3's wrist oscillate under stiff servos). The files' own damping
    stays."""
    from gadp_stack.sim.arms import ROBOSUITE_JOINT_FRICTIONLOSS_NM, robosuite_joint_armature

    m = load_arm(model).compile()
    for i in range(ARM_JOINTS):
        assert m.dof_armature[i] == pytest.approx(robosuite_joint_armature(i))
        assert m.dof_frictionloss[i] == pytest.approx(ROBOSUITE_JOINT_FRICTIONLOSS_NM)
    assert m.dof_armature[0] == pytest.approx(5.0) and m.dof_armature[6] == pytest.approx(5.0 / 7)
    wrist_damping = [0.01, 0.01] if model == "kinova_gen3" else [0.1, 0.1]  # as the files state
    assert np.allclose(m.dof_damping[5:7], wrist_damping) and np.allclose(m.dof_damping[:5], 0.1)


def test_the_panda_keeps_menagerie_s_own_joint_properties():
    m = load_arm("franka_panda").compile()
    assert np.allclose(m.dof_armature[:ARM_JOINTS], 0.1) and np.allclose(m.dof_frictionloss[:ARM_JOINTS], 0.0)


@pytest.mark.slow  # the IK to every corner of two cells' boxes
@pytest.mark.parametrize("name", ("iiwa", "gen3"))
def test_the_new_arms_reach_every_corner_of_their_target_box(name):
    from gadp_stack.sim.cell_check import check_cell

    rows = [r for r in check_cell(load_cell(name), target_box=True) if "target box" in r.quantity]
    assert len(rows) == 8
    assert all(r.ok for r in rows), [r for r in rows if not r.ok]


@pytest.mark.slow
def test_the_target_box_check_fails_a_box_beyond_the_arm(tmp_path):
    """The Panda cell's box (kept as the demonstrations had it) reaches past a Gen3: refused."""
    from gadp_stack.sim.cell_check import check_cell

    text = (CELL_DIR / "gen3.yaml").read_text()
    text = text.replace("target_max_m: [0.62, 0.32, 0.32]", "target_max_m: [0.8, 0.45, 0.6]")
    (tmp_path / "wide.yaml").write_text(text)
    rows = check_cell(load_cell(tmp_path / "wide.yaml"), target_box=True)
    assert any(not r.ok for r in rows if "target box" in r.quantity)
