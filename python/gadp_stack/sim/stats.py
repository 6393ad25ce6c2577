"""The running figures of one episode, written by the safety monitor and the task grader."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class EpisodeStats:
    """Outcome and safety figures of the current episode. Contacts, forces and clearance are
    monitored at every physics step; the object's progress at every servo tick."""

    min_clearance_m: float = np.inf
    collisions: int = 0  # onsets of robot (arm or hand) contact with the table or the bin
    contacts: dict = field(default_factory=lambda: {"table": 0, "bin": 0})
    peak_table_force_n: float = 0.0  # peak total normal force of those contacts
    reflex: bool = False
    lifted: bool = False
    released: bool = False  # the gripper opened while holding the lifted object
    dropped: bool = False  # the lifted object left a closed gripper
    # The TCP's height above the table on the first tick with the close commanded and the hand
    # touching the object (None until then): a jaw closing high on a low round object grips it
    # above its widest line.
    grasp_height_m: float | None = None
    rest_in_bin_s: float = 0.0  # after the release: how long it has rested inside the bin
    actions: int = 0
    start_offset_m: tuple = (0.0, 0.0, 0.0)
    object_pose: tuple = (0.0, 0.0, 0.0)  # x, y, yaw at the episode start
