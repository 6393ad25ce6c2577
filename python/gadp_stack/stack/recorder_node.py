"""The `recorder` node: writes every bus message to the raw bus log and a rerun.io recording
(point cloud, G*, denoised vs projected chunk as TCP paths, the table plane and safety floor, the
TCP trail). `rerun RUN_DIR/recording.rrd` opens it."""

from __future__ import annotations

import time

import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import RecordWriter
from gadp_stack.cell_profile import spec_of
from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.stack.node import Node

BUS_LOG_NAME = "bus.log"
BYTES_PER_MB = 1_000_000
RERUN_NAME = "recording.rrd"


def chunk_path(start_tcp: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The cumulative TCP path of a chunk of relative actions, from its start point."""
    return np.vstack([start_tcp, start_tcp + np.cumsum(actions[:, :3], axis=0)])


def open_recording(rr, path, recording_id: str):
    """The recorder's RecordingStream, streaming to the file `path`, without an RRD footer.

    The footer is a manifest of every chunk in the file, which rerun's FileSink keeps in memory
    until the file is closed; the recorder cuts a chunk per entity at every batcher tick for as
    long as the stack runs, so with the footer its RSS grew all run long (+35.8 % over a 60-minute
    soak; streaming 24 000 small chunks grew a process by 10 MB with the footer and not at all
    without it). The file still holds every chunk: the viewer and `rerun rrd print` read it as
    they read a live stream, and `rerun rrd optimize` writes a compacted copy with a footer.
    """
    rec = rr.RecordingStream("gadp-stack", recording_id=recording_id)
    rec.save(str(path), write_footer=False)
    return rec


class RecorderNode(Node):
    name = "recorder"

    def __init__(self, profile, host, run_dir) -> None:
        super().__init__(profile, host, run_dir)
        rec = self.spec.record
        self.samples = self.inbox("samples")
        self.bus_log = (
            RecordWriter(run_dir / BUS_LOG_NAME, max_bytes=rec.bus_log_max_mb * BYTES_PER_MB)
            if rec.bus_log
            else None
        )
        self.rr = None
        self.mounted: GripperProfile | None = None  # from gripper/mounted, for the fingertip
        self.obstacles: list[msg.ObstacleBox] = []  # the run-time obstacles last shown
        if rec.rerun:
            import rerun as rr

            self.rr = rr
            # A restarted recorder starts a file of its own rather than overwrite the first.
            name = RERUN_NAME if not self.restarts else RERUN_NAME.replace(".rrd", f"-{self.restarts}.rrd")
            self.rec = open_recording(rr, run_dir / name, run_dir.name)
            self._log_table()
        self.session.declare_subscriber(self.keys.all, self._on_sample)

    def _on_sample(self, sample) -> None:
        payload = sample.payload.to_bytes()
        if len(payload) > self.limits.max_message_bytes:
            self.count("refused:oversized")  # the bus log keeps what was sent, within the size limit
            return
        self.samples.put((time.time_ns(), str(sample.key_expr), payload))

    def _log_table(self) -> None:
        """The cell as the projection sees it: the table's top, the safety floor eps_safe above it,
        and every keep-out box (the bin's walls and floor, the cell's own)."""
        rr, eps_safe = self.rr, self.profile.eps_safe_m
        table = spec_of(self.profile.cell).table
        center, (hx, hy, _) = table.center_xy_m, table.half_size_m
        self.rec.log(
            "world/table",
            rr.Boxes3D(
                centers=[[*center, -0.005]],  # the top at the cell frame's z = 0
                half_sizes=[[hx, hy, 0.005]],
                colors=[[120, 100, 80]],
                fill_mode="solid",
            ),
            static=True,
        )
        floor = eps_safe
        self.rec.log(
            "world/safety_floor",
            rr.Boxes3D(centers=[[*center, floor]], half_sizes=[[hx, hy, 0.0]], colors=[[255, 60, 60, 80]]),
            static=True,
        )
        boxes = self.profile.keepout_boxes_m()
        self.rec.log(
            "world/keepout_boxes",
            rr.Boxes3D(
                mins=[b[0] for b in boxes],
                sizes=[[hi - lo for lo, hi in zip(*b, strict=True)] for b in boxes],
                colors=[[255, 140, 0, 120]],
            ),
            static=True,
        )

    def _log(self, key: str, m) -> None:
        rr, rec = self.rr, self.rec
        if isinstance(m, msg.RobotState):
            rec.set_time("robot_time", duration=m.sim_time_s)
            tcp = m.tcp.numpy()
            rec.log("world/tcp", rr.Points3D([tcp], radii=0.006, colors=[[40, 200, 40]]))
            if self.mounted is not None:  # the lowest fingertip point of the mounted gripper
                tip = tcp - [0.0, 0.0, self.mounted.fingertip_below_tcp_m]
                rec.log("world/fingertip", rr.Points3D([tip], radii=0.004, colors=[[255, 60, 60]]))
                rec.log("safety/fingertip_above_table_m", rr.Scalars(float(tip[2])))
                rec.log("safety/eps_safe_m", rr.Scalars(self.profile.eps_safe_m))
        elif isinstance(m, msg.Observation):
            rec.set_time("robot_time", duration=m.sim_time_s)
            rec.log("world/point_cloud", rr.Points3D(m.points.numpy(), radii=0.003))
            rec.log("perception/gstar", rr.Image(m.grasp_map.numpy()[0]))
        elif isinstance(m, msg.ActionChunk):
            rec.set_time("robot_time", duration=m.t_obs)
            start = m.start_tcp.numpy()
            rec.log(
                "world/chunk/denoised",
                rr.LineStrips3D([chunk_path(start, m.denoised.numpy())], colors=[[250, 160, 0]], radii=0.002),
            )
            rec.log(
                "world/chunk/projected",
                rr.LineStrips3D([chunk_path(start, m.actions.numpy())], colors=[[0, 140, 255]], radii=0.002),
            )
            rec.log("policy/projection_status", rr.TextLog(m.projection_status))
        elif isinstance(m, msg.EpisodeEnd):
            rec.log("episodes", rr.TextLog(f"episode {m.header.episode}: {m.reason} {m.outcome_json}"))
        elif isinstance(m, msg.Obstacles) and m.boxes != self.obstacles:  # announced every second
            self.obstacles = m.boxes
            rec.log(
                "world/obstacles",
                rr.Boxes3D(
                    mins=[b.min_m for b in m.boxes],
                    sizes=[[hi - lo for lo, hi in zip(b.min_m, b.max_m, strict=True)] for b in m.boxes],
                    labels=[b.name for b in m.boxes],
                    colors=[[200, 40, 200, 120]],
                ),
            )
            names = ", ".join(b.name for b in m.boxes) or "none"
            rec.log("episodes", rr.TextLog(f"obstacles (revision {m.revision}): {names}"))
        elif isinstance(m, msg.GripperMounted) and (
            self.mounted is None or self.mounted.id != m.header.profile_id
        ):  # announced every second: an event only when it changes
            try:
                self.mounted = GripperProfile.from_yaml(m.profile_yaml, m.source)
            except ProfileError:
                return
            rec.log("episodes", rr.TextLog(f"gripper mounted: {m.name} ({m.header.profile_id})"))

    def run(self) -> None:
        self.announce()
        last_flush = time.monotonic()
        while not self.stopping.is_set():
            self.beat()
            for stamp, key, payload in self.samples.drain(0.05):
                if self.bus_log is not None:
                    rotations = self.bus_log.rotations
                    self.bus_log.write(stamp, key, payload)
                    if self.bus_log.rotations > rotations:
                        self.count("bus_log:rotated")
                if self.rr is not None and payload:
                    try:
                        self._log(key, msg.decode(payload, key))
                    except msg.SchemaError:
                        pass  # raw bytes are in the bus log; rerun shows schema messages only
            if time.monotonic() - last_flush > 0.5 and self.bus_log is not None:
                self.bus_log.flush()
                last_flush = time.monotonic()

    def close(self) -> None:
        if self.bus_log is not None:
            self.bus_log.close()
        if self.rr is not None:
            self.rec.flush()
        super().close()
