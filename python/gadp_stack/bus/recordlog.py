"""Append-only record files (the controller journal, the raw bus log): each record is a 4-byte
little-endian length and a MessagePack array. A record cut short by a kill at the end is ignored
by the reader and cut off by the next writer (a restarted node appends after the last whole one)."""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path

import msgspec

_LEN = struct.Struct("<I")


class RecordWriter:
    """With `max_bytes`, a file that reaches it is renamed `PATH.1` (the previous `PATH.1` goes)
    and writing goes on in a new `PATH`: the two hold the newest records, each file whole records
    only and at most `max_bytes` unless it holds a single record larger than that. Without it the
    file grows unbounded (the controller journal, which replay needs whole)."""

    def __init__(self, path: Path, max_bytes: int | None = None) -> None:
        if max_bytes is not None and max_bytes < 1:
            raise ValueError(f"{path}: max_bytes = {max_bytes}: expected at least 1")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.max_bytes = max_bytes
        self.rotations = 0
        self._open()
        self._enc = msgspec.msgpack.Encoder()

    def _open(self) -> None:
        self._f = open(self.path, "ab")
        whole = _whole_records_length(self.path)
        if whole < self._f.tell():
            self._f.truncate(whole)  # appending after a cut record would misframe all that follows

    def write(self, *fields) -> None:
        body = self._enc.encode(list(fields))
        if (
            self.max_bytes is not None
            and self._f.tell() > 0
            and self._f.tell() + _LEN.size + len(body) > self.max_bytes
        ):
            self._f.close()
            os.replace(self.path, self.path.with_name(self.path.name + ".1"))
            self.rotations += 1
            self._open()
        self._f.write(_LEN.pack(len(body)) + body)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _whole_records_length(path: Path) -> int:
    """Bytes of the file's leading whole records."""
    with open(path, "rb") as f:
        size, pos = f.seek(0, 2), 0
        while pos + _LEN.size <= size:
            f.seek(pos)
            (n,) = _LEN.unpack(f.read(_LEN.size))
            if pos + _LEN.size + n > size:
                break
            pos += _LEN.size + n
    return pos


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
