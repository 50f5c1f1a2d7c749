"""The cost of a signal map per lockstep step, against the PX4 codec's own encode in the same run.

    python bench/signal_map.py [--n 2000]

A stand-in quadrotor (tests/support/standin.py) is seen twice: with manta's names (the codec
reads it as is) and re-expressed in NED/FRD, g, deg/s, gauss, Euler angles in degrees and
geodetic GPS, read through a `SignalView` that converts it back. Printed: the PX4 codec's encode
per step from manta's names (the baseline) and through the map (the view converts what the
codec reads, when it reads it), and their ratio; the target is a ratio below 2, so a map
never makes the bridge the limit.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from _timing import best  # noqa: E402

from bridge.maps import convert  # noqa: E402
from bridge.maps.mapping import infer_mapping  # noqa: E402
from bridge.px4.codec import Px4Codec  # noqa: E402
from bridge.maps.signals import Field, SignalMap, SignalView  # noqa: E402
from bridge.steppers.base import Role, Signal  # noqa: E402


def _standin():
    """tests/support/standin.py's StandinQuad (loaded by path: tests/support/ is a helper folder, not a package)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("standin", ROOT / "tests/support/standin.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.StandinQuad()


class Foreign:
    """The stand-in's values in other conventions (computed once: the bench times the view)."""

    def __init__(self, manta: dict) -> None:
        plane = convert.TangentPlane()
        frd = convert.flu_to_frd
        lat, lon, alt = plane.to_geodetic(manta["quad.gps.position"])
        q = convert.quat_flu_enu_to_frd_ned(manta["quad.attitude"])
        roll, pitch, yaw = (math.degrees(a) for a in convert.euler_frd_ned(q))
        self._values = {
            "acc": [c / convert.G0 for c in frd(manta["quad.imu.accel"])],
            "omega_b": [math.degrees(c) for c in frd(manta["quad.imu.gyro"])],
            "B": [c * 1e4 for c in frd(manta["quad.mag.B"])],
            "lat": [lat], "lon": [lon], "alt": [alt],
            "pos_ned": list(convert.enu_to_ned(manta["quad.position"])),
            "vel_ned": list(convert.enu_to_ned(manta["quad.velocity"])),
            "euler": [roll, pitch, yaw],
            "rates_b": list(frd(manta["quad.angular_velocity"]))}
        self.signals = {n: Signal(n, len(v), Role.OUTPUT) for n, v in self._values.items()}
        self.signals.update((f"pwm[{i}]", Signal(f"pwm[{i}]", 1, Role.INPUT)) for i in range(4))
        self.dt_us, self.n = 4000, 0

    def values(self) -> dict:
        return self._values

    def select(self, names) -> None:
        """The values are fixed: `values()` keeps giving them all."""


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000)
    args = p.parse_args(argv)
    st = _standin()
    manta = dict(st.values())
    foreign = Foreign(manta)
    view = SignalView(foreign, [SignalMap(
        craft="quad", accel=Field("acc", frame="FRD", unit="g"),
        gyro=Field("omega_b", frame="FRD", unit="deg/s"),
        mag=Field("B", frame="FRD", unit="gauss"),
        gps_position=Field(["lat", "lon", "alt"], frame="WGS84"),
        position=Field("pos_ned", frame="NED"), velocity=Field("vel_ned", frame="NED"),
        attitude=Field("euler", form="euler_zyx_deg", frame="NED"),
        angular_velocity=Field("rates_b", frame="FRD"))])
    plain = Px4Codec(infer_mapping(st.signals), dt_us=4000)
    mapped = Px4Codec(infer_mapping(view.signals, actuators={i: f"pwm[{i}]" for i in range(4)}),
                      dt_us=4000)
    n = [0, 0]

    def encode_plain() -> None:
        plain.encode(n[0], 4000 * (n[0] + 1), manta)
        n[0] += 1

    def encode_mapped() -> None:
        mapped.encode(n[1], 4000 * (n[1] + 1), view.values())
        n[1] += 1

    t_plain = t_mapped = float("inf")
    for _ in range(3):            # interleaved: this machine is shared
        t_plain = min(t_plain, best(encode_plain, args.n))
        t_mapped = min(t_mapped, best(encode_mapped, args.n))
    print(f"PX4 codec, manta's names        {t_plain * 1e6:8.2f} us/step  (baseline)")
    print(f"PX4 codec through a signal map  {t_mapped * 1e6:8.2f} us/step  "
          f"ratio {t_mapped / t_plain:.2f} (target < 2: +{(t_mapped - t_plain) * 1e6:.1f} us)")

if __name__ == "__main__":
    main()
