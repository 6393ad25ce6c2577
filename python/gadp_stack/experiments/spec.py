"""The evaluation spec: everything `gadp eval` was asked, built once (by the CLI or a caller),
validated whole before any worker starts, and passed as it is to the workers, the records and the
reports. A new option is one field here and one check in `_refusals`.

`EvalSpec` checks what it can without reading a file (names, ranges, combinations); the
checkpoint-dependent checks are `experiments.evaluate.protocol_for`'s, and the gripper files and
their builds are checked by `experiments.evaluate.check_cells`, all before the first episode."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from gadp_stack.cell_profile import load_cell, spec_of
from gadp_stack.core import PROJECTION_MODES, CellError, CellProfile, ObjectError, ObjectProfile
from gadp_stack.object_profile import load_object, shipped_object_names
from gadp_stack.obstacles import MAX_RUNTIME_OBSTACLES, Obstacle, ObstacleError, parse_obstacle, target_box
from gadp_stack.paths import object_profile_path
from gadp_stack.seeds import EVALUATION_SEEDS, SeedRangeError, evaluation_split
from gadp_stack.sim.grippers import FINGERTIP_REACH_ERROR_MAX_M
from gadp_stack.sim.scene import (
    PROCEDURAL_OBJECT,
    TABLE_HEIGHT_ERROR_MAX_M,
    TCP_LENGTH_ERROR_MAX_M,
    SceneConfig,
)


class EvaluationError(ValueError):
    """An evaluation that would not be evidence or could not run (a trained-on seed, a mismatched
    ablation, an unknown object, a missing profile file, an output folder of another protocol); the
    message names the option or file and the value."""


@dataclass(frozen=True)
class Ablation:
    """What an ablation switches off (the paper's "Ours w/o Projection" turns off both the mapping
    and the projection: `paper-no-projection`; `paper-mapping` keeps the paper's eq. 5 but drops
    the mount's rotation and offset terms, so the arm holds the flange as if a bent hand sat
    straight)."""

    mapping: bool = True
    projection: bool = True
    needs_rgb_checkpoint: bool = False  # wrist RGB instead of G*: a checkpoint trained that way
    mount_compensation: bool = True


ABLATIONS = {
    "none": Ablation(),
    "no-mapping": Ablation(mapping=False),
    "no-projection": Ablation(projection=False),
    "paper-no-projection": Ablation(mapping=False, projection=False),
    "no-gstar": Ablation(needs_rgb_checkpoint=True),
    "paper-mapping": Ablation(mount_compensation=False),
}


@dataclass(frozen=True)
class BuildErrors:
    """Deliberate differences between the cell the emulator builds and the one the profiles, the
    policy and the projection believe in (metres): each gripper built `tcp_length_m` longer, the
    table's top `table_height_m` higher, the fingertips reaching `fingertip_reach_m` lower."""

    tcp_length_m: float = 0.0
    table_height_m: float = 0.0
    fingertip_reach_m: float = 0.0

    def refusals(self) -> list[str]:
        bounds = (
            ("--calibration-error-mm", self.tcp_length_m, TCP_LENGTH_ERROR_MAX_M),
            ("--table-height-error-mm", self.table_height_m, TABLE_HEIGHT_ERROR_MAX_M),
            ("--fingertip-reach-error-mm", self.fingertip_reach_m, FINGERTIP_REACH_ERROR_MAX_M),
        )
        return [
            f"{option} {1e3 * value:g}: expected within +-{1e3 * limit:g} mm"
            for option, value, limit in bounds
            if not abs(value) <= limit  # NaN fails this too
        ]


@dataclass(frozen=True)
class EvalSpec:
    """One evaluation. `grippers` are names (`G3`, under configs/grippers/) or profile paths;
    `projection_steps` None keeps the checkpoint's; `method` None takes the checkpoint's (given,
    it must be the checkpoint's); `extended_mapping` None: on wherever it applies; `ray_address`
    runs the episodes on that Ray cluster instead of `workers` local processes."""

    checkpoint: Path
    out: Path
    grippers: tuple[str, ...]
    objects: tuple[str, ...]
    trials: int
    first_seed: int = EVALUATION_SEEDS.start
    randomize: bool = False
    method: str | None = None
    ablation: str = "none"
    mode: str = "joint"
    projection_steps: int | None = None
    wrist_self_filter: bool = True
    extended_mapping: bool | None = None
    align_jaw: bool = False
    grasp_descent: bool = False
    cap_held_width: bool = False
    # Obstacles built into every scene and kept out of by the projection, `x0,y0,z0,x1,y1,z1` (m)
    # each (`--obstacle`); parsed against the cell into `obstacle_boxes`.
    obstacles: tuple[str, ...] = ()
    errors: BuildErrors = field(default_factory=BuildErrors)
    videos: int = 0
    device: str = "cpu"
    workers: int = 2
    ray_address: str | None = None
    cell: str = "panda"  # a cell profile's name (configs/cells/) or path
    cell_profile: CellProfile | None = field(default=None, compare=False, repr=False)  # read from `cell`
    # The objects as read from `objects` (names under configs/objects/ or paths), in order.
    object_profiles: tuple[ObjectProfile, ...] = field(default=(), init=False, compare=False, repr=False)
    obstacle_boxes: tuple[Obstacle, ...] = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        refused = self._refusals()
        if refused:
            raise EvaluationError("; ".join(refused))

    def _refusals(self) -> list[str]:
        """Every option that is wrong on its own or with another, named with its value."""
        out = []
        if not self.grippers or any(not g for g in self.grippers):
            out.append(f"--grippers {','.join(self.grippers)!r}: expected names or profile paths")
        if len(set(self.grippers)) != len(self.grippers):
            out.append(f"--grippers {','.join(self.grippers)}: a gripper is named twice")
        out += self._object_refusals()
        if self.trials < 1:
            out.append(f"--trials {self.trials}: expected at least 1 trial per cell")
        else:
            try:
                evaluation_split(self.first_seed, self.trials)
            except SeedRangeError as e:
                out.append(f"--seed {self.first_seed}: {e}")
        if self.ablation not in ABLATIONS:
            out.append(f"--ablation {self.ablation!r}: expected one of {sorted(ABLATIONS)}")
        if self.mode not in PROJECTION_MODES:
            out.append(f"--mode {self.mode!r}: expected one of {list(PROJECTION_MODES)}")
        if self.projection_steps is not None and self.projection_steps < 1:
            out.append(f"--projection-steps {self.projection_steps}: expected at least 1 DDIM step")
        if self.grasp_descent and not ABLATIONS[self.ablation].projection:
            out.append(
                f"--grasp-descent with --ablation {self.ablation}: the descent is certified by the "
                "safety projection, which that ablation turns off"
            )
        if self.cap_held_width and self.extended_mapping is False:
            out.append(
                "--cap-held-width with --no-extended-mapping: the cap holds the extended mapping's "
                "closed-jaw width reading"
            )
        out += self.errors.refusals()
        if not self.wrist_self_filter:
            # Unfiltered, the fingers nearer the wrist camera than the shift would land behind it,
            # and they are the nearest thing around G*'s centre: their width, not the object's.
            if self.extended_mapping:
                out.append("--extended-mapping needs the wrist self-filter (drop --no-wrist-self-filter)")
            if self.align_jaw:
                out.append("--align-jaw needs the wrist self-filter (drop --no-wrist-self-filter)")
        if not 0 <= self.videos <= self.trials:
            out.append(f"--videos {self.videos}: expected 0..{max(self.trials, 0)} (trials per cell)")
        if not re.fullmatch(r"auto|cpu|cuda(:[0-9]+)?", self.device):
            out.append(f"--device {self.device!r}: expected auto, cpu, cuda or cuda:N")
        if self.ray_address is None and self.workers < 1:
            out.append(f"--workers {self.workers}: expected at least 1 worker process")
        if self.ray_address is not None and not self.ray_address.strip():
            out.append("--ray '': expected a cluster address (host:port or auto)")
        try:
            # Read once: workers (and Ray nodes, whose folders differ) get the cell itself, and a
            # file edited mid-run changes no episode of this one.
            object.__setattr__(self, "cell_profile", load_cell(self.cell))
        except CellError as e:
            out.append(f"--cell {self.cell}: {e}")
            return out
        out += self._obstacle_refusals()
        return out

    def _obstacle_refusals(self) -> list[str]:
        """Each `--obstacle` that is not a box of the cell, or that a scene of the evaluation cannot
        stand (where one of its objects may lie, or over the bin), named with the rule."""
        if len(self.obstacles) > MAX_RUNTIME_OBSTACLES:
            return [f"--obstacle: {len(self.obstacles)} given, at most {MAX_RUNTIME_OBSTACLES}"]
        out, boxes = [], []
        for i, text in enumerate(self.obstacles):
            try:
                boxes.append(parse_obstacle(text, target_box(spec_of(self.cell_profile)), i))
            except ObstacleError as e:
                out.append(str(e))
        object.__setattr__(self, "obstacle_boxes", tuple(boxes))
        every_object_read = len(self.object_profiles) == len(self.objects)  # else refused already
        for name in self.objects if not out and boxes and every_object_read else ():
            try:
                SceneConfig(object=name, cell=self.cell_profile, obstacles=tuple(boxes))
            except ValueError as e:
                out.append(f"--obstacle with --objects {name}: {e}")
        return out

    def _object_refusals(self) -> list[str]:
        """Each object that is not a readable, valid object profile, named with the core's reason."""
        if not self.objects or len(set(self.objects)) != len(self.objects):
            return [f"--objects {','.join(self.objects)!r}: expected distinct object names or paths"]
        out, profiles = [], []
        for name in self.objects:
            if name == PROCEDURAL_OBJECT:
                out.append(
                    f"--objects {name}: procedural shapes are GG-CNN's label objects, drawn per render "
                    "(`gadp train-grasp`); an evaluation takes object profiles (`gadp objects list`)"
                )
                continue
            if "/" not in name and not object_profile_path(name).exists():
                shipped = ", ".join(shipped_object_names())
                out.append(f"--objects {name!r}: unknown object, expected one of {shipped} or an object file")
                continue
            try:
                profiles.append(load_object(name))
            except ObjectError as e:
                out.append(f"--objects {name}: {e}")
        object.__setattr__(self, "object_profiles", tuple(profiles))
        return out

    def load_cell(self) -> CellProfile:
        """The cell every episode runs in, as read (and validated by the core) when the spec was built."""
        return self.cell_profile

    @property
    def seeds(self) -> range:
        return range(self.first_seed, self.first_seed + self.trials)

    def jobs(self) -> list[tuple[str, str, int, int]]:
        """`(gripper, object, trial, seed)` of every episode, in the order the records keep."""
        return [(g, o, t, s) for g in self.grippers for o in self.objects for t, s in enumerate(self.seeds)]
