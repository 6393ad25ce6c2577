"""The `sim` node: the MuJoCo Panda emulator behind the robot's bus interface. It paces physics
to the wall clock, publishes the arm state at `state_hz` and a camera frame at every action
boundary (and once per action period while idle), executes each controller command once, and
serves episode resets and gripper swaps between actions. A real arm's driver offers the same keys.
The frame's point cloud is the one the policy checkpoint was trained on: with the robot's own
points filtered out (from its geometry and joint state, as a real robot's self-filter does) when
the checkpoint's `self_filter` says so. A gripper profile that does not describe the hand the
emulator builds from it (`sim.check.verify_build`) is refused, at start-up and in a swap."""

from __future__ import annotations

import time
from collections import OrderedDict

import numpy as np
import zenoh

from gadp_stack.bus import messages as msg
from gadp_stack.core import GripperProfile
from gadp_stack.object_profile import shipped_object_names
from gadp_stack.sim.check import verify_build
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.stack.node import Node

# Behind the wall clock by more than this (a slow render, a swap), the pacing re-anchors instead
# of running physics fast to catch up.
MAX_PACING_LAG_S = 0.1
# Command ids the ledger remembers (minutes of commands at 2 Hz).
LEDGER_SIZE = 1024


class SimNode(Node):
    name = "sim"

    def __init__(self, profile, host, run_dir) -> None:
        super().__init__(profile, host, run_dir)
        self.gripper_yaml = profile.gripper_path.read_text()
        self.gripper_source = str(profile.gripper_path)
        from gadp_stack.policy.checkpoint import read_config

        self.cloud_self_filter = read_config(profile.checkpoint_path).self_filter
        ep = self.spec.episode
        config = self._config(ep.object, ep.randomize)
        gripper = GripperProfile.load(profile.gripper_path)
        verify_build(gripper, config.scene, self.gripper_source)  # raises before anything is served
        self._verified = {gripper.id}  # profile ids whose build was checked (a swap back is free)
        self.sim = PandaSim(gripper, config)
        self._prepare_shipped()
        self.profile_id = self.sim.profile.id
        self.commands = self.inbox("commands")
        self.session.declare_subscriber(self.keys.command, self._on_command)
        self.episode_queries = self.session.declare_queryable(self.keys.episode_start)
        self.gripper_queries = self.session.declare_queryable(self.keys.sim_gripper)
        # An episode's end must arrive (lost, the supervisor waits out the episode's timeout): it
        # waits for room behind a frame in the link's queue where Zenoh's default drops it.
        self._publishers[self.keys.episode_end] = self.session.declare_publisher(
            self.keys.episode_end, congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.in_episode = False
        self.max_actions = ep.max_actions
        self.last_command_seq = 0
        # Execute commands received, by id, with the stamp of the controller that sent them: a
        # second copy is a duplicate, a jump in the ids a lost command (the soak's ledger).
        self.received: OrderedDict[int, int] = OrderedDict()
        self.highest_cmd_seq = 0
        self.pending: list[msg.Command] = []
        self._period_ticks = int(round(self.spec.rates.action_period_s * self.spec.rates.servo_hz))
        self._state_every = max(1, int(round(self.spec.rates.servo_hz / self.spec.rates.state_hz)))
        self._ticks = 0
        self._idle_ticks = 0
        self._anchor()

    def _prepare_shipped(self) -> None:
        """Builds the shipped grippers' cells up front: a swap to one of them is then a state
        copy and a render, not a compile and two renderer set-ups."""
        from gadp_stack.paths import GRIPPER_DIR

        self.sim.prepare([GripperProfile.load(p) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))])

    def _config(self, obj: str, randomize: bool) -> SimConfig:
        r, rates = self.spec.render, self.spec.rates
        scene = SceneConfig(
            object=obj,
            randomize_object=randomize,
            cell=self.profile.cell,
            front_size=None if r.front_size is None else tuple(r.front_size),  # None: the cell's
            wrist_size=None if r.wrist_size is None else tuple(r.wrist_size),
            obstacles=self.profile.scene_obstacles(),
        )
        return SimConfig(
            action_period_s=rates.action_period_s,
            servo_hz=rates.servo_hz,
            camera_hz=rates.camera_hz,
            render=True,
            point_count=r.point_count,
            scene=scene,
            self_filter=self.cloud_self_filter,
        )

    # -- pacing ------------------------------------------------------------------------------
    def _anchor(self) -> None:
        self._wall0, self._sim0 = time.monotonic(), self.sim.time_s

    def _pace(self) -> None:
        due = self._wall0 + (self.sim.time_s - self._sim0)
        lag = time.monotonic() - due
        if lag < 0:
            time.sleep(-lag)
        elif lag > MAX_PACING_LAG_S:
            self._anchor()

    def _after_tick(self, idle: bool) -> None:
        self._pace()
        self._ticks += 1
        if self._ticks % self._state_every == 0:
            self._publish_state(idle)
        self._take_commands()
        self.beat()

    # -- messages ----------------------------------------------------------------------------
    def _publish_state(self, idle: bool) -> None:
        s, obs = self.sim, self.sim.observe(frames=False)
        self.put(
            self.keys.robot_state,
            msg.RobotState(
                header=self.header(),
                sim_time_s=s.time_s,
                proprio=msg.Array.of(obs.proprio),
                tcp=msg.Array.of(obs.tcp),
                planning_origin=msg.Array.of(s.planning_origin()),
                gripper_closed=s.gripper_closed,
                idle=idle,
                last_command_seq=self.last_command_seq,
                reflex=s.progress().reflex,
            ),
        )

    def _publish_frame(self, event: str) -> None:
        obs = self.sim.observe()
        cloud = obs.cloud(self.cloud_self_filter)
        if cloud is None:
            return
        self._publish_state(idle=True)  # the state the frame's observer can plan from comes first
        self.put(
            self.keys.frame,
            msg.Frame(
                header=self.header(),
                event=event,
                sim_time_s=float(obs.time_s),
                camera_time_s=float(obs.camera_time_s),
                proprio=msg.Array.of(obs.proprio),
                planning_origin=msg.Array.of(self.sim.planning_origin()),
                point_cloud=msg.Array.of(cloud.astype(np.float32)),
                wrist_depth=msg.Array.of(obs.wrist_depth.astype(np.float32)),
                idle=True,
                last_command_seq=self.last_command_seq,
                gripper_closed=self.sim.gripper_closed,
                point_cloud_self_filtered=self.cloud_self_filter,
            ),
        )

    def _on_command(self, sample) -> None:
        if (c := self.read(sample, msg.Command)) is not None:
            self.commands.put(c)

    def _ledger(self, c: msg.Command) -> None:
        if c.kind != "execute":
            return
        if c.cmd_seq in self.received:
            # Reissued: a restarted controller numbers on from the arm's last started command, so
            # the ids of commands still queued here come again, from another sender.
            same = self.received[c.cmd_seq] == c.header.stamp_ns
            self.count("commands_duplicated" if same else "commands_reissued")
            return
        if self.highest_cmd_seq and c.cmd_seq > self.highest_cmd_seq + 1:
            for _ in range(c.cmd_seq - self.highest_cmd_seq - 1):
                self.count("commands_lost")
        self.highest_cmd_seq = max(self.highest_cmd_seq, c.cmd_seq)
        self.received[c.cmd_seq] = c.header.stamp_ns
        while len(self.received) > LEDGER_SIZE:
            self.received.popitem(last=False)

    def _take_commands(self) -> None:
        for c in self.commands.drain():
            self._ledger(c)
            fresh = c.cmd_seq > (self.pending[-1].cmd_seq if self.pending else self.last_command_seq)
            ours = (
                self.in_episode
                and c.header.episode == self.episode
                and c.header.profile_id == self.profile_id
            )
            if fresh and ours and c.kind == "execute":
                self.pending.append(c)
            elif fresh and not ours:
                self.count("commands_refused")

    # -- actions and episodes ----------------------------------------------------------------
    def _execute(self, c: msg.Command) -> None:
        self.last_command_seq = c.cmd_seq
        try:
            self.sim.step(c.action.numpy(), on_tick=lambda _k: self._after_tick(idle=False))
        except (ValueError, msg.SchemaError, FloatingPointError):
            self.count("commands_refused")  # non-finite: never reaches a motor
            return
        self._idle_ticks = 0
        self._publish_frame("action_end")
        p = self.sim.progress()
        reason = (
            "success"
            if p.success
            else "reflex"
            if p.reflex
            else "max_actions"
            if p.actions >= self.max_actions
            else None
        )
        if reason:
            self._end_episode(reason)

    def _end_episode(self, reason: str) -> None:
        self._take_commands()
        unexecuted = [c.cmd_seq for c in self.pending]
        self.in_episode = False
        self.pending.clear()
        self.put(
            self.keys.episode_end,
            msg.EpisodeEnd(
                header=self.header(),
                reason=reason,
                outcome_json=msg.to_json(self.sim.outcome()).decode(),
                unexecuted_commands=unexecuted,
            ),
        )

    def _serve_episode(self, query) -> None:
        if (req := self.request(query, msg.EpisodeRequest)) is None:
            return
        cfg = self.sim.config.scene
        if (cfg.object, cfg.randomize_object) != (req.object, req.randomize):
            if req.object not in (shipped := shipped_object_names()):
                self._refused(str(query.key_expr))
                query.reply_err(f"object {req.object!r}: not an object this sim ships ({', '.join(shipped)})")
                return
            try:  # built before the running cell is closed: a refused object leaves it as it was
                sim = PandaSim(self.sim.profile, self._config(req.object, req.randomize))
            except ValueError as e:
                self._refused(str(query.key_expr))
                query.reply_err(str(e))
                return
            self.sim.close()
            self.sim = sim
            self._prepare_shipped()
        if self.in_episode:
            self._end_episode("superseded")
        self.sim.reset(req.seed)
        self.episode, self.max_actions, self.in_episode = req.episode, req.max_actions, True
        self.pending.clear()
        self._anchor()
        self._publish_frame("idle")
        query.reply(
            query.key_expr,
            msg.to_json(
                msg.EpisodeStarted(
                    episode=req.episode, profile_id=self.profile_id, sim_time_s=self.sim.time_s
                )
            ),
        )

    def _serve_gripper(self, query) -> None:
        if query.payload:  # an empty query reads the mounted gripper back
            if (req := self.request(query, msg.GripperRequest)) is None:
                return
            try:
                profile = GripperProfile.from_yaml(req.profile_yaml, req.source)
                if profile.id not in self._verified:  # the first mount of a profile: checked once
                    verify_build(profile, self.sim.config.scene, req.source)
                    self._verified.add(profile.id)
                t0 = time.monotonic()  # the swap's time leaves the build check out
                self.sim.swap_gripper(profile)
            except Exception as e:  # any failure to build the cell: refused, the mounted gripper stays
                query.reply_err(f"{type(e).__name__}: {e}")
                return
            self.gripper_yaml, self.gripper_source, self.profile_id = req.profile_yaml, req.source, profile.id
            self.pending.clear()
            self._anchor()
            swap_s = time.monotonic() - t0
        else:
            swap_s = 0.0
        query.reply(
            query.key_expr,
            msg.to_json(
                msg.GripperOnArm(
                    profile_id=self.profile_id,
                    name=self.sim.profile.name,
                    profile_yaml=self.gripper_yaml,
                    source=self.gripper_source,
                    swap_s=swap_s,
                )
            ),
        )
        if query.payload:
            self._publish_frame("idle")

    def _serve_queries(self) -> None:
        for q, serve in (
            (self.episode_queries, self._serve_episode),
            (self.gripper_queries, self._serve_gripper),
        ):
            while (query := q.try_recv()) is not None:
                serve(query)

    def run(self) -> None:
        self.announce()
        self._publish_state(idle=True)
        while not self.stopping.is_set():
            self._serve_queries()
            self._take_commands()
            if self.pending:
                self._execute(self.pending.pop(0))
                continue
            self.sim.hold_tick()
            self._idle_ticks += 1
            self._after_tick(idle=True)
            if self._idle_ticks % self._period_ticks == 0:
                self._publish_frame("idle")
