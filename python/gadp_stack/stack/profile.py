"""Typed YAML launch profiles (dora-rs style descriptors): unknown keys, wrong types, bad values
and missing files are errors naming the file and the key. `gadp launch-schema --write` keeps
the committed JSON schema in step with these models."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from gadp_stack.bus.messages import OBJECT_NAME_PATTERN
from gadp_stack.bus.settings import ZenohSettings
from gadp_stack.cell_profile import spec_of
from gadp_stack.core import (
    PROJECTION_MODES,
    ActionScheduler,
    CellError,
    CellProfile,
    SchedulerError,
    aggregation_names,
)
from gadp_stack.object_profile import shipped_object_names
from gadp_stack.obstacles import (
    MAX_RUNTIME_OBSTACLES,
    OBSTACLE_NAME_PATTERN,
    Obstacle,
    ObstacleError,
    check_obstacle,
    target_box,
)
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.stack.registry import CRITICAL, NODE_NAMES

if TYPE_CHECKING:
    from gadp_stack.policy.config import PolicyConfig


class LaunchProfileError(ValueError):
    """A launch profile that cannot be used: names the file, the key path and the value."""

    def __init__(self, file: str, key: str, message: str, value: object = None) -> None:
        self.file, self.key, self.value = file, key, value
        shown = "" if value is None else f" (value: {value!r})"
        super().__init__(f"{file}: {key}: {message}{shown}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RestartPolicy(_Strict):
    """At most `max_restarts` within any `window_s` (an Erlang supervisor's intensity and period):
    a node that fails now and then keeps running for days, one that keeps failing is given up."""

    policy: Literal["never", "on-failure", "always"] = "on-failure"
    max_restarts: int = Field(default=3, ge=0, le=100)
    window_s: float = Field(
        default=600.0, gt=0.0, le=86400.0, description="restarts older than this are forgiven"
    )
    backoff_s: float = Field(default=0.5, ge=0.0, le=60.0, description="first delay; doubles per restart")
    max_backoff_s: float = Field(default=5.0, ge=0.0, le=300.0)


class Inputs(_Strict):
    """A node's inputs (dora-rs style): timeouts in seconds, past which the node acts as if the
    input were gone (the controller holds the arm); the largest message it decodes; how many
    received messages wait for its loop (the oldest go first, counted)."""

    robot_state_timeout_s: float = Field(default=0.5, gt=0.0, le=60.0)
    chunk_timeout_s: float = Field(
        default=2.0, gt=0.0, le=60.0, description="policy: re-plan when a sent chunk is not seen by then"
    )
    # The largest message of the default profile, a camera frame, is about 110 KB.
    max_message_bytes: int = Field(
        default=4 * 2**20, ge=2**16, le=2**28, description="larger messages are refused before decoding"
    )
    queue_depth: int = Field(default=256, ge=1, le=65536, description="received messages kept for the loop")


class NodeSpec(_Strict):
    enabled: bool = True
    host: str = Field(default="local", description="`gadp run --host H` starts only the nodes of host H")
    restart: RestartPolicy = Field(default_factory=RestartPolicy)
    inputs: Inputs = Field(default_factory=Inputs)
    threads: int = Field(default=1, ge=1, le=64, description="torch/BLAS threads")
    args: list[str] = Field(default_factory=list, description="extra command-line arguments")
    env: dict[str, str] = Field(default_factory=dict)


# One `NodeSpec` field per registered node, so a new node needs no line here.
Processes = create_model(
    "Processes",
    __base__=_Strict,
    __module__=__name__,
    **{n: (NodeSpec, Field(default_factory=NodeSpec)) for n in NODE_NAMES},
)


class Rates(_Strict):
    action_period_s: float = Field(default=0.5, ge=0.05, le=5.0)
    servo_hz: float = Field(default=100.0, ge=100.0, le=2000.0)
    state_hz: float = Field(default=50.0, gt=0.0, le=500.0)
    controller_hz: float = Field(default=50.0, ge=5.0, le=1000.0)
    camera_hz: float = Field(default=5.0, ge=0.5, le=30.0)
    heartbeat_hz: float = Field(default=5.0, ge=0.5, le=100.0)


class Projection(_Strict):
    """How the policy's safety projection runs. What it keeps the fingertips from (the table, the
    bin, eps_safe, the cell's keep-out boxes and the arm's bounds) is the cell's: its profile
    (`cell:`), one set from the cell file to the motor."""

    mode: Literal[tuple(PROJECTION_MODES)] = "joint"
    enabled: bool = True


class SchedulerSettings(_Strict):
    aggregation: str = Field(
        default="latest_only",
        description="a name of the chunk aggregation registry (gadp_stack.core.aggregation_names())",
    )
    execution_offset_s: float = Field(
        default=0.25, ge=0.0, description="latency allowance before action 0 runs (the core bounds it)"
    )
    max_starved_s: float = Field(
        default=2.0, gt=0.0, le=60.0, description="hold this long without actions, then stop"
    )
    resume_on_fresh_chunk: bool = True
    swap_at: Literal["chunk_boundary", "action_boundary"] = "action_boundary"

    @field_validator("aggregation")
    @classmethod
    def _registered(cls, name: str) -> str:
        if name not in aggregation_names():
            raise ValueError(f"unknown aggregation {name!r}; registered: {', '.join(aggregation_names())}")
        return name

    @model_validator(mode="after")
    def _core_accepts(self) -> SchedulerSettings:
        """The offset's bound is the Rust scheduler's: it validates a scheduler built from it."""
        try:
            ActionScheduler(
                "validation", execution_offset_s=self.execution_offset_s, aggregation=self.aggregation
            )
        except SchedulerError as e:
            raise ValueError(str(e)) from None
        return self


class MappingSettings(_Strict):
    """The gripper mapping beyond the paper's height and width (`gadp eval --extended-mapping`,
    `PolicyRunner`): perception re-projects the wrist depth to where the base gripper's camera
    would sit (`policy/wrist_view.py`) and the policy reads a closed jaw's width unscaled. On by
    default (the shipped checkpoint's figures are measured with it; `gadp eval` turns it on wherever
    it applies): a checkpoint trained without the gripper mapping needs it set false."""

    extended: bool = Field(
        default=True,
        description="also map the wrist camera's view and the closed jaw's width (false: the paper's "
        "height and width mapping alone)",
    )
    cap_held_width: bool = Field(
        default=False,
        description="read the closed jaw's width as at most the widest object the checkpoint's record "
        "says it was trained on (`gadp eval --cap-held-width`, policy/held_width.py; needs extended)",
    )


class GraspSettings(_Strict):
    """How the jaw closes beyond the policy's own plan (`gadp eval --grasp-descent`,
    `policy/grasp_descent.py`). Off by default: the paper's policy closes where it learned to."""

    descent: bool = Field(
        default=False,
        description="before the jaw first closes, lower the open jaw to 3 mm above the safety "
        "projection's floor (the step certified by the projection, which must be enabled)",
    )


class EpisodeSettings(_Strict):
    object: str = Field(
        default="block",
        pattern=OBJECT_NAME_PATTERN,
        description="a shipped object's name (configs/objects/NAME.yaml; `gadp objects list`)",
    )
    randomize: bool = False
    first_seed: int = Field(
        default=EVALUATION_SEEDS.start,
        ge=EVALUATION_SEEDS.start,
        lt=EVALUATION_SEEDS.stop,
        description="the stack runs the policy: its episodes draw evaluation seeds, never training ones",
    )
    max_actions: int = Field(default=90, ge=1, le=10000)
    timeout_s: float = Field(
        default=120.0,
        gt=0.0,
        le=3600.0,
        description="wall-clock limit: past it the episode is reported failed",
    )

    @field_validator("object")
    @classmethod
    def _shipped_object(cls, name: str) -> str:
        if name not in (shipped := shipped_object_names()):
            raise ValueError(f"{name!r} is not a shipped object (configs/objects/: {', '.join(shipped)})")
        return name


class Render(_Strict):
    front_size: tuple[int, int] | None = Field(
        default=None,
        description="(height, width) px; default: the cell's (the policy was trained on 240x320)",
    )
    wrist_size: tuple[int, int] | None = Field(
        default=None,
        description="(height, width) px; default: the cell's (GG-CNN was trained on 120x160)",
    )
    point_count: int = Field(default=2048, ge=16, le=16384)


class SceneObstacle(_Strict):
    name: str = Field(pattern=OBSTACLE_NAME_PATTERN)
    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]


class EmulatorSettings(_Strict):
    obstacles: list[SceneObstacle] = Field(
        default_factory=list,
        max_length=MAX_RUNTIME_OBSTACLES,
        description="solid boxes the emulator builds into the cell (cell frame, m), as things standing "
        "in a real cell: the running stack keeps the hand out of them only once told, through "
        "obstacles/set (`gadp obstacles add`)",
    )


class Recording(_Strict):
    dir: str = "runs"
    rerun: bool = True
    bus_log: bool = True
    bus_log_max_mb: int = Field(
        default=1024,
        ge=1,
        le=1_000_000,
        description="the bus log rolls over to bus.log.1 at this size (MB): at most twice it on disk",
    )


class LaunchProfile(_Strict):
    """A whole stack: what runs where, at which rates, with which gripper and checkpoint."""

    version: Literal[1] = 1
    name: str = Field(min_length=1)
    namespace: str = Field(default="gadp", pattern=r"^[A-Za-z0-9_\-]+$")
    gripper: str = Field(description="gripper name (G3) or profile path, relative to this file")
    cell: str = Field(
        default="panda",
        description="cell profile name (panda: configs/cells/panda.yaml) or path, relative to this file",
    )
    checkpoint: str = Field(description="policy checkpoint, relative to this file")
    ggcnn: str = Field(description="GG-CNN weights, relative to this file")
    zenoh: dict[str, ZenohSettings] = Field(
        default_factory=lambda: {"local": ZenohSettings()}, description="Zenoh session per host"
    )
    rates: Rates = Field(default_factory=Rates)
    projection: Projection = Field(default_factory=Projection)
    scheduler: SchedulerSettings = Field(default_factory=SchedulerSettings)
    mapping: MappingSettings = Field(default_factory=MappingSettings)
    grasp: GraspSettings = Field(default_factory=GraspSettings)
    episode: EpisodeSettings = Field(default_factory=EpisodeSettings)
    render: Render = Field(default_factory=Render)
    emulator: EmulatorSettings = Field(default_factory=EmulatorSettings)
    record: Recording = Field(default_factory=Recording)
    processes: Processes = Field(default_factory=Processes)
    startup_timeout_s: float = Field(default=60.0, gt=0.0, le=600.0)

    @model_validator(mode="before")
    @classmethod
    def _no_constraint_copy(cls, raw):
        if isinstance(raw, dict) and "constraints" in raw:
            raise ValueError(
                "the safety constraints are the cell's: eps_safe_m and keepout_boxes go in its profile "
                "(`cell:`, configs/cells/, under safety:), mode and enabled under projection:"
            )
        return raw

    @field_validator("rates")
    @classmethod
    def _whole_ticks(cls, r: Rates) -> Rates:
        ticks = r.action_period_s * r.servo_hz
        if abs(ticks - round(ticks)) > 1e-9:
            raise ValueError(f"action_period_s * servo_hz = {ticks}: must be a whole number of servo ticks")
        return r

    @model_validator(mode="after")
    def _hosts_known(self) -> LaunchProfile:
        for name in NODE_NAMES:
            spec = self.node(name)
            if spec.enabled and spec.host not in self.zenoh:
                raise ValueError(
                    f"processes.{name}.host = {spec.host!r}: no zenoh.{spec.host} session is defined"
                )
        for name in CRITICAL:
            if not self.node(name).enabled:
                raise ValueError(f"processes.{name}.enabled = false: the stack cannot run without it")
        if self.grasp.descent and not self.projection.enabled:
            raise ValueError(
                "grasp.descent = true with projection.enabled = false: the descent is certified by "
                "the safety projection"
            )
        if self.mapping.cap_held_width and not self.mapping.extended:
            raise ValueError(
                "mapping.cap_held_width = true with mapping.extended = false: the cap holds the extended "
                "mapping's closed-jaw width reading"
            )
        return self

    def hosts(self) -> list[str]:
        return sorted({self.node(n).host for n in NODE_NAMES if self.node(n).enabled})

    def nodes_on(self, host: str) -> list[str]:
        return [n for n in NODE_NAMES if self.node(n).enabled and self.node(n).host == host]

    def node(self, name: str) -> NodeSpec:
        return getattr(self.processes, name)


class ResolvedProfile(BaseModel):
    """A validated profile with its file paths resolved and checked."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    source: Path
    spec: LaunchProfile
    gripper_path: Path
    cell: CellProfile

    @property
    def eps_safe_m(self) -> float:
        return spec_of(self.cell).safety.eps_safe_m

    def keepout_boxes_m(self) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """The bin's walls and floor, then the cell's own boxes."""
        return self.cell.keepout_boxes()

    checkpoint_path: Path
    ggcnn_path: Path

    def scene_obstacles(self) -> tuple[Obstacle, ...]:
        """The solids the emulator builds into the cell (`emulator.obstacles`), checked against the
        cell when the profile was loaded."""
        return tuple(Obstacle(o.name, o.min_m, o.max_m) for o in self.spec.emulator.obstacles)


def _key(loc: tuple) -> str:
    return ".".join(str(p) for p in loc) or "<root>"


def load_profile(
    path: str | Path, gripper_override: str | None = None, namespace: str | None = None
) -> ResolvedProfile:
    """Reads, validates and resolves a launch profile; raises LaunchProfileError. `namespace`
    replaces the profile's (to run two stacks side by side). The checkpoint file must exist; what
    it holds is checked where it is loaded (check_stack_checkpoint), so that validating a profile
    never imports torch."""
    from gadp_stack.core import GripperProfile, ProfileError
    from gadp_stack.paths import cell_profile_path, gripper_profile_path

    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as e:
        raise LaunchProfileError(str(path), "<file>", f"cannot read: {e.strerror}") from e
    except yaml.YAMLError as e:
        raise LaunchProfileError(str(path), "<file>", f"not YAML: {e}") from e
    if not isinstance(raw, dict):
        raise LaunchProfileError(str(path), "<root>", "expected a mapping", type(raw).__name__)
    if namespace is not None:
        raw["namespace"] = namespace
    try:
        spec = LaunchProfile.model_validate(raw)
    except ValidationError as e:
        err = e.errors()[0]
        value = err.get("input") if err["type"] != "missing" else None
        if isinstance(value, dict):
            value = None
        raise LaunchProfileError(str(path), _key(err["loc"]), err["msg"], value) from e

    def resolve(key: str, given: str, named=None, base: Path = path.parent) -> Path:
        """Paths in the profile are relative to its file, a command-line path to the working
        folder; a bare name (G3, panda) is resolved by `named` (configs/grippers/, configs/cells/)."""
        p = named(given) if named else Path(given)
        if not p.is_absolute() and not (named and p != Path(given)):
            p = (base / p).resolve()
        if not p.is_file():
            raise LaunchProfileError(str(path), key, f"file not found: {p}", given)
        return p

    gripper_key = "gripper" if gripper_override is None else "--gripper"
    gripper = resolve(
        gripper_key,
        gripper_override or spec.gripper,
        named=gripper_profile_path,
        base=path.parent if gripper_override is None else Path.cwd(),
    )
    try:
        GripperProfile.load(gripper)
    except ProfileError as e:
        raise LaunchProfileError(str(path), gripper_key, f"refused gripper profile: {e}", str(gripper)) from e
    cell_path = resolve("cell", spec.cell, named=cell_profile_path)
    try:
        cell = CellProfile.load(cell_path)
    except CellError as e:
        raise LaunchProfileError(str(path), "cell", f"refused cell profile: {e}", str(cell_path)) from e
    for i, o in enumerate(spec.emulator.obstacles):
        key = f"emulator.obstacles.{i}"
        try:
            check_obstacle(o.name, o.min_m, o.max_m, target_box(spec_of(cell)), key)
        except ObstacleError as e:
            raise LaunchProfileError(str(path), key, str(e), o.name) from e
    return ResolvedProfile(
        source=path.resolve(),
        spec=spec,
        gripper_path=gripper,
        cell=cell,
        checkpoint_path=resolve("checkpoint", spec.checkpoint),
        ggcnn_path=resolve("ggcnn", spec.ggcnn),
    )


def check_stack_checkpoint(profile: ResolvedProfile, cfg: PolicyConfig | None = None) -> None:
    """The stack runs a checkpoint that reads G*: its frames carry the wrist depth GG-CNN reads,
    no wrist RGB, and the baselines run in `gadp eval`; the extended mapping extends a checkpoint's
    own mapping. Checked where the checkpoint is read, never by `load_profile` (which an operator
    command such as `gadp gripper set` runs, and which must not import torch): by `gadp run` before
    any node starts, and by the policy node with the config of the policy it loaded (`cfg`; None
    reads it from the file). Raises LaunchProfileError naming the `checkpoint` key."""
    file, given = str(profile.source), profile.spec.checkpoint
    if cfg is None:
        from gadp_stack.policy.checkpoint import read_config

        try:
            cfg = read_config(profile.checkpoint_path)
        except (OSError, ValueError) as e:
            raise LaunchProfileError(file, "checkpoint", f"unreadable policy checkpoint: {e}", given) from e
    if not cfg.use_gstar:
        raise LaunchProfileError(
            file,
            "checkpoint",
            f"a {cfg.method} checkpoint (wrist input {cfg.wrist_input}): the stack runs one that reads "
            "G*; evaluate baselines with gadp eval --method",
            given,
        )
    if profile.spec.mapping.extended and not cfg.use_mapping:
        raise LaunchProfileError(
            file,
            "mapping.extended",
            "the checkpoint runs without the gripper mapping: nothing to extend",
            given,
        )
    if profile.spec.mapping.cap_held_width:
        from gadp_stack.policy.held_width import HeldWidthError, held_width_cap_m

        try:
            held_width_cap_m(profile.checkpoint_path)
        except HeldWidthError as e:
            raise LaunchProfileError(file, "mapping.cap_held_width", str(e), given) from e


def json_schema() -> dict:
    return LaunchProfile.model_json_schema()
