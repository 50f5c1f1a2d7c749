"""A synthetic flight for the log comparison's tests: a closed-form truth written as the
bridge's flight CSV, and the estimate an autopilot would log (truth plus known errors, about an
EKF origin away from manta's world origin) as a PX4 ULog or an ArduPilot DataFlash log."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from bridge.compare.frames import enu_to_ned, euler_to_quat, quat_to_euler
from bridge.maps.convert import Home, TangentPlane
from dataflash_writer import DataFlashWriter
from ulog_writer import ULogWriter

HOME = Home(47.397742, 8.545594, 488.0)
RATE, DURATION = 50.0, 60.0
ORIGIN_ENU = np.array([3.0, -2.0, 0.5])          # the EKF origin in manta's world (m, ENU)
H_ERR = np.array([0.3, -0.4])                     # NED horizontal position error: 0.5 m
V_AMP, V_PERIOD = 0.2, 10.0                       # vertical error 0.2 sin(2 pi t / 10) m
VEL_ERR = np.array([0.1, 0.0, -0.05])             # m/s
YAW_ERR = math.radians(2.0)


def truth(t: np.ndarray) -> dict[str, np.ndarray]:
    """ENU position, velocity and NED roll/pitch/yaw (rad) of a climbing circle."""
    w = 0.2
    pos = np.stack([10 * np.sin(w * t), 10 * (1 - np.cos(w * t)),
                    5 * (1 - np.exp(-t / 5)) + np.sin(0.7 * t)], axis=1)
    vel = np.stack([10 * w * np.cos(w * t), 10 * w * np.sin(w * t),
                    np.exp(-t / 5) + 0.7 * np.cos(0.7 * t)], axis=1)
    rpy = np.stack([np.radians(5) * np.sin(0.5 * t), np.radians(3) * np.cos(0.3 * t),
                    (0.1 * t + np.pi) % (2 * np.pi) - np.pi], axis=1)
    return {"pos": pos, "vel": vel, "rpy": rpy}


def times() -> np.ndarray:
    return np.arange(int(DURATION * RATE) + 1) / RATE


def write_csv(path: Path, craft: str = "quad") -> Path:
    """The truth as bridge/observers/log.py writes it (its columns, its units)."""
    t = times()
    tr = truth(t)
    cols = ["tick", "time_us"] + [f"{craft}.{k}" for k in (
        "east", "north", "up", "v_east", "v_north", "v_up", "roll_deg", "pitch_deg", "yaw_deg",
        "armed")] + [f"{craft}.controls[{i}]" for i in range(4)]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for i, ti in enumerate(t):
            w.writerow([i * 5, round(ti * 1e6), *tr["pos"][i], *tr["vel"][i],
                        *np.degrees(tr["rpy"][i]), 1, 0.5, 0.5, 0.5, 0.5])
    return path


def estimate(t: np.ndarray) -> dict[str, np.ndarray]:
    """What the EKF believes at t: NED about its origin, with the known errors."""
    tr = truth(t)
    pos = enu_to_ned(tr["pos"]) - enu_to_ned(ORIGIN_ENU[None, :])
    pos[:, :2] += H_ERR
    pos[:, 2] += V_AMP * np.sin(2 * np.pi * t / V_PERIOD)
    vel = enu_to_ned(tr["vel"]) + VEL_ERR
    q_true = euler_to_quat(tr["rpy"])
    half = YAW_ERR / 2                       # q_z(yaw error) * q: the yaw off, roll and pitch not
    qz = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])
    q = np.stack([_mul(qz, qi) for qi in q_true])
    return {"pos": pos, "vel": vel, "q": q, "rpy": quat_to_euler(q)}


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def origin_geodetic() -> tuple[float, float, float]:
    return TangentPlane(HOME).to_geodetic(ORIGIN_ENU)


LOCAL_POSITION = ["uint64_t timestamp", "uint64_t ref_timestamp", "double ref_lat",
                  "double ref_lon", "float x", "float y", "float z", "float vx", "float vy",
                  "float vz", "float ref_alt", "bool xy_valid", "bool z_valid",
                  "bool v_xy_valid", "bool v_z_valid", "bool xy_global", "bool z_global",
                  "uint8_t[3] _padding0"]


def write_ulog(path: Path, *, clock_offset_s: float = 0.0) -> Path:
    """A ULog as PX4 writes these topics (vehicle_local_position at 50 Hz from before the
    flight's start, vehicle_attitude, estimator_innovations); PX4's clock = manta's time minus
    `clock_offset_s`."""
    lat, lon, alt = origin_geodetic()
    t = times()
    est = estimate(t)
    w = ULogWriter(path)
    w.format("vehicle_local_position", LOCAL_POSITION)
    w.format("vehicle_attitude", ["uint64_t timestamp", "float[4] q"])
    for topic in ("estimator_innovations", "estimator_innovation_test_ratios"):
        w.format(topic, ["uint64_t timestamp", "float[2] gps_hpos", "float gps_vpos",
                         "float baro_vpos", "float[3] mag_field"])
    w.info("char[10] sys_name", b"PX4 (test)")
    lp, att, inn, ratio = (w.subscribe(n) for n in (
        "vehicle_local_position", "vehicle_attitude", "estimator_innovations",
        "estimator_innovation_test_ratios"))
    us = lambda ti: round((ti - clock_offset_s) * 1e6)  # noqa: E731
    # the EKF without a fix at first (invalid, dropped), then valid samples
    w.data(lp, timestamp=us(0), xy_valid=False, z_valid=False)
    for i, ti in enumerate(t):
        w.data(lp, timestamp=us(ti), ref_timestamp=us(0), ref_lat=lat, ref_lon=lon,
               ref_alt=alt, x=est["pos"][i, 0], y=est["pos"][i, 1], z=est["pos"][i, 2],
               vx=est["vel"][i, 0], vy=est["vel"][i, 1], vz=est["vel"][i, 2], xy_valid=True,
               z_valid=True, v_xy_valid=True, v_z_valid=True, xy_global=True, z_global=True)
        w.data(att, timestamp=us(ti), q=list(est["q"][i]))
        w.data(inn, timestamp=us(ti), gps_hpos=[0.1, -0.1], gps_vpos=0.0, baro_vpos=0.05,
               mag_field=[0.0, 0.0, 0.0])
        if i % 25 == 0:                 # 2 Hz, as PX4's logger writes estimator* topics
            w.data(ratio, timestamp=us(ti), gps_hpos=[0.2, 0.2], baro_vpos=0.01)
    w.close()
    return path


def write_dataflash(path: Path, *, clock_offset_s: float) -> Path:
    """An ArduPilot DataFlash log: XKF1/XKF3 of cores 0 and 1 (core 1 garbage, to be ignored),
    the EKF origin (ORGN), ArduPilot's clock = manta's time minus `clock_offset_s`."""
    lat, lon, alt = origin_geodetic()
    t = times()
    est = estimate(t)
    w = DataFlashWriter(path)
    # ArduPilot's own formats (libraries/AP_NavEKF3/LogStructure.h): centidegrees, cm innovations
    w.fmt(150, "XKF1", "QBccCfffffffccce",
          "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH")
    w.fmt(151, "XKF3", "QBcccccchhhccff",
          "TimeUS,C,IVN,IVE,IVD,IPN,IPE,IPD,IMX,IMY,IMZ,IYAW,IVT,RErr,ErSc")
    w.fmt(152, "ORGN", "QBLLe", "TimeUS,Type,Lat,Lng,Alt")
    us = lambda ti: round((ti - clock_offset_s) * 1e6)  # noqa: E731
    w.write("ORGN", TimeUS=us(0), Type=0, Lat=lat, Lng=lon, Alt=alt)
    for i, ti in enumerate(t):
        r, p, y = np.degrees(est["rpy"][i])
        for core in (0, 1):
            k = 1.0 if core == 0 else 50.0
            w.write("XKF1", TimeUS=us(ti), C=core, Roll=r, Pitch=p, Yaw=y % 360.0,
                    VN=k * est["vel"][i, 0], VE=k * est["vel"][i, 1], VD=k * est["vel"][i, 2],
                    PN=k * est["pos"][i, 0], PE=k * est["pos"][i, 1], PD=k * est["pos"][i, 2])
            w.write("XKF3", TimeUS=us(ti), C=core, IVN=0.02 * k, IPN=0.1 * k, IPD=-0.03 * k)
    w.close()
    return path
