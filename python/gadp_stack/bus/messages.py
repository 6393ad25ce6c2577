"""The bus's message schema, version `SCHEMA_VERSION`: msgspec structs encoded as MessagePack.

Every message is a map with a `type` tag and a `header` (schema version, sending node, per-node
sequence number, wall-clock send time, gripper profile id, episode). Arrays travel as
`[dtype, shape, raw little-endian bytes]`, so any MessagePack client can read them (numpy:
`np.frombuffer(data, dtype).reshape(shape)`). The README's bus section lists every type.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Annotated, Literal

import msgspec

if TYPE_CHECKING:
    import numpy as np
from gadp_stack.core import ACTION_DIM

SCHEMA_VERSION = 1
NUMERIC_KINDS = "biuf"  # bool, int, unsigned, float: never objects or strings


class SchemaError(ValueError):
    """A payload that is not a message of this schema version (names the key and the reason)."""


class Array(msgspec.Struct, array_like=True, frozen=True):
    """An n-d array: numpy dtype string (little-endian), shape, raw bytes."""

    dtype: str
    shape: tuple[int, ...]
    data: bytes

    @classmethod
    def of(cls, a: np.ndarray) -> Array:
        import numpy as np  # here, not at the top: an observer that reads only headers needs no numpy

        a = np.asarray(a)
        if a.dtype.byteorder == ">":
            a = a.astype(a.dtype.newbyteorder("<"))
        return cls(a.dtype.str, tuple(int(n) for n in a.shape), a.tobytes(order="C"))

    def numpy(self) -> np.ndarray:
        import numpy as np

        try:
            dtype = np.dtype(self.dtype)
        except TypeError as e:
            raise SchemaError(f"array dtype {self.dtype!r} is not a numpy dtype") from e
        if dtype.kind not in NUMERIC_KINDS:
            raise SchemaError(f"array dtype {self.dtype!r} is not numeric")
        if len(self.data) % dtype.itemsize:
            raise SchemaError(f"array of {len(self.data)} bytes is not a whole number of {self.dtype}")
        out = np.frombuffer(self.data, dtype=dtype)
        # Python integers (no overflow), and no dimension larger than the values carried: numpy
        # refuses to even describe an empty array of shape (0, 2**64 - 1).
        fits = all(0 <= n <= max(out.size, 1) for n in self.shape) and out.size == math.prod(self.shape)
        if not fits:
            raise SchemaError(f"array of shape {self.shape} carries {out.size} {self.dtype} values")
        return out.reshape(self.shape)


class Header(msgspec.Struct, frozen=True):
    """Who sent it, when (wall clock, ns since the epoch) and for which gripper and episode."""

    node: str
    seq: int
    stamp_ns: int
    profile_id: str
    episode: int
    schema: int = SCHEMA_VERSION


def _snake(name: str) -> str:
    return "".join("_" + c.lower() if c.isupper() and i else c.lower() for i, c in enumerate(name))


class _Message(msgspec.Struct, frozen=True, tag_field="type", tag=_snake):
    header: Header


class RobotState(_Message, frozen=True):
    """The arm at servo rate. `sim_time_s` is the robot clock; `planning_origin` is where the next
    action starts from (see PandaSim.planning_origin); `last_command_seq` the newest command it
    has started; `idle` whether no action is running."""

    sim_time_s: float
    proprio: Array
    tcp: Array
    planning_origin: Array
    gripper_closed: bool
    idle: bool
    last_command_seq: int
    reflex: bool


class Frame(_Message, frozen=True):
    """Camera data at an action boundary (`event` = "action_end") or, while idle, once per action
    period (`event` = "idle"). `gripper_closed`: the gripper is commanded closed (absent from
    frames recorded before the field: read as open). `point_cloud_self_filtered`: the robot's own
    points (arm and mounted gripper) are out of `point_cloud` (absent from frames recorded before
    the field: a raw cloud)."""

    event: Literal["action_end", "idle"]
    sim_time_s: float
    camera_time_s: float
    proprio: Array
    planning_origin: Array
    point_cloud: Array
    wrist_depth: Array
    idle: bool
    last_command_seq: int
    gripper_closed: bool = False
    point_cloud_self_filtered: bool = False


class Observation(_Message, frozen=True):
    """A frame after perception: the policy's point subset, the G* map, the raw proprio."""

    frame_seq: int
    frame_stamp_ns: int
    event: Literal["action_end", "idle"]
    sim_time_s: float
    points: Array
    grasp_map: Array
    proprio: Array
    planning_origin: Array
    idle: bool
    last_command_seq: int
    perception_s: float
    gripper_closed: bool = False


class ActionChunk(_Message, frozen=True):
    """Actions `(n, ACTION_DIM)` for the mounted gripper, action `i` due at `t_obs + i * dt` (+ the
    controller's execution offset). `denoised` is the chunk before the safety projection;
    `wait_s` is how long the observation waited in the policy before planning began (for the arm
    to finish its chunk, or for the controller's status), `compute_s` the planning itself."""

    obs_seq: int
    obs_stamp_ns: int
    t_obs: float
    dt: float
    start_tcp: Array
    actions: Array
    denoised: Array
    projection_status: str
    compute_s: float
    wait_s: float


class Command(_Message, frozen=True):
    """One controller tick's decision, sent to the arm. `execute` carries an action; `hold` and
    `stopped` keep the arm where it is."""

    cmd_seq: int
    kind: Literal["execute", "hold", "stopped"]
    action: Array | None
    chunk_seq: int
    due: float
    robot_time_s: float


class ControllerStatus(_Message, frozen=True):
    """The scheduler as the policy needs it: mounted gripper, queue, newest chunk seen."""

    state: Literal["waiting", "running", "holding", "stopped", "swapping", "no_robot"]
    queued: int
    last_chunk_seq: int
    last_command_seq: int
    chunks_accepted: int
    chunks_refused: int
    actions_executed: int
    actions_stale: int
    clamped: int  # commands the final clamp changed
    clamped_on_plan: int = 0  # ... that started where their chunk, as certified, planned them
    keepout_refused: int = 0  # commands never sent: the hand would have entered a keep-out box


class GripperMounted(_Message, frozen=True):
    """The gripper now mounted, with its whole profile, so no node needs the file."""

    name: str
    profile_yaml: str
    source: str


class Heartbeat(_Message, frozen=True):
    """A node is alive; `counters` are its own running totals (inputs refused, frames dropped...)."""

    pid: int
    uptime_s: float
    restarts: int
    counters: dict[str, int]


class ObstacleBox(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A named keep-out box (cell frame, m)."""

    name: str
    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]


class Obstacles(_Message, frozen=True):
    """The run-time obstacles the controller holds, published at 1 Hz and on every change (late
    joiners learn them within a second): the policy's projection keeps the hand out of them from
    its next chunk, the controller's final check from its next command. `revision` counts the
    changes since the controller started."""

    revision: int
    boxes: list[ObstacleBox]


class EpisodeEnd(_Message, frozen=True):
    """An episode's outcome (PandaSim.outcome() as JSON), why it ended, and the commands that
    arrived for it but were not run because it ended first (every command is run or listed here)."""

    reason: str
    outcome_json: str
    unexecuted_commands: list[int]


Message = (
    RobotState
    | Frame
    | Observation
    | ActionChunk
    | Command
    | ControllerStatus
    | GripperMounted
    | Heartbeat
    | EpisodeEnd
    | Obstacles
)
MESSAGE_TYPES: tuple[type, ...] = Message.__args__  # type: ignore[attr-defined]

_encoder = msgspec.msgpack.Encoder()
_decoder = msgspec.msgpack.Decoder(Message)


def header(node: str, seq: int, profile_id: str, episode: int, stamp_ns: int | None = None) -> Header:
    return Header(
        node=node,
        seq=seq,
        stamp_ns=time.time_ns() if stamp_ns is None else stamp_ns,
        profile_id=profile_id,
        episode=episode,
    )


def encode(message: Message) -> bytes:
    return _encoder.encode(message)


# Array fields whose shape the receivers rely on: None is any length along that axis.
_SHAPES: dict[type, dict[str, tuple]] = {
    RobotState: {"proprio": (7,), "tcp": (3,), "planning_origin": (3,)},
    Frame: {"proprio": (7,), "planning_origin": (3,), "point_cloud": (None, 3), "wrist_depth": (None, None)},
    Observation: {
        "points": (None, 3),
        "grasp_map": (None, None, None),
        "proprio": (7,),
        "planning_origin": (3,),
    },
    ActionChunk: {"start_tcp": (3,), "actions": (None, ACTION_DIM), "denoised": (None, ACTION_DIM)},
    Command: {"action": (ACTION_DIM,)},
}


def _check_arrays(m, key: str) -> None:
    """Shapes as the schema says, and every value finite: NaN or Inf in a pose, a cloud, a depth
    image or an action is refused at the bus, before any node computes with it."""
    import numpy as np

    for field, want in _SHAPES.get(type(m), {}).items():
        a = getattr(m, field)
        if a is None:
            if isinstance(m, Command) and m.kind == "execute":
                raise SchemaError(f"{key}: an execute command without an action")
            continue
        values = a.numpy()
        shape = values.shape
        if len(shape) != len(want) or any(w is not None and w != n for w, n in zip(want, shape, strict=True)):
            raise SchemaError(f"{key}: {type(m).__name__}.{field} has shape {shape}, expected {want}")
        if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            raise SchemaError(f"{key}: {type(m).__name__}.{field} has non-finite values")


def decode(payload: bytes, key: str = "?", max_bytes: int | None = None) -> Message:
    """Decodes a bus payload; a payload above `max_bytes` (refused before any decoding), of
    another schema version, or with an array of the wrong dtype or shape or with non-finite
    values, raises SchemaError."""
    if max_bytes is not None and len(payload) > max_bytes:
        raise SchemaError(f"{key}: {len(payload)} bytes, above the {max_bytes}-byte input limit")
    try:
        msg = _decoder.decode(payload)
    except msgspec.ValidationError as e:
        raise SchemaError(f"{key}: not a gadp message of schema {SCHEMA_VERSION}: {e}") from e
    except msgspec.DecodeError as e:
        raise SchemaError(f"{key}: undecodable payload: {e}") from e
    if msg.header.schema != SCHEMA_VERSION:
        raise SchemaError(f"{key}: schema version {msg.header.schema}, this node speaks {SCHEMA_VERSION}")
    _check_arrays(msg, key)
    return msg


def decode_sample(sample, kind: type):
    """The message in a Zenoh sample if it is a valid `kind`, else None (a node drops what it
    cannot read instead of failing on it)."""
    try:
        m = decode(sample.payload.to_bytes(), str(sample.key_expr))
    except SchemaError:
        return None
    return m if isinstance(m, kind) else None


class _Stamped(msgspec.Struct, frozen=True):
    """Any message's tag and header, its other fields (arrays included) left unread."""

    type: str
    header: Header


_stamped_decoder = msgspec.msgpack.Decoder(_Stamped)


def peek_header(payload: bytes, kind: type) -> Header | None:
    """The header of a payload that is a `kind` of this schema version, its arrays neither read
    nor checked, else None: for an observer that only needs who sent what for which gripper (the
    operator timing its swap) and never acts on the rest."""
    try:
        m = _stamped_decoder.decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError):
        return None
    ok = m.type == kind.__struct_config__.tag and m.header.schema == SCHEMA_VERSION
    return m.header if ok else None


# An object profile's name (the core's rule: 1-64 letters, digits, `_`, `-`, `.`).
OBJECT_NAME_PATTERN = r"^[A-Za-z0-9_.\-]{1,64}$"


# Request/reply payloads of the queryables (JSON: small, human-typed by outside clients).
class EpisodeRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    episode: Annotated[int, msgspec.Meta(ge=0)]
    seed: Annotated[int, msgspec.Meta(ge=0, le=2**32 - 1)]  # numpy seeds
    # A shipped object's name (configs/objects/ on the sim's host), never a path: a client does not
    # choose which files the sim host reads. The sim refuses a name it does not ship.
    object: Annotated[str, msgspec.Meta(pattern=OBJECT_NAME_PATTERN)] = "block"
    randomize: bool = False
    max_actions: Annotated[int, msgspec.Meta(ge=1, le=10000)] = 90


class GripperRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """`gripper/set`: a profile's YAML text and where it came from (for error messages)."""

    profile_yaml: str
    source: str = "<query>"
    # While the gripper is closed (it may hold an object) the swap waits for the release; with
    # defer false it is refused instead.
    defer: bool = True


class ObstacleRequest(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """`obstacles/set`: `add` a named box (replacing one of that name), `remove` one by name, or
    `clear` them all. The controller checks the box (`obstacles.check_obstacle`) and refuses, with
    the reason, what it cannot take; the obstacles it held stay."""

    op: Literal["add", "remove", "clear"]
    name: str = ""
    min_m: list[float] | None = None
    max_m: list[float] | None = None


class ObstaclesHeld(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The controller's reply to `obstacles/set`: the obstacles it now holds, by name."""

    revision: int
    names: list[str]


class EpisodeStarted(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The sim's reply to `episode/start`."""

    episode: int
    profile_id: str
    sim_time_s: float


class GripperOnArm(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The sim's reply to `sim/gripper`: the gripper now mounted (after a swap, or as read back)."""

    profile_id: str
    name: str
    profile_yaml: str
    source: str
    # Time the arm took to mount it (0 when only read back), without the build check the sim runs
    # once per profile before its first mount (`sim.check.verify_build`).
    swap_s: float


class GripperSwapped(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The controller's reply to `gripper/set` once the arm has mounted the gripper."""

    profile_id: str
    name: str
    elapsed_s: float  # from the request to the mount
    # What the swap waited for: the chunk or action boundary, the release of a closed gripper, or
    # the clearance (the arm high enough that the new fingertips come no lower than the swap floor).
    boundary: str
    boundary_wait_s: float
    swap_s: float  # from the order to the arm's answer


def to_json(obj) -> bytes:
    return msgspec.json.encode(obj)


def from_json(payload: bytes, kind: type, key: str = "?", max_bytes: int | None = None):
    if max_bytes is not None and len(payload) > max_bytes:
        raise SchemaError(f"{key}: {len(payload)} bytes, above the {max_bytes}-byte input limit")
    try:
        return msgspec.json.decode(payload, type=kind)
    except (msgspec.ValidationError, msgspec.DecodeError) as e:
        raise SchemaError(f"{key}: bad {kind.__name__} request: {e}") from e
