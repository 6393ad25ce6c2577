"""Append-only record files (the controller journal, the raw bus log): each record is a 4-byte
little-endian length and a MessagePack array. A record cut short by a kill at the end is ignored."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path

import msgspec

_LEN = struct.Struct("<I")


class RecordWriter:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._f = open(path, "ab")
        self._enc = msgspec.msgpack.Encoder()

    def write(self, *fields) -> None:
        body = self._enc.encode(list(fields))
        self._f.write(_LEN.pack(len(body)) + body)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def read_records(path: Path, kind: type = list) -> Iterator:
    data = Path(path).read_bytes()
    dec = msgspec.msgpack.Decoder(kind)
    pos = 0
    while pos + _LEN.size <= len(data):
        (n,) = _LEN.unpack_from(data, pos)
        if pos + _LEN.size + n > len(data):
            return
        yield dec.decode(data[pos + _LEN.size : pos + _LEN.size + n])
        pos += _LEN.size + n
