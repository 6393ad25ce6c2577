"""Hostile bus payloads for the fuzz tests (hypothesis strategies): random bytes, truncated
MessagePack, wrong types and tags, other schema versions, arrays of the wrong dtype or shape,
NaN and Inf, arrays claiming huge shapes. Each is built from a real message (a template) and
kept only if this schema refuses it, so that no fuzz case can ever be a command that runs."""

from __future__ import annotations

import msgspec
import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from gadp_stack.bus import messages as msg

TAGS = [msgspec.inspect.type_info(t).tag for t in msg.MESSAGE_TYPES]
_plain = msgspec.msgpack.Decoder()  # MessagePack to plain lists and dicts, no schema


def refused(payload: bytes) -> bool:
    """Whether this schema refuses the payload; any error but SchemaError propagates (a bug)."""
    try:
        msg.decode(payload)
    except msg.SchemaError:
        return True
    return False


def _wrong_value():
    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**63), 2**64 - 1),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=16),
        st.binary(max_size=16),
        st.lists(st.integers(-(2**63), 2**63 - 1), max_size=4),
        st.dictionaries(st.text(max_size=4), st.integers(-9, 9), max_size=3),
    )


def _bad_array():
    """`[dtype, shape, data]` triples no node may compute with."""
    dtype = st.sampled_from(["<f4", "<f8", "|O", "<U4", "S3", "V8", "complex", "nope", "<M8[s]"])
    shape = st.lists(st.integers(-3, 2**40), min_size=0, max_size=4)
    data = st.binary(max_size=64)
    nan = st.sampled_from([np.nan, np.inf, -np.inf]).map(
        lambda v: ["<f4", [1, 8], np.full((1, 8), v, dtype="<f4").tobytes()]
    )
    huge = st.sampled_from([["<f4", [2**31, 2**31, 3], b"\0" * 12], ["<f4", [0, 2**64 - 1], b""]])
    return st.one_of(st.tuples(dtype, shape, data).map(list), nan, huge)


def _paths(obj, prefix=()):
    """Every key path into a decoded message (dict keys and list indices)."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list) and len(obj) != 3:  # an array triple is replaced whole
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


def _replace(obj, path, value):
    if not path:
        return value
    out = dict(obj) if isinstance(obj, dict) else list(obj)
    out[path[0]] = _replace(obj[path[0]], path[1:], value)
    return out


class Templates(tuple):
    """Encoded messages to derive payloads from (a short repr: hypothesis prints its arguments)."""

    def __repr__(self) -> str:
        return f"<{len(self)} message templates>"


@st.composite
def hostile_payload(draw, templates: Templates) -> bytes:
    """One payload the schema refuses, derived from one of `templates` (encoded messages)."""
    template = draw(st.sampled_from(templates))
    plain = _plain.decode(template)
    kind = draw(st.sampled_from(["bytes", "truncated", "field", "tag", "schema", "array", "dropped"]))
    if kind == "bytes":
        payload = draw(st.binary(max_size=512))
    elif kind == "truncated":
        payload = template[: draw(st.integers(0, len(template) - 1))]
    elif kind == "tag":
        tag = draw(st.one_of(st.sampled_from(TAGS), st.text(max_size=12), _wrong_value()))
        payload = msgspec.msgpack.encode({**plain, "type": tag})
    elif kind == "schema":
        version = draw(st.integers(-5, 10**6).filter(lambda v: v != msg.SCHEMA_VERSION))
        payload = msgspec.msgpack.encode({**plain, "header": {**plain["header"], "schema": version}})
    elif kind == "dropped":
        field = draw(st.sampled_from(sorted(plain)))
        payload = msgspec.msgpack.encode({k: v for k, v in plain.items() if k != field})
    else:
        arrays = [p for p in _paths(plain) if p and _is_array(plain, p)]
        if kind == "array" and arrays:
            value, path = draw(_bad_array()), draw(st.sampled_from(arrays))
        else:
            value, path = draw(_wrong_value()), draw(st.sampled_from([p for p in _paths(plain) if p]))
        payload = msgspec.msgpack.encode(_replace(plain, path, value))
    assume(refused(payload))
    return payload


def _is_array(plain, path) -> bool:
    node = plain
    for k in path:
        node = node[k]
    return (
        isinstance(node, list) and len(node) == 3 and isinstance(node[0], str) and isinstance(node[2], bytes)
    )


def oversized_payload(template: bytes, limit: int) -> bytes:
    """A valid message made one byte too large by an opaque field (which decoding would skip)."""
    plain = _plain.decode(template)
    payload = msgspec.msgpack.encode({**plain, "padding": b"\0" * max(0, limit + 1 - len(template))})
    return payload + b"\0" * max(0, limit + 1 - len(payload))
