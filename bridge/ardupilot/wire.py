"""ArduPilot's servo frame, as `libraries/SITL/SIM_JSON.h` packs it (little endian, no padding):

    uint16 magic (18458: 16 channels; 29569: 32 channels, SERVO_32_ENABLE = 1)
    uint16 frame_rate   (Hz: the physics step ArduPilot asks for, its SIM_RATE_HZ)
    uint32 frame_count  (+1 per answered frame; the same count again is a resend; reset to 0
                         by a new ArduPilot process)
    uint16 pwm[16 | 32] (us)

Anything else (another length, another magic) is not a frame: `parse()` returns None.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

MAGIC_16 = 18458
MAGIC_32 = 29569
FRAME_16 = struct.Struct("<HHI16H")      # 40 bytes
FRAME_32 = struct.Struct("<HHI32H")      # 72 bytes
_BY_SIZE = {FRAME_16.size: (FRAME_16, MAGIC_16), FRAME_32.size: (FRAME_32, MAGIC_32)}


class ServoFrame(NamedTuple):
    magic: int
    frame_rate: int
    frame_count: int
    pwm: tuple[int, ...]


_frame = ServoFrame._make       # tuple.__new__ directly: cheaper than the NamedTuple's __new__


def parse(data: bytes) -> ServoFrame | None:
    """The servo frame in one datagram, or None when it is not exactly one."""
    entry = _BY_SIZE.get(len(data))
    if entry is None:
        return None
    fmt, magic = entry
    fields = fmt.unpack(data)
    if fields[0] != magic:
        return None
    return _frame((magic, fields[1], fields[2], fields[3:]))


def pack(frame_rate: int, frame_count: int, pwm, *, channels: int = 16) -> bytes:
    """A servo frame as ArduPilot sends it (for tests, benchmarks and stand-ins)."""
    fmt, magic = (FRAME_16, MAGIC_16) if channels == 16 else (FRAME_32, MAGIC_32)
    values = list(pwm)[:channels]
    values += [0] * (channels - len(values))
    return fmt.pack(magic, frame_rate, frame_count, *values)
