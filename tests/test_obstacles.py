"""Obstacles: boxes besides the bin, refused with the rule they break; built into the emulated
scene as solids, kept out of by the safety projection, and counted as contacts when struck."""

import numpy as np
import pytest

from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import GripperProfile
from gadp_stack.obstacles import (
    MIN_OBSTACLE_SIDE_M,
    Obstacle,
    ObstacleError,
    check_obstacle,
    parse_obstacle,
    target_box,
)
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.scene import SceneConfig

CELL = target_box(spec_of(default_cell()))  # the Panda cell's: 0.2..0.8, -0.45..0.45, 0..0.6 m
# A wall under the arm's home TCP (0.4635, 0, 0.306) and G0's +y finger, between where the block
# may lie (its region, y <= -0.02, grown by its 35 mm reach) and the bin (y >= 0.1).
WALL = Obstacle("wall", (0.40, 0.025, 0.0), (0.52, 0.09, 0.10))


@pytest.mark.parametrize(
    ("name", "lo", "hi", "says"),
    [
        ("wall one", (0.4, 0.0, 0.0), (0.5, 0.05, 0.1), "name = 'wall one'"),
        ("w", (0.4, float("nan"), 0.0), (0.5, 0.05, 0.1), "min_m = .*expected three finite numbers"),
        ("w", (0.4, 0.0), (0.5, 0.05, 0.1), "min_m = .*expected three finite numbers"),
        ("w", (0.4, 0.0, 0.0), (0.5, 0.05, float("inf")), "max_m = .*expected three finite numbers"),
        ("w", (0.5, 0.0, 0.0), (0.4, 0.05, 0.1), "x from 0.5 to 0.4 m"),
        ("w", (0.4, 0.0, 0.0), (0.4 + MIN_OBSTACLE_SIDE_M / 2, 0.05, 0.1), "x from 0.4"),
        ("w", (0.1, 0.0, 0.0), (0.5, 0.05, 0.1), "outside the arm's target box"),
        ("w", (0.4, 0.0, 0.0), (0.5, 0.05, 0.7), "outside the arm's target box"),
    ],
)
def test_a_box_that_breaks_a_rule_is_refused_naming_the_field(name, lo, hi, says):
    with pytest.raises(ObstacleError, match=f"^box: .*{says}|^box.{says}|{says}"):
        check_obstacle(name, lo, hi, CELL, "box")


def test_the_option_reads_six_numbers_and_names_which_option_is_wrong():
    assert parse_obstacle("0.4,-0.01,0,0.52,0.05,0.1", CELL, 0) == Obstacle(
        "obstacle0", (0.4, -0.01, 0.0), (0.52, 0.05, 0.1)
    )
    with pytest.raises(ObstacleError, match=r"--obstacle #2 = '0.4,0,0': expected six numbers"):
        parse_obstacle("0.4,0,0", CELL, 1)
    with pytest.raises(ObstacleError, match=r"--obstacle #1 = 'a,b': expected six comma-separated"):
        parse_obstacle("a,b", CELL, 0)


def test_a_scene_refuses_an_obstacle_over_the_objects_region_or_the_bin():
    SceneConfig(obstacles=(WALL,))
    # Beside the region's edge but within the block's reach of it: the block could lie against it.
    touching = Obstacle("w", (0.45, 0.0, 0.0), (0.5, 0.02, 0.05))
    with pytest.raises(ValueError, match=r"scene.obstacles\[0\] .*overlaps the object region"):
        SceneConfig(obstacles=(touching,))
    over_region = Obstacle("w", (0.45, -0.1, 0.0), (0.5, -0.05, 0.05))
    with pytest.raises(ValueError, match=r"scene.obstacles\[0\] .*overlaps the object region"):
        SceneConfig(obstacles=(over_region,))
    over_bin = Obstacle("w", (0.45, 0.25, 0.0), (0.5, 0.28, 0.05))
    with pytest.raises(ValueError, match=r"scene.obstacles\[1\] .*overlaps the bin"):
        SceneConfig(obstacles=(WALL, over_bin))


@pytest.mark.slow
def test_the_scene_builds_the_obstacle_keeps_it_out_and_counts_a_strike_as_a_contact():
    from gadp_stack.sim.env import PandaSim

    g0 = GripperProfile.load(GRIPPER_DIR / "G0.yaml")
    plain = PandaSim(g0, SimConfig(render=False))
    sim = PandaSim(g0, SimConfig(render=False, scene=SceneConfig(obstacles=(WALL,))))
    try:
        # The projection's boxes: the bin's five, then the wall.
        assert sim.keepout_boxes[:5] == plain.keepout_boxes and sim.keepout_boxes[5] == WALL.box
        m = sim.model
        g = m.geom("obstacle0").id
        centre = m.body_pos[m.geom_bodyid[g]] + m.geom_pos[g]
        np.testing.assert_allclose(centre - m.geom_size[g], WALL.min_m, atol=1e-12)
        np.testing.assert_allclose(centre + m.geom_size[g], WALL.max_m, atol=1e-12)
        plain.reset(3)
        sim.reset(3)
        assert plain.stats.contacts == {"table": 0, "bin": 0}  # records without obstacles keep their keys
        # Straight down from home onto the wall's top: no projection here, the emulator only.
        for _ in range(6):
            sim.step(np.array([0.0, 0.0, -0.05, 0, 0, 0, 1, 0]))
        assert sim.stats.contacts["obstacle"] >= 1 and sim.stats.contacts["table"] == 0
        # A finger over the wall measures its clearance from the wall's top.
        tops = {tuple(np.round(row, 6)) for row in sim.cell.surfaces}
        assert (0.40, 0.025, 0.52, 0.09, 0.10) in tops
    finally:
        plain.close()
        sim.close()
