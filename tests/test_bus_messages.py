"""The bus schema: round trips, version and shape checks, and the record files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bus_fuzz import Templates, hostile_payload, oversized_payload
from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import RecordWriter, read_records

DTYPES = st.sampled_from([np.float32, np.float64, np.int32, np.uint8])


@given(hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=4, max_side=6)))
def test_array_round_trip_is_exact(a):
    b = msg.Array.of(a).numpy()
    assert b.dtype == a.dtype and b.shape == a.shape
    assert a.tobytes() == b.tobytes()


def test_big_endian_arrays_travel_little_endian():
    a = np.arange(5, dtype=">f8")
    wire = msg.Array.of(a)
    assert wire.dtype == "<f8"
    assert np.array_equal(wire.numpy(), a)


@settings(max_examples=50)
@given(
    st.integers(0, 2**40),
    st.integers(-1, 1000),
    st.text(max_size=20),
    hnp.arrays(np.float64, (3, 8), elements=st.floats(-1, 1)),
)
def test_every_message_round_trips(seq, episode, profile_id, actions):
    chunk = _chunk(msg.header("policy", seq, profile_id, episode), actions)
    back = msg.decode(msg.encode(chunk))
    assert back == chunk
    assert type(back) is msg.ActionChunk


def _chunk(header: msg.Header, actions: np.ndarray) -> msg.ActionChunk:
    a = msg.Array.of(actions)
    return msg.ActionChunk(
        header=header,
        obs_seq=1,
        obs_stamp_ns=2,
        t_obs=0.5,
        dt=0.5,
        start_tcp=msg.Array.of(np.zeros(3)),
        actions=a,
        denoised=a,
        projection_status="solved",
        compute_s=0.01,
        wait_s=0.0,
    )


def test_type_tag_is_snake_case():
    cmd = msg.Command(
        header=msg.header("controller", 1, "G0@x", 0),
        cmd_seq=1,
        kind="hold",
        action=None,
        chunk_seq=0,
        due=0.0,
        robot_time_s=0.0,
    )
    assert b"\xa4type\xa7command" in msg.encode(cmd)


def test_other_schema_version_refused():
    h = msg.Header(node="x", seq=1, stamp_ns=0, profile_id="", episode=0, schema=msg.SCHEMA_VERSION + 1)
    payload = msg.encode(msg.Heartbeat(header=h, pid=1, uptime_s=0.0, restarts=0, counters={}))
    with pytest.raises(msg.SchemaError, match="schema version"):
        msg.decode(payload, "gadp/x/health/x")


@given(st.binary(max_size=64))
def test_garbage_is_a_schema_error_never_a_crash(payload):
    with pytest.raises(msg.SchemaError):
        msg.decode(payload)


def test_array_with_wrong_byte_count_refused():
    with pytest.raises(msg.SchemaError, match="carries"):
        msg.Array("<f8", (4,), b"\x00" * 8).numpy()


def test_unknown_request_fields_refused():
    with pytest.raises(msg.SchemaError, match="EpisodeRequest"):
        msg.from_json(
            b'{"episode": 0, "seed": 1, "sneaky": true}', msg.EpisodeRequest, "gadp/x/sim/episode/start"
        )


def test_record_file_ignores_a_truncated_tail(tmp_path):
    path = tmp_path / "log"
    w = RecordWriter(path)
    for i in range(5):
        w.write("tick", float(i), i, bytes([i]) * i)
    w.close()
    data = path.read_bytes()
    path.write_bytes(data[:-2])  # a kill in the middle of the last record
    records = list(read_records(path))
    assert [r[0] for r in records] == ["tick"] * 4
    assert records[3] == ["tick", 3.0, 3, b"\x03\x03\x03"]
    # The node restarts and appends: the cut record goes, every whole one reads back.
    w = RecordWriter(path)
    w.write("restart", 0.0, 0, b"")
    w.close()
    assert [r[0] for r in read_records(path)] == ["tick"] * 4 + ["restart"]


@settings(max_examples=40, deadline=None)
@given(sizes=st.lists(st.integers(0, 300), min_size=1, max_size=60), max_bytes=st.integers(1, 2000))
def test_a_capped_record_file_keeps_the_newest_whole_records_in_two_files(tmp_path_factory, sizes, max_bytes):
    path = tmp_path_factory.mktemp("log") / "bus.log"
    w = RecordWriter(path, max_bytes=max_bytes)
    for i, n in enumerate(sizes):
        w.write(i, b"x" * n)
    w.close()
    older = path.with_name("bus.log.1")
    kept = (list(read_records(older)) if older.exists() else []) + list(read_records(path))
    indices = [r[0] for r in kept]
    # The newest records, in order, none cut; each file within the cap unless one record alone
    # is larger than it.
    assert indices == list(range(len(sizes) - len(indices), len(sizes)))
    assert indices[-1] == len(sizes) - 1
    for f in (p for p in (older, path) if p.exists()):
        assert f.stat().st_size <= max_bytes or len(list(read_records(f))) == 1
    assert (w.rotations > 0) == older.exists()


def test_a_record_file_cap_must_be_positive(tmp_path):
    with pytest.raises(ValueError, match="max_bytes = 0"):
        RecordWriter(tmp_path / "log", max_bytes=0)


@pytest.mark.parametrize(
    "array, reason",
    [
        (msg.Array("foo", (1,), b"\x00" * 8), "not a numpy dtype"),
        (msg.Array("|O8", (1,), b"\x00" * 8), "not numeric"),
        (msg.Array("<f8", (3,), b"\x00" * 7), "whole number"),
    ],
)
def test_bad_array_dtypes_are_schema_errors(array, reason):
    with pytest.raises(msg.SchemaError, match=reason):
        array.numpy()


def _command(action):
    return msg.Command(
        header=msg.header("x", 1, "G0@x", 0),
        cmd_seq=1,
        kind="execute",
        action=action,
        chunk_seq=0,
        due=0.0,
        robot_time_s=0.0,
    )


@pytest.mark.parametrize(
    "action, reason",
    [
        (None, "without an action"),
        (msg.Array.of(np.zeros(3)), "shape"),
        (msg.Array("|O8", (8,), b"\x00" * 64), "not numeric"),
    ],
)
def test_malformed_commands_are_refused_at_decoding(action, reason):
    with pytest.raises(msg.SchemaError, match=reason):
        msg.decode(msg.encode(_command(action)))


def test_chunk_with_wrong_action_width_refused():
    a = msg.Array.of(np.zeros((3, 7)))
    chunk = msg.ActionChunk(
        header=msg.header("p", 1, "G0@x", 0),
        obs_seq=1,
        obs_stamp_ns=0,
        t_obs=0.0,
        dt=0.5,
        start_tcp=msg.Array.of(np.zeros(3)),
        actions=a,
        denoised=a,
        projection_status="x",
        compute_s=0.0,
        wait_s=0.0,
    )
    with pytest.raises(msg.SchemaError, match="ActionChunk.actions has shape"):
        msg.decode(msg.encode(chunk))


def test_negative_seed_refused():
    with pytest.raises(msg.SchemaError):
        msg.from_json(b'{"episode": 0, "seed": -1}', msg.EpisodeRequest)


@pytest.mark.parametrize("name", ["../../etc/passwd", "/abs/mug.yaml", "", "a" * 65, "mug yaml"])
def test_an_episode_request_names_an_object_never_a_path(name):
    with pytest.raises(msg.SchemaError, match="object"):
        msg.from_json(json.dumps({"episode": 0, "seed": 1, "object": name}).encode(), msg.EpisodeRequest)
    assert msg.from_json(b'{"episode": 0, "seed": 1, "object": "cup"}', msg.EpisodeRequest).object == "cup"


@settings(max_examples=60)
@given(
    st.sampled_from([float("nan"), float("inf"), -float("inf")]),
    st.integers(0, 7),
    st.sampled_from([np.float32, np.float64]),
)
def test_non_finite_arrays_are_refused_at_decoding(bad, index, dtype):
    action = np.zeros(8, dtype)
    action[index] = bad
    with pytest.raises(msg.SchemaError, match="Command.action has non-finite values"):
        msg.decode(msg.encode(_command(msg.Array.of(action))))
    proprio = np.zeros(7, dtype)
    proprio[index % 7] = bad
    state = msg.RobotState(
        header=msg.header("sim", 1, "G0@x", 0),
        sim_time_s=0.0,
        proprio=msg.Array.of(proprio),
        tcp=msg.Array.of(np.zeros(3)),
        planning_origin=msg.Array.of(np.zeros(3)),
        gripper_closed=False,
        idle=True,
        last_command_seq=0,
        reflex=False,
    )
    with pytest.raises(msg.SchemaError, match="RobotState.proprio has non-finite values"):
        msg.decode(msg.encode(state))


def _templates() -> list[bytes]:
    """One real message of each kind a node subscribes to, as the stack encodes them."""
    h = msg.header("fuzz", 1, "p0", 0)
    arr = msg.Array.of
    action = np.array([0.01, 0, -0.01, 0, 0, 0, 1, 0])
    return [
        msg.encode(m)
        for m in (
            msg.Command(
                header=h,
                cmd_seq=1,
                kind="execute",
                action=arr(action),
                chunk_seq=1,
                due=0.5,
                robot_time_s=0.5,
            ),
            msg.RobotState(
                header=h,
                sim_time_s=1.0,
                proprio=arr(np.zeros(7)),
                tcp=arr(np.zeros(3)),
                planning_origin=arr(np.zeros(3)),
                gripper_closed=False,
                idle=True,
                last_command_seq=0,
                reflex=False,
            ),
            msg.ActionChunk(
                header=h,
                obs_seq=1,
                obs_stamp_ns=2,
                t_obs=0.5,
                dt=0.5,
                start_tcp=arr(np.zeros(3)),
                actions=arr(np.tile(action, (3, 1))),
                denoised=arr(np.tile(action, (3, 1))),
                projection_status="solved",
                compute_s=0.01,
                wait_s=0.0,
            ),
            msg.GripperMounted(header=h, name="G0", profile_yaml="name: G0", source="x"),
        )
    ]


TEMPLATES = Templates(_templates())


@settings(max_examples=400)
@given(hostile_payload(TEMPLATES))
def test_hostile_payloads_are_schema_errors_never_crashes(payload):
    """Random bytes, truncations, wrong fields, tags and schema versions, bad arrays, NaN, huge
    shapes: each is a SchemaError (the strategy itself lets any other exception through)."""
    with pytest.raises(msg.SchemaError):
        msg.decode(payload, "fuzz")


@settings(max_examples=200)
@given(hostile_payload(TEMPLATES))
def test_a_header_peek_reads_exactly_what_decoding_reads_or_nothing(payload):
    """peek_header never raises; on a payload that decodes it gives that message's header for its
    own type and None for any other; it is None whenever the tag or schema version is not ours."""
    try:
        whole = msg.decode(payload, "fuzz")
    except msg.SchemaError:
        whole = None
    for kind in (msg.ActionChunk, msg.Heartbeat, msg.Command):
        peeked = msg.peek_header(payload, kind)
        if whole is not None:
            assert peeked == (whole.header if type(whole) is kind else None)
        if peeked is not None:
            assert peeked.schema == msg.SCHEMA_VERSION


def test_a_header_peek_leaves_the_arrays_unchecked():
    """An observer timing chunks by their gripper reads the header of a chunk whose actions the
    bus refuses (NaN): the peek is for bookkeeping, never for acting on the chunk."""
    h = msg.header("policy", 3, "G3@x", 1)
    chunk = _chunk(h, np.full((2, 8), np.nan))
    payload = msg.encode(chunk)
    with pytest.raises(msg.SchemaError, match="non-finite"):
        msg.decode(payload)
    assert msg.peek_header(payload, msg.ActionChunk) == h
    assert msg.peek_header(payload, msg.Heartbeat) is None


def test_an_oversized_payload_is_refused_before_decoding():
    limit = 2**16
    payload = oversized_payload(TEMPLATES[0], limit)
    assert len(payload) > limit
    assert isinstance(msg.decode(payload), msg.Command), (
        "without a limit it decodes: only its size refuses it"
    )
    with pytest.raises(msg.SchemaError, match=f"above the {limit}-byte input limit"):
        msg.decode(payload, "k", max_bytes=limit)
    # Garbage over the limit gets the same answer: the size is checked before any decoding.
    with pytest.raises(msg.SchemaError, match="input limit"):
        msg.decode(b"\xc1" * (limit + 1), "k", max_bytes=limit)
    with pytest.raises(msg.SchemaError, match="input limit"):
        msg.from_json(b" " * (limit + 1), msg.GripperRequest, "k", max_bytes=limit)


@pytest.mark.parametrize(
    "shape", [(-1, 3), (2**31, 2**31, 3), (2**32, 2**32), (0, 2**64 - 1), (0, 2**40, 2**40), (4, -1)]
)
def test_arrays_claiming_impossible_shapes_are_schema_errors(shape):
    with pytest.raises(msg.SchemaError, match="carries"):
        msg.Array("<f4", shape, b"\0" * 12 if 0 not in shape else b"").numpy()


def test_a_full_inbox_drops_its_oldest_input_and_counts_it():
    from gadp_stack.stack.node import Inbox

    class Counts:
        counted: list[str] = []

        def count(self, name: str) -> None:
            self.counted.append(name)

    node = Counts()
    inbox = Inbox(node, "commands", depth=3)
    for i in range(5):
        inbox.put(i)
    assert inbox.drain() == [2, 3, 4]
    assert node.counted == ["commands_dropped", "commands_dropped"]
    assert inbox.drain(timeout_s=0.01) == []
