"""MAVLink 2 framing for the few messages the PX4 simulator link carries.

The message layouts (field order, struct format, CRC_EXTRA) come from pymavlink's generated
`common` dialect, so nothing is copied by hand; the framing itself is ours because pymavlink's
`MAVLink.parse_buffer` costs about 20 us a frame and the lockstep budget is 50 us a step.

`encode(msg_id, values, seq)` builds one MAVLink 2 frame (payload trailing zeros trimmed, as the
spec asks). `FrameParser.feed(data)` returns complete, CRC-checked frames as `(msg_id, fields)`
and resynchronises on garbage: a bad CRC, an unknown id or a length that can never complete all
cost the garbage bytes only, counted in `parser.rejected`; so does a payload longer than its
message (an oversize frame). MAVLink 1 frames are accepted too.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Callable


_fast_crc: Callable[[bytes, int], int] | None
try:  # pymavlink's own optional accelerator; the table below is the portable fallback
    from fastcrc.crc16 import mcrf4xx as _fast_crc
except ImportError:  # pragma: no cover - exercised only where fastcrc is absent
    _fast_crc = None

MAGIC_V2 = 0xFD
MAGIC_V1 = 0xFE
_SIGNED = 0x01
_SIGNATURE_LEN = 13


def _crc_table() -> list[int]:
    table = []
    for byte in range(256):
        tmp = byte
        crc = 0
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if (crc ^ tmp) & 1 else crc >> 1
            tmp >>= 1
        table.append(crc)
    return table


_TABLE = _crc_table()


def x25(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX (MAVLink's X.25 checksum) of `data`, continuing from `crc`."""
    if _fast_crc is not None:
        return _fast_crc(bytes(data), crc)
    for b in bytes(data):
        crc = (crc >> 8) ^ _TABLE[(crc ^ b) & 0xFF]
    return crc


@dataclass(frozen=True)
class MessageSpec:
    """Wire layout of one message, read from pymavlink's dialect class."""

    msg_id: int
    name: str
    crc_extra: int
    struct: struct.Struct
    fields: tuple[str, ...]      # wire order
    arrays: tuple[int, ...]      # 0 for a scalar field, else its length
    extra: bytes = field(init=False, repr=False)    # crc_extra as the byte the CRC ends with
    _spans: tuple[tuple[str, int, int | None], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "extra", bytes((self.crc_extra,)))
        spans, i = [], 0
        for name, n in zip(self.fields, self.arrays):
            spans.append((name, i, i + n if n else None))
            i += n or 1
        object.__setattr__(self, "_spans", tuple(spans))

    @classmethod
    def of(cls, msg_class) -> "MessageSpec":
        return cls(msg_class.id, msg_class.msgname, msg_class.crc_extra,
                   struct.Struct(msg_class.unpacker.format),
                   tuple(msg_class.ordered_fieldnames), tuple(msg_class.array_lengths))

    def pack(self, values: dict) -> bytes:
        flat: list = []
        for name, n in zip(self.fields, self.arrays):
            v = values.get(name, 0)
            if n:
                flat.extend(v if v != 0 else (0,) * n)
            else:
                flat.append(v)
        return self.struct.pack(*flat)

    def unpack(self, payload: bytes) -> dict:
        size = self.struct.size
        if len(payload) != size:
            payload = (payload + bytes(size))[:size]
        flat = self.struct.unpack(payload)
        return {name: flat[a] if b is None else flat[a:b] for name, a, b in self._spans}


_SPECS: dict[int, MessageSpec] = {}


def specs() -> dict[int, MessageSpec]:
    """Every message of pymavlink's `common` dialect by id, read at the first need: importing
    the dialect takes a tenth of a second, which no `manta` command that flies nothing should
    pay (`manta --help`)."""
    if not _SPECS:
        from pymavlink.dialects.v20 import common as dialect
        _SPECS.update({cls.id: MessageSpec.of(cls) for cls in dialect.mavlink_map.values()})
    return _SPECS


def __getattr__(name: str) -> object:
    if name == "SPECS":             # `wire.SPECS`, as before: the dialect read on first use
        return specs()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


HEARTBEAT = 0
COMMAND_LONG = 76
COMMAND_ACK = 77
HIL_ACTUATOR_CONTROLS = 93
DISTANCE_SENSOR = 132
HIL_SENSOR = 107
HIL_GPS = 113
HIL_STATE_QUATERNION = 115
MAV_CMD_SET_MESSAGE_INTERVAL = 511


def encode(msg_id: int, values: dict, *, seq: int, sysid: int = 1, compid: int = 51) -> bytes:
    """One MAVLink 2 frame of message `msg_id` with field `values` (missing fields are 0)."""
    spec = specs()[msg_id]
    payload = spec.pack(values).rstrip(b"\0") or b"\0"
    header = struct.pack("<BBBBBBBHB", MAGIC_V2, len(payload), 0, 0, seq & 0xFF, sysid, compid,
                         msg_id & 0xFFFF, msg_id >> 16)
    crc = x25(header[1:] + payload + bytes((spec.crc_extra,)))
    return header + payload + struct.pack("<H", crc)


class FrameParser:
    """Incremental MAVLink 1/2 parser that survives garbage without stalling."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.frames = 0
        self.rejected = 0       # bytes thrown away: garbage, bad CRC, unknown ids

    @property
    def pending(self) -> bool:
        """Whether bytes of an incomplete frame are held from an earlier feed."""
        return bool(self._buf)

    def feed(self, data: bytes) -> list[tuple[int, dict]]:
        """Append `data`; return every complete valid frame as (msg_id, fields)."""
        if not self._buf and len(data) >= 12 and data[0] == MAGIC_V2 and \
                len(data) == 12 + data[1] + (_SIGNATURE_LEN if data[2] & _SIGNED else 0):
            frame = _exact_v2(data)         # the lockstep case: one whole frame per read
            if frame is not None:
                self.frames += 1
                return [frame]
        return self._feed(data)

    def _feed(self, data: bytes) -> list[tuple[int, dict]]:
        buf = self._buf
        buf += data
        out: list[tuple[int, dict]] = []
        i = framed = 0
        while True:
            j = _next_magic(buf, i)
            if j < 0:
                i = len(buf)
                break
            status, end, frame = self._try_frame(buf, j)
            if status == "ok":
                out.append(frame)
                framed += end - j
                i = end
            elif status == "bad":
                i = j + 1
            else:  # incomplete: a later complete frame means this magic was garbage
                k = self._later_complete(buf, j + 1)
                if k < 0:
                    i = j
                    break
                i = k
        self.frames += len(out)
        self.rejected += i - framed
        del buf[:i]
        return out

    def _later_complete(self, buf: bytearray, start: int) -> int:
        j = start
        while True:
            j = _next_magic(buf, j)
            if j < 0:
                return -1
            if self._try_frame(buf, j)[0] == "ok":
                return j
            j += 1

    def _try_frame(self, buf: bytearray, i: int):
        avail = len(buf) - i
        if avail < 2:
            return "incomplete", 0, None
        v2 = buf[i] == MAGIC_V2
        head = 10 if v2 else 6
        if avail < head:
            return "incomplete", 0, None
        plen = buf[i + 1]
        sig = _SIGNATURE_LEN if v2 and buf[i + 2] & _SIGNED else 0
        end = i + head + plen + 2 + sig
        if len(buf) < end:
            return "incomplete", 0, None
        msg_id = (buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16) if v2 else buf[i + 5]
        spec = specs().get(msg_id)
        if spec is None or plen > spec.struct.size:     # unknown, or longer than its message
            return "bad", 0, None
        stop = i + head + plen
        if x25(spec.extra, x25(buf[i + 1:stop])) != buf[stop] | buf[stop + 1] << 8:
            return "bad", 0, None
        return "ok", end, (msg_id, spec.unpack(bytes(buf[i + head:stop])))


def _exact_v2(data: bytes) -> tuple[int, dict] | None:
    spec = specs().get(data[7] | data[8] << 8 | data[9] << 16)
    if spec is None or data[1] > spec.struct.size:
        return None
    stop = 10 + data[1]
    if x25(spec.extra, x25(data[1:stop])) != data[stop] | data[stop + 1] << 8:
        return None
    return spec.msg_id, spec.unpack(data[10:stop])


def _next_magic(buf: bytearray, start: int) -> int:
    a = buf.find(MAGIC_V2, start)
    b = buf.find(MAGIC_V1, start)
    if a < 0:
        return b
    if b < 0:
        return a
    return min(a, b)


class Sequence:
    """The packet sequence number of one link, shared by all its encoders."""

    def __init__(self) -> None:
        self.value = 0

    def next(self) -> int:
        v = self.value
        self.value = (v + 1) & 0xFF
        return v


class Encoder:
    """Frames of one message id from flat field values in wire order (the hot path: one struct
    pack, one trim, one CRC call and two joins a frame)."""

    def __init__(self, msg_id: int, seq: Sequence, *, sysid: int = 1, compid: int = 51) -> None:
        self.spec = specs()[msg_id]
        self._pack = self.spec.struct.pack
        self._extra = bytes((self.spec.crc_extra,))
        self._ids = bytes((sysid, compid, msg_id & 0xFF, (msg_id >> 8) & 0xFF, msg_id >> 16))
        self.seq = seq
        #: the 5 header bytes after the length byte and before the payload, by sequence number
        self._heads = [bytes((0, 0, s)) + self._ids for s in range(256)]
        self._crc = _fast_crc if _fast_crc is not None else x25

    def frame(self, *flat) -> bytes:
        payload = self._pack(*flat).rstrip(b"\0") or b"\0"
        seq = self.seq
        s = seq.value
        seq.value = (s + 1) & 0xFF
        body = _LENGTH[len(payload)] + self._heads[s] + payload
        crc = self._crc(body + self._extra, 0xFFFF)
        return b"\xfd" + body + _CRC_BYTES(crc)


_HEAD = struct.Struct("<BBBB")
_LENGTH = [bytes((n,)) for n in range(256)]
_CRC_BYTES = struct.Struct("<H").pack


class ActuatorFrame:
    """HIL_ACTUATOR_CONTROLS read straight from one whole MAVLink 2 frame (the lockstep case:
    PX4's one answer per read), without the generic parser's per-field dict: `read(data)` gives
    (time_usec, controls[16], mode, flags), or None where `data` is not exactly one such frame
    with a good CRC (the caller then feeds the generic `FrameParser`)."""

    def __init__(self) -> None:
        spec = specs()[HIL_ACTUATOR_CONTROLS]
        self.size = spec.struct.size
        self._unpack = spec.struct.unpack
        self._extra = spec.extra
        self._pad = bytes(self.size)
        self._crc = _fast_crc if _fast_crc is not None else x25
        if spec.fields != ("time_usec", "flags", "controls", "mode") or spec.arrays[2] != 16:
            raise RuntimeError(f"pymavlink's HIL_ACTUATOR_CONTROLS layout changed: {spec.fields}")

    def read(self, data: bytes) -> tuple[int, tuple[float, ...], int, int] | None:
        n = len(data)
        if n < 12 or data[0] != MAGIC_V2 or data[7] != HIL_ACTUATOR_CONTROLS or data[8] or \
                data[9] or data[2] & _SIGNED:
            return None
        plen = data[1]
        if n != 12 + plen or plen > self.size:
            return None
        stop = 10 + plen
        if self._crc(data[1:stop] + self._extra, 0xFFFF) != data[stop] | data[stop + 1] << 8:
            return None
        payload = data[10:stop]
        if plen != self.size:
            payload = payload + self._pad[plen:]
        flat = self._unpack(payload)
        return flat[0], flat[2:18], flat[18], flat[1]
