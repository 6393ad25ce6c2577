"""The `policy` node: gripper mapping + DDIM denoising with the safety projection, one chunk per
chunk boundary. It plans when the arm is idle at the end of its last chunk, for the gripper the
controller reports mounted, and re-plans when a chunk it sent is not seen within the input timeout
(lost, refused, or the controller restarted)."""

from __future__ import annotations

import dataclasses
import time
from collections import deque

import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.core import GripperMapping, GripperProfile, ProfileError, ProjectionError
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.policy import extended_mapping
from gadp_stack.policy.grasp_descent import GraspDescent
from gadp_stack.policy.held_width import held_width_cap_m
from gadp_stack.stack.node import Node

POLL_S = 0.002
WARMUP_SAMPLES = 3


class PolicyNode(Node):
    name = "policy"

    def __init__(self, profile, host, run_dir) -> None:
        super().__init__(profile, host, run_dir)
        from gadp_stack.torch_runtime import torch

        torch.set_num_threads(self.node_spec.threads)
        from gadp_stack.policy.checkpoint import load_policy
        from gadp_stack.stack.profile import check_stack_checkpoint

        self.policy = load_policy(profile.checkpoint_path)
        check_stack_checkpoint(profile, self.policy.cfg)  # where it is loaded: a G* checkpoint
        self.cfg = self.policy.cfg
        self.held_width_cap_m = (
            held_width_cap_m(profile.checkpoint_path) if profile.spec.mapping.cap_held_width else None
        )
        self.base = GripperProfile.load(BASE_GRIPPER)
        self.observations = self.inbox("observations")
        self.status: msg.ControllerStatus | None = None
        self.mounted: msg.GripperMounted | None = None
        self.obstacles: msg.Obstacles | None = None  # the controller's newest run-time obstacles
        self.sampler_obstacles: list[msg.ObstacleBox] = []  # what the sampler's projection keeps out of
        self.sampler = None
        self.descent: GraspDescent | None = None  # the mounted gripper's, with grasp.descent on
        self.sampler_key: tuple[str, int] | None = None
        self.mapping: GripperMapping | None = None
        self.history: deque = deque(maxlen=self.cfg.n_obs_steps)  # of the sampler's (gripper, episode)
        self.last_event = ""
        self.latest: msg.Observation | None = None
        # An observation whose gripper's mount message has not arrived yet, with its arrival time.
        self.unabsorbed: tuple[float, msg.Observation] | None = None
        self.latest_received_at = 0.0  # when the latest absorbed observation arrived (perf_counter)
        self.used_obs_seq = -1
        self.last_sent_seq: int | None = None
        self.last_sent_at = -np.inf
        self.sent_episode = -1
        self._trace()
        s = self.session
        s.declare_subscriber(self.keys.observation, self._on_observation)
        s.declare_subscriber(self.keys.controller_status, self._on_status)
        s.declare_subscriber(self.keys.gripper_mounted, self._on_mounted)
        s.declare_subscriber(self.keys.obstacles, self._on_obstacles)

    def _trace(self) -> None:
        """Traces the networks for the observation shapes before announcing, so that the first
        chunk of an episode (or after a restart) costs what every other chunk costs."""
        from gadp_stack.policy.policy import Sampler

        c = self.cfg
        channels = c.map_channels
        inputs = (
            np.zeros((c.n_obs_steps, c.point_count, 3), np.float32),
            np.zeros((c.n_obs_steps, 7), np.float32),
            np.zeros((c.n_obs_steps, channels, c.map_size, c.map_size), np.float32),
        )
        sampler = Sampler(self.policy, self.base, seed=0, cell=self.profile.cell)
        sampler.optimize(*inputs)
        self.traced_sampler = sampler
        for _ in range(WARMUP_SAMPLES):  # TorchScript optimises a frozen graph on its first runs
            sampler.sample(*inputs, start_tcp=np.array([0.5, 0.0, 0.3]))

    # -- inputs (Zenoh callback threads: hand over only) --------------------------------------
    def _on_observation(self, sample) -> None:
        if (m := self.read(sample, msg.Observation)) is not None:
            self.observations.put((time.perf_counter(), m))

    def _on_status(self, sample) -> None:
        if (m := self.read(sample, msg.ControllerStatus)) is not None:
            self.status = m

    def _on_mounted(self, sample) -> None:
        if (m := self.read(sample, msg.GripperMounted)) is not None:
            self.mounted = m

    def _on_obstacles(self, sample) -> None:
        if (m := self.read(sample, msg.Obstacles)) is not None:
            self.obstacles = m

    def _keepout_boxes(self, held: list[msg.ObstacleBox]) -> list:
        """The cell's boxes, then the run-time obstacles `held`."""
        return [*self.profile.keepout_boxes_m(), *((b.min_m, b.max_m) for b in held)]

    def _held(self) -> list[msg.ObstacleBox]:
        """The controller's obstacles, read once (a callback may replace the message meanwhile)."""
        o = self.obstacles
        return [] if o is None else o.boxes

    def _follow_obstacles(self) -> None:
        """A new set of run-time obstacles: the next chunk's projection keeps the hand out of it."""
        held = self._held()
        if self.sampler is None or held == self.sampler_obstacles:
            return
        self.sampler.set_keepout_boxes(self._keepout_boxes(held))
        self.descent = GraspDescent.of(self.sampler) if self.spec.grasp.descent else None
        self.sampler_obstacles = held
        self.count("obstacle_updates")

    # -- state -------------------------------------------------------------------------------
    def _sampler_for(self, profile_id: str, episode: int):
        """The sampler (mapping + projector) of the mounted gripper, rebuilt on a swap or a new episode."""
        m = self.mounted
        if m is None or m.header.profile_id != profile_id:
            return None
        if self.sampler_key != (profile_id, episode):
            from gadp_stack.policy.policy import Sampler

            try:
                profile = GripperProfile.from_yaml(m.profile_yaml, m.source)
            except ProfileError:
                return None  # the controller validated it; a corrupted announcement is ignored
            c = self.spec.projection
            projection = dataclasses.replace(
                self.cfg.projection,
                enabled=c.enabled,
                mode=c.mode,
                eps_safe_m=self.profile.eps_safe_m,
                table_z_m=0.0,  # the cell frame's table top
            )
            held = self._held()
            sampler = Sampler(
                self.policy,
                profile,
                max(episode, 0),
                keepout_boxes=self._keepout_boxes(held),
                projection=projection,
                cell=self.profile.cell,
            )
            sampler.share_traced(self.traced_sampler)
            self.descent = GraspDescent.of(sampler) if self.spec.grasp.descent else None
            self.sampler, self.sampler_key = sampler, (profile_id, episode)
            self.sampler_obstacles = held
            self.mapping = GripperMapping(self.base, profile)
        return self.sampler

    def _encode(self, o: msg.Observation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rows = o.proprio.numpy().reshape(1, 7).astype(np.float64)
        state = (self.mapping.map_proprio(rows) if self.cfg.use_mapping else rows).astype(np.float32)[0]
        if self.spec.mapping.extended:
            state = extended_mapping.closed_jaw_state(state, rows[0], o.gripper_closed, self.held_width_cap_m)
        return o.points.numpy(), state, o.grasp_map.numpy()

    def _absorb(self, received_at: float, o: msg.Observation) -> None:
        """Keeps the observation history at action boundaries, as in training: an idle frame
        after another idle frame replaces it (the arm did not move)."""
        key = (o.header.profile_id, o.header.episode)
        other_key = key != self.sampler_key
        if self._sampler_for(*key) is None:
            self.unabsorbed = (received_at, o)
            return
        self.unabsorbed = None
        if other_key:
            self.history.clear()
        item = self._encode(o)
        if o.event == "idle" and self.last_event == "idle" and self.history:
            self.history[-1] = item
        else:
            self.history.append(item)
        self.last_event = o.event
        self.latest, self.latest_received_at = o, received_at

    def _should_plan(self) -> bool:
        o, st = self.latest, self.status
        if o is None or st is None or o.header.seq == self.used_obs_seq or not o.idle or st.queued != 0:
            return False
        if (
            st.state in ("swapping", "no_robot")
            or st.header.profile_id != o.header.profile_id
            or st.header.episode != o.header.episode
        ):
            return False
        if o.header.episode < 0:
            return False
        timed_out = time.monotonic() - self.last_sent_at > self.node_spec.inputs.chunk_timeout_s
        if self.last_sent_seq is None or timed_out or self.sent_episode != o.header.episode:
            return True  # nothing of ours is pending in this episode
        return st.last_chunk_seq >= self.last_sent_seq and o.last_command_seq == st.last_command_seq

    def _plan(self) -> None:
        started = time.perf_counter()
        o, sampler = self.latest, self.sampler  # the latest absorbed observation is the sampler's
        while len(self.history) < self.cfg.n_obs_steps:
            self.history.appendleft(self.history[0])
        points, state, maps = (np.stack(x) for x in zip(*self.history, strict=True))
        try:
            result = sampler.sample(points, state, maps, start_tcp=o.planning_origin.numpy())
        except ProjectionError:  # a non-finite chunk: nothing is sent, the next observation re-plans
            self.count("chunks_refused_by_projection")
            self.used_obs_seq = o.header.seq
            return
        actions, denoised, status = result.actions, result.denoised, result.projection_status
        if self.descent is not None:
            d = self.descent.apply(result, o.planning_origin.numpy(), o.gripper_closed)
            actions, denoised, status = d.actions, d.denoised, d.status
            if d.descent_m:
                self.count("grasp_descents")
            if d.refused:
                self.count("grasp_descents_refused_by_projection")
        seq = max(self.status.last_chunk_seq, self.last_sent_seq or 0) + 1
        self.profile_id, self.episode = o.header.profile_id, o.header.episode
        h = self.header()
        chunk = msg.ActionChunk(
            header=msg.Header(
                node=h.node, seq=seq, stamp_ns=h.stamp_ns, profile_id=h.profile_id, episode=h.episode
            ),
            obs_seq=o.header.seq,
            obs_stamp_ns=o.header.stamp_ns,
            t_obs=o.sim_time_s,
            dt=self.spec.rates.action_period_s,
            start_tcp=o.planning_origin,
            actions=msg.Array.of(actions),
            denoised=msg.Array.of(denoised),
            projection_status=status,
            compute_s=time.perf_counter() - started,
            wait_s=started - self.latest_received_at,
        )
        self.put(self.keys.chunk, chunk)
        self.used_obs_seq, self.last_sent_seq, self.last_sent_at = o.header.seq, seq, time.monotonic()
        self.sent_episode = o.header.episode

    def run(self) -> None:
        self.announce()
        while not self.stopping.is_set():
            self.beat()
            for received_at, o in self.observations.drain(POLL_S * 10):
                self._absorb(received_at, o)
            if self.unabsorbed is not None:
                self._absorb(*self.unabsorbed)
            if self._should_plan():
                self._follow_obstacles()
                self._plan()
