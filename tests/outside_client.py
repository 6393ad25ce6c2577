"""An outside Zenoh client, written without the project's code, as a stray tool or an intruder on
the same network would be: it learns the keys from the live traffic of one stack (`gadp/NAMESPACE/**`,
the shipped profiles' namespace `gadp` by default) and floods
them with payloads no schema accepts (random bytes, truncated messages, a field of another type,
another schema version, arrays of NaN or claiming a huge shape, messages above any size limit),
and sends garbage queries to every queryable of that stack. Every payload is invalid by
construction (it never passes a changed but valid value), so none can be a command that runs.

    python tests/outside_client.py --seconds 600   # beside `gadp run configs/profiles/sim.yaml`

prints one JSON line: what it sent, per key and per kind.
"""

from __future__ import annotations

import argparse
import json
import random
import threading
import time
from collections import Counter

import msgspec
import numpy as np
import zenoh

LEARN_S = 5.0  # listening before the flood starts (and all through it, for keys heard later)
OVERSIZED_BYTES = 9 * 2**20  # above the bus's message limit (README: 8 MiB)
GARBAGE_QUERIES = [b"", b"\xff\x00", b"{}", b'{"episode": -1}', b"[1, 2]", b'{"profile_yaml": 3}']
_plain = msgspec.msgpack.Decoder()


def _is_array(value) -> bool:
    """A `[dtype, shape, data]` triple, the wire form of an array."""
    return (
        isinstance(value, list)
        and len(value) == 3
        and isinstance(value[0], str)
        and isinstance(value[1], list)
        and isinstance(value[2], bytes)
    )


def _other_type(value):
    """A value of another kind than `value` (a str for anything but a str)."""
    if isinstance(value, str):
        return 7
    if value is None:
        return [[1, 2], {"x": None}]
    return "x"


def hostile_payloads(template: bytes, rng: random.Random) -> list[tuple[str, bytes]]:
    """Hostile payloads made from one real message."""
    out = [
        ("random-bytes", rng.randbytes(rng.randint(1, 2048))),
        ("truncated", template[: rng.randrange(len(template))]),
    ]
    try:
        decoded = _plain.decode(template)
    except (msgspec.DecodeError, RecursionError):
        return out
    if not isinstance(decoded, dict) or not decoded:
        return out
    key = rng.choice(sorted(decoded, key=str))
    out.append(("wrong-type", msgspec.msgpack.encode({**decoded, key: _other_type(decoded[key])})))
    for path in _version_fields(decoded):  # the header's `schema` (README: bus section)
        out.append(("other-version", msgspec.msgpack.encode(_replaced(decoded, path, 999))))
    for k, v in _arrays(decoded):
        dtype, shape = v[0], v[1]
        if dtype in ("<f4", "<f8") and all(isinstance(n, int) and 0 < n < 10**6 for n in shape):
            nan = np.full(shape, rng.choice([np.nan, np.inf, -np.inf]), dtype=dtype).tobytes()
            out.append(("nan-array", msgspec.msgpack.encode(_replaced(decoded, k, [dtype, shape, nan]))))
        huge = [dtype, [2**31, 2**31, 3], b"\0" * 12]
        out.append(("huge-array", msgspec.msgpack.encode(_replaced(decoded, k, huge))))
    return out


def _version_fields(obj, path=()):
    """Paths of the integer fields that name a schema version."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if isinstance(k, str) and k in ("schema", "version") and isinstance(v, int):
                yield (*path, k)
            else:
                yield from _version_fields(v, (*path, k))


def _arrays(obj, path=()):
    """`(path, triple)` of every array inside a decoded message."""
    if _is_array(obj):
        yield path, obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _arrays(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _arrays(v, (*path, i))


def _replaced(obj, path, value):
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(obj, dict):
        return {**obj, head: _replaced(obj[head], rest, value)}
    return [_replaced(v, rest, value) if i == head else v for i, v in enumerate(obj)]


def run(seconds: float, rate_hz: float, seed: int, namespace: str = "gadp") -> dict:
    rng = random.Random(seed)
    everything = f"gadp/{namespace}/**"
    session = zenoh.open(zenoh.Config())
    try:  # a session left open keeps the process alive after an error
        templates: dict[str, bytes] = {}
        lock = threading.Lock()

        def learn(sample) -> None:
            key, payload = str(sample.key_expr), sample.payload.to_bytes()
            if "/alive/" not in key and payload:  # an empty payload has nothing to cut or change
                with lock:
                    # A key's first payload only: the client publishes on learned keys alone, so
                    # a new key is the stack's, and a known key's later payloads may be its own.
                    templates.setdefault(key, payload)

        # Listening all along: a node that starts publishing after the first seconds (the sim
        # while it builds its cell) is flooded too, once heard.
        listener = session.declare_subscriber(everything, learn)
        time.sleep(LEARN_S)
        sent: Counter = Counter()
        publishers: dict[str, zenoh.Publisher] = {}
        t_end = time.monotonic() + seconds
        if not templates:
            raise SystemExit(f"outside_client: no traffic under {everything} in {LEARN_S} s")
        next_query = time.monotonic()
        while time.monotonic() < t_end:
            with lock:
                key, template = rng.choice(list(templates.items()))
            kind, payload = rng.choice(hostile_payloads(template, rng))
            if rng.random() < 0.002:
                kind, payload = "oversized", rng.randbytes(16) * (OVERSIZED_BYTES // 16)
            if key not in publishers:
                publishers[key] = session.declare_publisher(key)
            publishers[key].put(payload)
            sent[f"{kind} {key}"] += 1
            if time.monotonic() >= next_query:  # a garbage query to every queryable, twice a second
                session.get(everything, payload=rng.choice(GARBAGE_QUERIES), timeout=1.0)
                sent[f"query {everything}"] += 1
                next_query += 0.5
            time.sleep(rng.expovariate(rate_hz))
        listener.undeclare()
    finally:
        session.close()
    by_kind = Counter()
    for label, n in sent.items():
        by_kind[label.split(" ")[0]] += n
    return {"seconds": seconds, "sent": sum(sent.values()), "by_kind": by_kind, "by_key": sent}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--rate-hz", type=float, default=500.0, help="mean payloads per second")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--namespace", default="gadp", help="the launch profile's `namespace`")
    args = parser.parse_args()
    print(json.dumps(run(args.seconds, args.rate_hz, args.seed, args.namespace)), flush=True)


if __name__ == "__main__":
    main()
