"""A small ArduPilot DataFlash (.bin) writer: each record is 0xA3 0x95, its type id and its
fields packed as its FMT record declares (FMT itself is type 128, "BBnNZ"). Enough for
pymavlink's DFReader to read the EKF records a flight logs, so the log comparison is tested
without an ArduPilot build."""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

HEAD = b"\xa3\x95"
#: DataFlash format characters -> (struct code, scale the reader divides by)
CODES = {"B": "B", "b": "b", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
         "Q": "Q", "q": "q", "n": "4s", "N": "16s", "Z": "64s", "L": "i", "e": "i", "c": "h",
         "C": "H", "E": "I"}
SCALE = {"L": 1e7, "e": 100.0, "c": 100.0, "C": 100.0, "E": 100.0}


class DataFlashWriter:
    """`w = DataFlashWriter(path); w.fmt(200, "XKF1", "QBfff", "TimeUS,C,PN,PE,PD");
    w.write("XKF1", TimeUS=..., C=0, PN=...); w.close()`. Values are in the reader's units
    (degrees for an "L" latitude, metres for an "e" altitude): the writer applies the scale."""

    def __init__(self, path: str | Path) -> None:
        self.f = open(path, "wb")
        self.types: dict[str, tuple[int, str, list[str]]] = {}
        self._record(128, "BBnNZ", [128, 89, b"FMT", b"BBnNZ",
                                    b"Type,Length,Name,Format,Columns"])

    def _record(self, type_id: int, fmt: str, values: list[Any]) -> None:
        body = struct.pack("<" + "".join(CODES[c] for c in fmt), *values)
        self.f.write(HEAD + bytes([type_id]) + body)

    def fmt(self, type_id: int, name: str, fmt: str, columns: str) -> None:
        length = 3 + struct.calcsize("<" + "".join(CODES[c] for c in fmt))
        self._record(128, "BBnNZ", [type_id, length, name.encode(), fmt.encode(),
                                    columns.encode()])
        self.types[name] = (type_id, fmt, columns.split(","))

    def write(self, name: str, **values: Any) -> None:
        type_id, fmt, cols = self.types[name]
        packed = []
        for c, col in zip(fmt, cols):
            v = values.get(col, 0)
            if c in SCALE:
                v = int(round(v * SCALE[c]))
            elif c in "nNZ":
                v = v.encode() if isinstance(v, str) else v
            packed.append(v)
        self._record(type_id, fmt, packed)

    def close(self) -> None:
        self.f.close()
