"""The `perception` node: camera frame -> the policy's point subset and the gripper-agnostic G*
map (GG-CNN quality on the wrist depth, the paper's filter). Always works on the newest frame:
an older one waiting behind it is dropped, never queued. With the extended mapping
(`mapping.extended`) the wrist depth is first re-projected to where the base gripper's camera
would sit above the mounted gripper's TCP; a frame of a gripper whose mount message has not
arrived yet is skipped (the policy could not use it either)."""

from __future__ import annotations

import sys
import threading
import time

import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.core import GripperMapping, GripperProfile, ProfileError
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.policy import extended_mapping
from gadp_stack.stack.node import Node


class PerceptionNode(Node):
    name = "perception"

    def __init__(self, profile, host, run_dir) -> None:
        super().__init__(profile, host, run_dir)
        from gadp_stack.torch_runtime import torch

        torch.set_num_threads(self.node_spec.threads)
        from gadp_stack.grasp.ggcnn import GraspPredictor
        from gadp_stack.policy.checkpoint import read_config
        from gadp_stack.policy.observation import ObservationPipeline

        cfg = read_config(profile.checkpoint_path)
        self.cloud_self_filter = cfg.self_filter
        self.pipeline = ObservationPipeline(cfg, GraspPredictor(profile.ggcnn_path))
        self.base = GripperProfile.load(BASE_GRIPPER)
        self.mappings: dict[str, GripperMapping] = {}  # per mounted profile id (extended mapping)
        self._latest: msg.Frame | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self.session.declare_subscriber(self.keys.frame, self._on_frame)
        if self.spec.mapping.extended:
            self.session.declare_subscriber(self.keys.gripper_mounted, self._on_mounted)

    def _on_frame(self, sample) -> None:
        if (frame := self.read(sample, msg.Frame)) is not None:
            with self._lock:
                if self._latest is not None:
                    self.count("frames_dropped")
                self._latest = frame
            self._wake.set()

    def _on_mounted(self, sample) -> None:
        if (m := self.read(sample, msg.GripperMounted)) is None:
            return
        try:
            mounted = GripperProfile.from_yaml(m.profile_yaml, m.source)
        except ProfileError:
            self.count("refused:gripper_mounted")  # the controller validated it: a corrupted copy
            return
        if mounted.id == m.header.profile_id:
            self.mappings[mounted.id] = GripperMapping(self.base, mounted)

    def process(self, f: msg.Frame) -> msg.Observation | None:
        """The observation of frame `f`; None for a frame the extended mapping cannot map yet or
        whose point cloud is not the kind the checkpoint was trained on (raw or self-filtered)."""
        t0 = time.perf_counter()
        if f.point_cloud_self_filtered != self.cloud_self_filter:
            if "refused:point_cloud_filter" not in self.counter_totals():  # all may follow: say why once
                given, trained = _cloud_kind(f.point_cloud_self_filtered), _cloud_kind(self.cloud_self_filter)
                print(
                    f"perception: refusing frames with a {given} point cloud: "
                    f"{self.profile.checkpoint_path} was trained on a {trained} one",
                    file=sys.stderr,
                    flush=True,
                )
            self.count("refused:point_cloud_filter")
            return None
        depth = f.wrist_depth.numpy()
        if self.spec.mapping.extended:
            mapping = self.mappings.get(f.header.profile_id)
            if mapping is None:
                self.count("frames_before_mount")
                return None
            depth = extended_mapping.wrist_depth(depth, mapping)
        points = self.pipeline.points(f.point_cloud.numpy()[None])[0]
        depth = depth[None]
        grasp_map = self.pipeline.maps(depth, np.zeros((*depth.shape, 3), np.uint8))[0]
        self.profile_id, self.episode = f.header.profile_id, f.header.episode
        return msg.Observation(
            header=self.header(),
            frame_seq=f.header.seq,
            frame_stamp_ns=f.header.stamp_ns,
            event=f.event,
            sim_time_s=f.sim_time_s,
            points=msg.Array.of(points),
            grasp_map=msg.Array.of(grasp_map.astype(np.float32)),
            proprio=f.proprio,
            planning_origin=f.planning_origin,
            idle=f.idle,
            last_command_seq=f.last_command_seq,
            perception_s=time.perf_counter() - t0,
            gripper_closed=f.gripper_closed,
        )

    def run(self) -> None:
        self.announce()
        while not self.stopping.is_set():
            self.beat()
            if not self._wake.wait(0.05):
                continue
            with self._lock:
                frame, self._latest = self._latest, None
                self._wake.clear()
            if frame is not None and (observation := self.process(frame)) is not None:
                self.put(self.keys.observation, observation)


def _cloud_kind(self_filtered: bool) -> str:
    return "self-filtered" if self_filtered else "raw"
