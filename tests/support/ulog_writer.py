"""A small ULog writer (PX4's log format, https://docs.px4.io/main/en/dev_log/ulog_file_format):
the file header, the flag bits, format ('F'), info ('I'), subscription ('A') and data ('D')
messages, enough for pyulog to read logged topics back. Tests write the estimate a PX4 would
log, so the log comparison is tested without a PX4 build."""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any, Sequence

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
TYPES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
         "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
         "bool": "?", "char": "c"}


def _field(spec: str) -> tuple[str, int, str]:
    """'float[4] q' -> ('f', 4, 'q')."""
    typ, name = spec.split()
    count = 1
    if "[" in typ:
        typ, n = typ[:-1].split("[")
        count = int(n)
    if typ not in TYPES:
        raise ValueError(f"ulog_writer: unknown field type {typ!r} in {spec!r}")
    return TYPES[typ], count, name


class ULogWriter:
    """`w = ULogWriter(path); w.format("topic", ["uint64_t timestamp", "float x"]);
    i = w.subscribe("topic"); w.data(i, timestamp=..., x=...); w.close()`."""

    def __init__(self, path: str | Path, *, start_us: int = 0) -> None:
        self.f = open(path, "wb")
        self.f.write(MAGIC + bytes([VERSION]) + struct.pack("<Q", start_us))
        self._message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        self.formats: dict[str, list[tuple[str, int, str]]] = {}
        self.subs: dict[int, str] = {}

    def _message(self, kind: str, payload: bytes) -> None:
        self.f.write(struct.pack("<HB", len(payload), ord(kind)) + payload)

    def format(self, name: str, fields: Sequence[str]) -> None:
        if not fields or fields[0] != "uint64_t timestamp":
            raise ValueError("ulog_writer: a format begins with 'uint64_t timestamp'")
        self.formats[name] = [_field(f) for f in fields]
        self._message("F", f"{name}:{''.join(f + ';' for f in fields)}".encode())

    def info(self, key: str, value: bytes) -> None:
        k = key.encode()
        self._message("I", bytes([len(k)]) + k + value)

    def subscribe(self, name: str, multi_id: int = 0) -> int:
        msg_id = len(self.subs)
        self.subs[msg_id] = name
        self._message("A", struct.pack("<BH", multi_id, msg_id) + name.encode())
        return msg_id

    def data(self, msg_id: int, **values: Any) -> None:
        fields = list(self.formats[self.subs[msg_id]])
        while fields and fields[-1][2].startswith("_padding"):
            fields.pop()            # PX4 does not write a format's trailing padding
        fmt, flat = "<", []
        for code, count, name in fields:
            v = values.get(name, [0] * count if count > 1 else 0)
            fmt += f"{count}{code}" if count > 1 else code
            flat += list(v) if count > 1 else [v]
        self._message("D", struct.pack("<H", msg_id) + struct.pack(fmt, *flat))

    def close(self) -> None:
        self.f.close()
