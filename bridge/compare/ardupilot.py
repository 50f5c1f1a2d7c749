"""ArduPilot's estimate from its DataFlash log (pymavlink's DFReader): XKF1 of core 0 (EKF3's
PN, PE, PD about the EKF origin; VN, VE, VD; Roll, Pitch, Yaw in degrees), the EKF origin
(ORGN, Type 0) and the innovations of XKF3 (core 0)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .estimate import Estimate, Series
from .frames import euler_to_quat
from .truth import CompareError

_HINT = "pip install 'manta-sim[compare]' (or, in a checkout, pip install -e '.[compare]')"
INNOVATIONS = ("IVN", "IVE", "IVD", "IPN", "IPE", "IPD", "IMX", "IMY", "IMZ", "IYAW", "IVT")


def read_dataflash(path: str | Path) -> Estimate:
    """The estimate of EKF core 0 in an ArduPilot DataFlash log (.bin, or a text .log)."""
    try:
        from pymavlink import DFReader
    except ImportError:
        raise CompareError(f"reading an ArduPilot DataFlash log needs pymavlink: {_HINT}") \
            from None
    path = Path(path)
    try:
        reader = (DFReader.DFReader_text(str(path)) if path.suffix.lower() == ".log"
                  else DFReader.DFReader_binary(str(path)))
    except (OSError, ValueError, IndexError, KeyError) as e:
        raise CompareError(f"{path}: not a readable DataFlash log ({e}); pass the .bin "
                           f"ArduPilot wrote (logs/ of its work folder).") from None
    kf1: list[list[float]] = []
    kf3: list[list[float]] = []
    origin = None
    while True:
        m = reader.recv_match(type=["XKF1", "XKF3", "ORGN"])
        if m is None:
            break
        kind = m.get_type()
        if getattr(m, "C", 0) != 0:
            continue
        if kind == "XKF1":
            kf1.append([m.TimeUS * 1e-6, m.PN, m.PE, m.PD, m.VN, m.VE, m.VD, m.Roll, m.Pitch,
                        m.Yaw])
        elif kind == "XKF3":
            kf3.append([m.TimeUS * 1e-6] + [float(getattr(m, k, np.nan)) for k in INNOVATIONS])
        elif kind == "ORGN" and getattr(m, "Type", 0) == 0:
            origin = (float(m.Lat), float(m.Lng), float(m.Alt))
    if len(kf1) < 2:
        raise CompareError(f"{path}: fewer than two XKF1 (EKF3 core 0) records; fly with "
                           f"EK3_ENABLE 1 and LOG_BITMASK logging the EKF (the default).")
    a = np.array(kf1)
    t = a[:, 0]
    att = euler_to_quat(np.radians(a[:, 7:10]))
    est = Estimate("ArduPilot DataFlash", Series(t, a[:, 1:4]), Series(t, a[:, 4:7]),
                   Series(t, att), origin=origin)
    if kf3:
        b = np.array(kf3)
        for j, name in enumerate(INNOVATIONS, start=1):
            ok = np.isfinite(b[:, j])
            if ok.any() and np.any(b[ok, j] != 0):
                est.innovations[name] = Series(b[ok, 0], b[ok, j][:, None])
    return est
