"""What to start for each autopilot instance (`AutopilotSpec`): the command line, environment,
work folder name, the ports manta serves it on and the ports the process itself binds (checked
free before anything starts), and how the launcher talks MAVLink to it.

PX4 SITL (`px4_specs`): instance i runs `bin/px4 -i i -d -w WORK/px4_i ETC` with
PX4_SIM_MODEL=<airframe>; it connects to the simulator on TCP 4560 + i and binds UDP 18570 + i
(its ground-station link; it sends to 14550), 14580 + i (the API link; it sends to 14540 + i) and
14280 + i (onboard payload), as PX4's ROMFS px4-rc.mavlink sets them.

ArduPilot SITL (`ardupilot_specs`): instance i runs `arducopter --model JSON:127.0.0.1 -I i`
in WORK/ardupilot_i (its eeprom.bin and logs); its JSON backend sends servo frames to UDP
9002 + 10 i (manta) from a port of its own; SERIAL0 listens on TCP 5760 + 10 i and waits for a
connection before the autopilot starts (the launcher's link), SERIAL1 on 5762 + 10 i (a ground
station's), SERIAL2 on 5763 + 10 i.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

PX4_SIM_PORT = 4560
PX4_GCS_PORT = 18570            # + i: PX4's ground-station link (UDP, PX4 binds it)
PX4_API_LOCAL = 14580           # + i: PX4's API/offboard link (binds), sending to 14540 + i
PX4_API_REMOTE = 14540
PX4_PAYLOAD_PORT = 14280
AP_JSON_PORT = 9002             # + 10 i: manta's end of ArduPilot's JSON backend
AP_SERIAL0 = 5760               # + 10 i: TCP, waits for a connection (the launcher's)
AP_SERIAL1 = 5762
AP_SERIAL2 = 5763
INSTANCE_MAX = 255 - 1          # PX4's MAV_SYS_ID is 1 + i, and ArduPilot's ports stay < 65536


@dataclass(frozen=True)
class Port:
    """A port the autopilot process binds itself: must be free before it starts."""

    proto: str                  # "tcp" | "udp"
    port: int
    what: str


@dataclass(frozen=True)
class AutopilotSpec:
    """One autopilot process to start.

    `kind` is "px4" or "ardupilot"; `sim_port` the port manta serves it on (PX4: TCP, it
    connects; ArduPilot: UDP, it sends); `binds` the ports the process binds; `link` the
    launcher's own MAVLink link to it ("udpout:HOST:PORT" or "tcp:HOST:PORT"); `mavlink` the
    connection string a ground station (yours) uses.
    """

    kind: str
    index: int
    argv: tuple[str, ...]
    env: Mapping[str, str]
    folder: str
    sim_port: int
    binds: tuple[Port, ...]
    link: str
    mavlink: str
    title: str = ""
    extra_env: Mapping[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.title or f"{self.kind} instance {self.index}"

    @property
    def program(self) -> str:
        return self.argv[0]


def _instances(instances: int | Sequence[int], who: str) -> list[int]:
    out = list(range(instances)) if isinstance(instances, int) else [int(i) for i in instances]
    bad = [i for i in out if not 0 <= i <= INSTANCE_MAX]
    if not out or bad or len(set(out)) != len(out):
        raise ValueError(f"{who}: instances {out!r}: pass distinct instance numbers 0.."
                         f"{INSTANCE_MAX} (one per autopilot process)")
    return out


def px4_airframe(name: str) -> str:
    """PX4_SIM_MODEL for an airframe: "none_iris", "sihsim_quadx"; a ROMFS file name such as
    "10040_sihsim_quadx" is taken without its number."""
    name = name.strip()
    found = re.fullmatch(r"\d+_(.+)", name)
    model = found.group(1) if found else name
    if not re.fullmatch(r"[A-Za-z0-9_\-]+", model):
        raise ValueError(f"--airframe {name!r}: pass a PX4 airframe name such as none_iris or "
                         "10040_sihsim_quadx (ROMFS/px4fmu_common/init.d-posix/airframes)")
    return model


def px4_build(build: str | os.PathLike) -> tuple[Path, Path]:
    """(bin/px4, etc) of a PX4 SITL build folder, given the folder or its bin/px4; not
    checked here (`Launch.check` reports a missing one)."""
    path = Path(build).expanduser().absolute()
    if path.name == "px4" and path.parent.name == "bin":
        path = path.parent.parent
    return path / "bin" / "px4", path / "etc"


def px4_specs(build: str | os.PathLike, *, airframe: str = "none_iris",
              instances: int | Sequence[int] = 1, host: str = "127.0.0.1",
              extra_env: Mapping[str, str] | None = None) -> list[AutopilotSpec]:
    """One spec per PX4 instance (see the module docstring); `instances`: a count (0..N-1)
    or the instance numbers."""
    exe, etc = px4_build(build)
    model = px4_airframe(airframe)
    specs = []
    for i in _instances(instances, "PX4"):
        env = {"PX4_SIM_MODEL": model, "PX4_SIM_HOSTNAME": host, **dict(extra_env or {})}
        folder = f"px4_{i}"
        specs.append(AutopilotSpec(
            kind="px4", index=i, argv=(str(exe), "-i", str(i), "-d", "-w", folder, str(etc)),
            env=env, folder=folder, sim_port=PX4_SIM_PORT + i,
            binds=(Port("udp", PX4_GCS_PORT + i, "its ground-station link"),
                   Port("udp", PX4_API_LOCAL + i, "its API link"),
                   Port("udp", PX4_PAYLOAD_PORT + i, "its onboard payload link")),
            link=f"udpout:127.0.0.1:{PX4_GCS_PORT + i}",
            mavlink=f"udpin:0.0.0.0:{PX4_API_REMOTE + i}",
            title=f"PX4 instance {i} ({model})"))
    return specs


def ardupilot_specs(binary: str | os.PathLike, *, instances: int | Sequence[int] = 1,
                    defaults: Sequence[str | os.PathLike] = (), speedup: float | None = None,
                    home: str | None = None, model: str = "JSON:127.0.0.1",
                    host: str = "127.0.0.1") -> list[AutopilotSpec]:
    """One spec per ArduPilot instance (see the module docstring). `defaults`: parameter files
    (absolute paths are passed: the process runs in its own folder); `home`:
    "lat,lon,alt[,yaw]"; `model`: ArduPilot's --model (JSON:HOST flies with manta; `quad`,
    `plane`, ... fly ArduPilot's own physics)."""
    exe = str(Path(binary).expanduser().absolute())
    if home is not None and home.count(",") == 2:
        home = home + ",0"              # ArduPilot's --home wants a heading too
    parms = ",".join(str(Path(p).expanduser().resolve()) for p in defaults)
    json_backend = model.startswith("JSON")
    specs = []
    for i in _instances(instances, "ArduPilot"):
        argv = [exe, "--model", model, "-I", str(i)]
        if speedup is not None:
            argv += ["--speedup", f"{speedup:g}"]
        if home:
            argv += ["--home", home]
        if parms:
            argv += ["--defaults", parms]
        binds = [Port("tcp", AP_SERIAL0 + 10 * i, "its SERIAL0"),
                 Port("tcp", AP_SERIAL1 + 10 * i, "its SERIAL1"),
                 Port("tcp", AP_SERIAL2 + 10 * i, "its SERIAL2")]
        specs.append(AutopilotSpec(
            kind="ardupilot", index=i, argv=tuple(argv), env={}, folder=f"ardupilot_{i}",
            sim_port=AP_JSON_PORT + 10 * i if json_backend else 0, binds=tuple(binds),
            link=f"tcp:127.0.0.1:{AP_SERIAL0 + 10 * i}",
            mavlink=f"tcp:127.0.0.1:{AP_SERIAL1 + 10 * i}",
            title=f"ArduPilot instance {i} ({Path(exe).name})"))
    return specs
