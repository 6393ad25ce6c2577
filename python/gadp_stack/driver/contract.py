"""The driver contract: what the robot side of the bus publishes, executes, refuses and reports,
as numbered clauses (docs/driver.md states each in full with its tolerances). Each clause names
the check that drives a running driver through it (`checks.py`); `check.py` runs them in this
order (the restart last: it kills the driver)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gadp_stack.driver import checks
from gadp_stack.driver.probe import DriverProbe


@dataclass(frozen=True)
class Clause:
    id: str
    name: str
    text: str
    check: Callable[[DriverProbe], str]


CLAUSES: tuple[Clause, ...] = (
    Clause(
        "D01",
        "announce",
        "Once serving, the driver holds the liveliness token alive/sim and sends a Heartbeat on "
        "health/sim at heartbeat_hz, at least half of it (pid, restarts, counters).",
        checks.check_announce,
    ),
    Clause(
        "D02",
        "state-rate",
        "RobotState on sim/state at state_hz within 20 %, idle and while running actions, never a "
        "gap over half the controller's robot_state_timeout_s.",
        checks.check_state_rate,
    ),
    Clause(
        "D03",
        "state-fields",
        "A state's header names node sim, the mounted gripper's profile id, the episode and the wall "
        "clock; tcp, planning_origin and proprio's position in metres in the cell frame (table top "
        "z = 0), angles in radians, the jaw in metres; planning_origin within 1 cm of the tcp; the "
        "robot clock (sim_time_s, s) never runs backwards and keeps the wall clock's pace.",
        checks.check_state_fields,
    ),
    Clause(
        "D04",
        "frames",
        "Frame on sim/frame once per action period while idle (event idle) and once after each "
        "action (event action_end, its last_command_seq); point cloud and wrist depth in metres, the "
        "cloud of the kind the checkpoint was trained on (point_cloud_self_filtered).",
        checks.check_frames,
    ),
    Clause(
        "D05",
        "episode-start",
        "sim/episode/start resets the cell for an EpisodeRequest and answers EpisodeStarted "
        "(episode, mounted profile id, robot clock); states and a frame of the episode follow. A bad "
        "request is answered with an error, counted refused:sim/episode/start, and changes nothing.",
        checks.check_episode_start,
    ),
    Clause(
        "D06",
        "execute",
        "An execute command with a new id, for the episode and the mounted gripper, starts at once "
        "(its state says not idle), runs one action period, and moves the planning origin by "
        "action[:3] metres.",
        checks.check_execute,
    ),
    Clause(
        "D07",
        "order",
        "Commands sent back to back run in id order, each once, one action period each (queued, "
        "never merged or dropped).",
        checks.check_order,
    ),
    Clause(
        "D08",
        "duplicate",
        "A command id it has run is not run again: a second copy is counted commands_duplicated, "
        "the same id from another sender (a restarted controller) commands_reissued.",
        checks.check_duplicate,
    ),
    Clause(
        "D09",
        "stale",
        "A command older than one it has started (out of order) is not run; a gap in the ids is "
        "counted commands_lost.",
        checks.check_stale,
    ),
    Clause(
        "D10",
        "foreign",
        "A command stamped for another episode or another gripper is not run, counted commands_refused.",
        checks.check_foreign,
    ),
    Clause(
        "D11",
        "malformed",
        "Undecodable bytes, another message type, an action of the wrong shape, an execute without "
        "an action, another schema version or a payload over inputs.max_message_bytes on "
        "controller/cmd are not run, counted refused:controller/cmd; the driver keeps running.",
        checks.check_malformed,
    ),
    Clause(
        "D12",
        "non-finite",
        "An action with NaN or Inf never reaches a motor: not run, counted refused:controller/cmd, "
        "the arm does not move.",
        checks.check_non_finite,
    ),
    Clause(
        "D13",
        "limits",
        "An action beyond the cell arm's limits moves no further than its step_m per axis and keeps "
        "the target inside its target box (clamped or refused, never run as sent).",
        checks.check_limits,
    ),
    Clause(
        "D14",
        "hold",
        "hold and stopped commands and a starved controller (no command for max_starved_s) leave the "
        "arm holding its last target (under 1 mm of drift), idle, its state and frames going on, "
        "the episode open.",
        checks.check_hold,
    ),
    Clause(
        "D15",
        "episode-end",
        "An episode's end (success, reflex, max_actions; superseded by a new start) is reported on "
        "sim/episode/end: the reason, the outcome as JSON, the commands received and never run; "
        "commands for the ended episode are refused, counted commands_refused.",
        checks.check_episode_end,
    ),
    Clause(
        "D16",
        "swap",
        "sim/gripper with no payload reads the mounted gripper back; a GripperRequest mounts the "
        "profile and answers GripperOnArm, states and frames then carry its id, commands for the old "
        "id are refused; a profile the driver cannot mount is refused and the old one stays.",
        checks.check_swap,
    ),
    Clause(
        "D17",
        "restart",
        "Killed and started again, the driver declares its token again, reports restarts, the "
        "gripper really mounted and no episode: commands are refused until an episode starts, then "
        "any id above its last_command_seq runs.",
        checks.check_restart,
    ),
)
