"""ArduPilot's pieces put together: one ArduPilot link per craft (`ardupilot_links`),
`ardupilot_lockstep()`, a world flown by ArduPilot alone (stepped a whole number of model ticks
per frame) on the shared scheduler (a fleet of PX4 and ArduPilot: `bridge.fleet`), and
`ARDUPILOT`, the one object that says all the bridge needs to know of ArduPilot
(bridge.core.autopilot)."""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Sequence

from manta import _deprecated as deprecated

from ..core.autopilot import Assembly, Autopilot, Defaults, MapRules
from ..core.report import Reporter, default_reporter
from ..core.scheduler import Lockstep, LockstepOptions, Observer
from ..steppers.base import Stepper
from ..steppers.substeps import Substeps as _Substeps
from ..transports.udp import UdpEndpoint
from .channels import ArduPilotMapping, infer_ardupilot_mappings
from .codec import ArduPilotCodec, ArduPilotOptions
from .follow import RateFollower, following_stepper, keep_lockstep_in_time
from .link import ArduPilotLink

__all__ = ["ARDUPILOT", "ardupilot_lockstep", "ardupilot_links", "endpoints_at", "frame_plan",
           "DEFAULT_PORT", "INSTANCE_PORT_STEP", "DEFAULT_TICK_US"]

__getattr__ = deprecated.module_getattr(__name__)     # Substeps: bridge.steppers.substeps

DEFAULT_PORT = 9002
INSTANCE_PORT_STEP = 10     # sim_vehicle.py -I i: ArduPilot instance i uses port 9002 + 10 i
DEFAULT_TICK_US = 1000      # 1 kHz: above ArduCopter's 400 Hz loop, as SIM_RATE_HZ should be


def frame_plan(tick_us: int, frame_rate: float | None) -> tuple[int, int, int]:
    """(frame rate Hz, frame us, model ticks per frame) for a model tick and the frame rate
    ArduPilot is to send (None: one tick per frame); ValueError naming both when they do not
    fit: ArduPilot's frame_rate is a whole number of Hz, the bridge's clock whole microseconds,
    and a frame must be a whole number of model ticks."""
    tick_hz = 1e6 / tick_us
    if frame_rate is None:
        rate = round(tick_hz)
        if abs(rate - tick_hz) > 1e-9 * tick_hz:
            raise ValueError(f"the model tick {tick_us} us is {tick_hz:.6g} Hz, not a whole "
                             "frame rate ArduPilot can send (its frame_rate is whole Hz). Use "
                             "a tick such as 1000 us (1000 Hz) or 2500 us (400 Hz), or pass "
                             "--frame-rate.")
    else:
        rate = round(frame_rate)
        if rate != frame_rate or not 1 <= rate <= 65535:
            raise ValueError(f"frame rate {frame_rate!r} Hz: ArduPilot's frame_rate is a whole "
                             "number of Hz in 1..65535")
    if 1_000_000 % rate:
        raise ValueError(f"ArduPilot frames at {rate} Hz last {1e6 / rate:.6g} us, not a whole "
                         f"number of microseconds, which the bridge's clock needs. Use a frame "
                         f"rate dividing 1000000 (1000, 800, 500, 400 Hz ...) and set "
                         f"ArduPilot's SIM_RATE_HZ to it.")
    frame_us = 1_000_000 // rate
    if frame_us % tick_us:
        raise ValueError(f"ArduPilot frames at {rate} Hz ({frame_us} us) are not a whole number "
                         f"of the model's {tick_us} us ticks ({tick_hz:.6g} Hz). Build the "
                         f"model at a tick dividing {frame_us} us (--dt-us, or export the FMU "
                         f"at that dt), or use --frame-rate {tick_hz:.6g}.")
    return rate, frame_us, frame_us // tick_us


def ardupilot_lockstep(stepper: Stepper, *, mappings: Sequence[ArduPilotMapping] | None = None,
                       host: str = "127.0.0.1", port: int = 9002,
                       endpoints: Sequence[UdpEndpoint] | None = None,
                       frame_rate: float | None = None,
                       options: ArduPilotOptions = ArduPilotOptions(),
                       lockstep: LockstepOptions = LockstepOptions(),
                       reporter: Reporter | None = None,
                       observers: Sequence[Observer] = ()) -> Lockstep:
    """A Lockstep serving one ArduPilot per craft: craft i on UDP `port + 10 i`, or on
    `endpoints[i]`; `port=0` gives each a free port (see `.links[i].transport.port`).

    The frame is 1/frame_rate (default: the model tick); the model steps frame/tick times per
    frame. The sim clock starts at 0 unless `lockstep.start_us` says otherwise, so the answer
    to frame k carries timestamp (k + 1) / frame_rate. A `RateFollower` stepper (follow.py)
    follows ArduPilot's own frame_rate instead (one craft, no frame_rate)."""
    report = reporter or default_reporter
    maps = list(mappings) if mappings is not None else infer_ardupilot_mappings(stepper.signals)
    follower = stepper if isinstance(stepper, RateFollower) else None   # follow.py
    if follower is not None and (frame_rate is not None or len(maps) != 1):
        raise ValueError("ardupilot_lockstep: a RateFollower follows one ArduPilot's frame "
                         "rate: pass no frame_rate and one craft (several: a pinned rate)")
    rate, _, k = ((follower.rate, follower.dt_us, 1) if follower is not None else
                  frame_plan(stepper.dt_us, frame_rate))
    tick_us = stepper.dt_us
    stepper.select([n for m in maps for n in m.read_names()])
    framed: Any = _Substeps(stepper, k) if k > 1 else stepper
    if endpoints is None:
        endpoints = endpoints_at(host, port, len(maps))
    if len(endpoints) != len(maps):
        raise ValueError(f"ardupilot_lockstep: {len(maps)} crafts but {len(endpoints)} "
                         "endpoints; pass one per craft")
    links = ardupilot_links(maps, endpoints, frame_rate=rate, tick_us=tick_us, options=options,
                            reporter=report, follower=follower)
    if lockstep.start_us is None:
        lockstep = replace(lockstep, start_us=0)
    ls = Lockstep(framed, links, options=lockstep, reporter=report, observers=observers)
    if follower is not None:
        keep_lockstep_in_time(ls, follower)
    return ls


def ardupilot_links(mappings: Sequence[ArduPilotMapping], endpoints: Sequence[UdpEndpoint], *,
                    frame_rate: int, tick_us: int,
                    options: ArduPilotOptions = ArduPilotOptions(),
                    reporter: Reporter | None = None,
                    follower: RateFollower | None = None) -> list[ArduPilotLink]:
    """One ArduPilot link per craft: instance i on `endpoints[i]`, frames of 1/frame_rate s,
    each a whole number of model ticks of `tick_us` (`follower`: the frame rate follows
    ArduPilot's, follow.py)."""
    report = reporter or default_reporter
    frame_us = follower.dt_us if follower is not None else 1_000_000 // frame_rate
    return [ArduPilotLink(ep, _codec_factory(m, options), frame_rate=frame_rate,
                          frame_us=frame_us, tick_us=tick_us, index=i, options=options,
                          reporter=report, follower=follower)
            for i, (m, ep) in enumerate(zip(mappings, endpoints))]


def endpoints_at(host: str, port: int, count: int) -> list[UdpEndpoint]:
    """`count` UDP endpoints on port, port + 10, ... (port 0: free ports); all or none."""
    out: list[UdpEndpoint] = []
    try:
        for i in range(count):
            out.append(UdpEndpoint(host, ARDUPILOT.port(i, port)))
    except OSError:
        for e in out:
            e.close()
        raise
    return out


def _codec_factory(mapping: ArduPilotMapping, options: ArduPilotOptions):
    return lambda: ArduPilotCodec(mapping, options=options)


def _fleet_links(mappings: Sequence[ArduPilotMapping], transports: Sequence[UdpEndpoint], *,
                 frame_us: int, tick_us: int, seed: int = 0,
                 options: ArduPilotOptions = ArduPilotOptions(),
                 reporter: Reporter | None = None,
                 craft_indices: Sequence[int] | None = None) -> list[ArduPilotLink]:
    """A fleet's ArduPilot links: frames of `frame_us` (whole Hz, frame_plan's), each
    `frame_us / tick_us` model ticks (the seed and the craft indices are PX4's synthesised
    noise: ArduPilot simulates its own sensors)."""
    return ardupilot_links(mappings, transports, frame_rate=1_000_000 // frame_us,
                           tick_us=tick_us, options=options, reporter=reporter)


def _frame_ticks(tick_us: int, *, frame_rate: float | None = None, shared: bool = False) -> int:
    return frame_plan(tick_us, frame_rate)[2]


def _describe(links: Sequence[ArduPilotLink], host: str) -> tuple[list[str], list[str]]:
    a = links[0]
    if a.follower is not None:
        frames = ("frames: following ArduPilot's frame_rate (its SIM_RATE_HZ, 1200 Hz by "
                  "default): the model's tick is compiled at 1 / that rate (--frame-rate or "
                  "--dt-us pins it)")
    else:
        frames = (f"frames: {a.frame_rate} Hz ({a.frame_us} us = {a.frame_us // a.tick_us} model "
                  f"tick(s) of {a.tick_us} us); set ArduPilot's SIM_RATE_HZ to {a.frame_rate}")
    where = ", ".join(f"UDP {link.transport.address}" for link in links)
    return [frames], [f"waiting for ArduPilot on {where} (--model JSON:{host}; Ctrl-C stops)"]


#: ArduPilot SITL through its JSON physics backend: UDP 9002 + 10 i, frames of 1 / its
#: frame_rate, commands as PWM pulses its channel table reads
ARDUPILOT = Autopilot(
    name="ardupilot", title="ArduPilot", codec=ArduPilotCodec, link=ArduPilotLink,
    transport=UdpEndpoint,
    assembly=Assembly(lockstep=ardupilot_lockstep, mappings=infer_ardupilot_mappings,
                      links=_fleet_links, frame_ticks=_frame_ticks, first_tick_at_zero=True,
                      follower=following_stepper),
    defaults=Defaults(port=DEFAULT_PORT, port_step=INSTANCE_PORT_STEP, tick_us=DEFAULT_TICK_US,
                      options=ArduPilotOptions, fmu_at_own_step=True),
    maps=MapRules(reads_pwm=True, needs=("position", "velocity")),
    describe=_describe)
