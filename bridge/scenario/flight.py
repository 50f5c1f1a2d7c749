"""One scenario flight: the model, one autopilot (started by B's launcher, or already running),
the ground station flying the mission, the events on the timeline, the truth recorded and
judged. `manta sitl MODEL --scenario s.toml` and the pytest plugin (`manta.testing`) both fly
through `Flight`.

    flight = Flight(scenario, FlightOptions(instance=20, launch=launch)).start()
    result = flight.wait()          # landed and disarmed, the timeout, or the autopilot gone
    flight.close()                  # always (a context manager does it)
    result.passed, result.checks, result.junit, flight.truth("quad.position")

Threads: the Lockstep serves in one, the ground station runs in another; `close()` stops both,
closes the ports and stops what the launcher started, whatever happened.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..autopilots import named
from ..core.report import Reporter
from ..core.scheduler import Lockstep, LockstepOptions, close as close_lockstep
from ..maps import convert
from ..maps.mapping import resolve_model
from ..observers.log import FlightLog, StatusLine
from .criteria import Check, TruthRecorder, judge
from .faults import ARDUPILOT_READ, SENSOR_KINDS, SensorFaults, ardupilot_parameters
from .junit import write_junit
from .mission import FIXED_WING, GroundStation
from .physics import Physics, calm_turbulence, prepare_wind, promoted_names
from .spec import Event, Scenario

PX4_GCS_PORT = 18570          # PX4 instance i answers a ground station on UDP 18570 + i
PX4_API_PORT = 14580          # and on its offboard (MAVSDK) link, UDP 14580 + i
ARDUPILOT_GCS_PORT = 5760     # ArduPilot instance i: SERIAL0, TCP 5760 + 10 i (it waits for it)
SETTLE_S = 1.0                # s of sim time flown on after the disarm (the truth at rest)


@dataclass(frozen=True)
class FlightOptions:
    """How a scenario flies here (the scenario says what flies).

    instance: the autopilot's instance number (PX4 `-i`, ArduPilot `-I`): its simulator port
    (PX4 4560 + i, ArduPilot 9002 + 10 i) and ground-station link (PX4 UDP 18570 + i,
    ArduPilot SERIAL0 TCP 5760 + 10 i; with a launcher, the link it names) unless `port` /
    `gcs` say otherwise.
    launch: a `bridge.launch.Launch` (or anything with start(), wait_ready(timeout_s) and
    stop()) started once the simulator port listens and stopped by `close()`; None: the
    autopilot is started by hand.
    mission: fly the scenario's mission (False: a test drives the vehicle itself).
    dispersion: initial states and promoted parameters by name (one run of a campaign's
    dispersions), set at the session's start.
    record: signals recorded beside the truth (`flight.truth(name)`).
    """

    instance: int = 0
    port: int | None = None
    gcs: str | None = None
    host: str = "127.0.0.1"
    launch: Any = None
    mission: bool = True
    log: str | Path = "out/scenario"
    plot: bool = True
    rrd: str | None = None
    quiet: bool = True
    backend: str = "c"
    record: tuple[str, ...] = ()
    dispersion: Mapping[str, Any] | None = None
    ready_timeout_s: float = 180.0
    heartbeat_hz: float = 20.0
    record_rate: float = 50.0
    reporter: Reporter | None = None


@dataclass
class FlightResult:
    """The verdict and what was written."""

    name: str
    checks: list[Check]
    reason: str
    sim_s: float
    wall_s: float
    junit: Path | None = None
    csv: Path | None = None
    plot: Path | None = None
    rrd: str | None = None
    messages: list[tuple[float, str]] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def summary(self) -> str:
        head = f"scenario {self.name!r}: {'PASSED' if self.passed else 'FAILED'} " \
               f"({self.sim_s:.1f} s of sim time in {self.wall_s:.1f} s; {self.reason})"
        return "\n".join([head, *("  " + c.line() for c in self.checks)])


class Flight:
    """A scenario flown once (see the module docstring)."""

    def __init__(self, scenario: Scenario, options: FlightOptions = FlightOptions()) -> None:
        self.scenario, self.options = scenario, options
        self.autopilot = named(scenario.autopilot)
        self.stop = threading.Event()
        self.errors: list[BaseException] = []
        self.reason = "not started"
        self.result: FlightResult | None = None
        self._threads: list[threading.Thread] = []
        self._extra: list[Event] = []
        self._wall0 = time.monotonic()
        self.gcs: GroundStation | None = None
        self.lockstep: Lockstep | None = None
        self._started_launch = False

    # -- building ------------------------------------------------------------------------------
    def build(self) -> "Flight":
        """Load the model, plan the events and bind the simulator port; every error (a model,
        a map, a motor that drives nothing) before any process starts."""
        s, o = self.scenario, self.options
        if Path(s.model).suffix == ".fmu":
            raise ValueError(f"{s.source}: model: {s.model} is an FMU; a scenario flies a "
                             "MODEL.py (its events change the Sim's live parameters: a motor's "
                             "thrust, the wind), which an FMU's fixed physics cannot take")
        from manta.model_file import load_world     # manta's one model loader
        # a model:// URI stays a string (a Path would fold its '//')
        self.world = load_world(s.model if str(s.model).startswith("model://") else Path(s.model))
        craft = s.craft or _only_craft(self.world, s)
        self.craft = craft
        prepare_wind(s, self.world)             # a live FlowField where the events blow
        params = promoted_names(s, self.world, craft)
        params += [k for k in (o.dispersion or {}) if k not in self.world.initial_state()
                   and k not in params]
        self.home = convert.Home(*s.home) if s.home else convert.Home()
        stepper = self._stepper(params)
        stepper, overrides = resolve_model(stepper, map_path=s.map, home=self.home,
                                           autopilot=self.autopilot)
        self.stepper = stepper
        self.recorder = TruthRecorder([], rate=o.record_rate)
        self.sensor_faults = SensorFaults(s.events, self.mission_time, seed=s.seed)
        observers: list[Any] = [FlightLog(o.log, plot=o.plot, report=o.reporter)]
        if not o.quiet:
            observers.append(StatusLine())
        if o.rrd:
            from ..observers.rerun import RerunFlight
            observers.append(RerunFlight(o.rrd, world=self.world))
        observers += [self.recorder, _Timeline(self)]
        self.lockstep = self._lockstep(stepper, overrides, observers)
        link = self.lockstep.links[0]
        self.mapping = link.mapping
        truth = dict(self.mapping.truth or {})
        if not truth:
            raise ValueError(f"{s.source}: craft {craft!r} has no rigid state mapped (position, "
                             "velocity, attitude): the criteria are judged on it")
        self.truth_names = truth
        felt = [n for n in (f"{craft}.wind.velocity",) if n in stepper.signals]
        self.recorder.names = list(dict.fromkeys([*truth.values(), *felt, *o.record]))
        self.recorder.samples = {n: [] for n in self.recorder.names}
        stepper.select([*self.mapping.read_names(), *self.recorder.names])
        self.physics = Physics(s.events, world=self.world, craft=craft,
                               motors=_motors(link, self.autopilot.name))
        return self

    def _stepper(self, params: list[str]):
        s, o = self.scenario, self.options
        if self.autopilot.name == "ardupilot":
            from ..ardupilot.follow import RateFollower
            return RateFollower(self.world, seed=s.seed, backend=o.backend, parameters=params)
        from ..steppers.sim import SimStepper
        return SimStepper.from_world(self.world, dt_us=self.autopilot.defaults.tick_us,
                                     seed=s.seed, backend=o.backend, parameters=params)

    def _lockstep(self, stepper, overrides, observers) -> Lockstep:
        s, o = self.scenario, self.options
        lock = LockstepOptions(speed=None if s.speed == "max" else float(s.speed))
        port = o.port if o.port is not None else self.autopilot.port(o.instance, None)
        if self.autopilot.name == "px4":
            from ..maps.mapping import infer_mappings
            from ..px4.assemble import servers
            from ..px4.codec import Px4Options
            from ..px4.link import Px4Link
            from .faults import FaultyPx4Codec
            maps = infer_mappings(stepper.signals, [self.craft], overrides=overrides)
            mapping, faults, dt = maps[0], self.sensor_faults, stepper.dt_us
            px4 = Px4Options(home=self.home)
            link = Px4Link(servers(o.host, port, 1)[0],
                           lambda: FaultyPx4Codec(mapping, dt_us=dt, seed=s.seed,
                                                  options=px4, faults=faults),
                           index=o.instance, reporter=o.reporter)
            stepper.select(mapping.read_names())
            return Lockstep(stepper, [link], options=lock, reporter=o.reporter,
                            observers=observers)
        from ..ardupilot.assemble import ardupilot_lockstep
        from ..ardupilot.channels import infer_ardupilot_mappings
        amaps = infer_ardupilot_mappings(stepper.signals, overrides, crafts=[self.craft])
        return ardupilot_lockstep(stepper, mappings=amaps, host=o.host, port=port,
                                  lockstep=lock, reporter=o.reporter, observers=observers)

    # -- the clock ----------------------------------------------------------------------------
    @property
    def now(self) -> float:
        """Sim time, s (the last tick stepped)."""
        return self.recorder.now_s

    def mission_time(self) -> float:
        """Seconds since the mission started (the autopilot armed); -inf before."""
        armed = self.gcs.watch.armed_at if self.gcs is not None else None
        return -math.inf if armed is None else self.now - armed

    @property
    def events(self) -> list[Event]:
        return [*self.scenario.events, *self._extra]

    # -- flying --------------------------------------------------------------------------------
    def start(self) -> "Flight":
        """Build (if not yet), serve the lockstep, start the autopilot (launcher) and the
        ground station."""
        if self.lockstep is None:
            self.build()
        assert self.lockstep is not None
        self._wall0 = time.monotonic()
        self._thread(self._serve, "lockstep")
        launch = self.options.launch
        if launch is not None:
            launch.start()
            self._started_launch = True
        self.gcs = GroundStation(self._gcs_url(), autopilot=self.autopilot.name,
                                 heartbeat_hz=self.options.heartbeat_hz, clock=lambda: self.now,
                                 log=self._log)
        self._thread(self._fly, "ground station")
        return self

    def _gcs_url(self) -> str:
        o = self.options
        if o.gcs:
            return o.gcs
        launch = o.launch
        if self.autopilot.name == "px4":
            # the launcher holds PX4's ground-station port; its offboard link (local UDP
            # 14580 + i) answers whoever speaks to it, as the ground-station port does (its
            # remote port is 14540 + i only up to instance 9: 14549 for all above)
            port = PX4_API_PORT if launch is not None else PX4_GCS_PORT
            return f"udpout:{o.host}:{port + o.instance}"
        for inst in getattr(launch, "instances", ()) or ():
            if getattr(inst, "mavlink", None):
                return inst.mavlink
        return f"tcp:{o.host}:{ARDUPILOT_GCS_PORT + 10 * o.instance}"

    def _thread(self, target: Callable[[], None], name: str) -> None:
        def run() -> None:
            try:
                target()
            except BaseException as e:          # kept for wait(): a test sees it
                self.errors.append(e)
                self.reason = f"{name} failed: {type(e).__name__}: {e}"
                self.stop.set()
                if self.lockstep is not None:
                    self.lockstep.stop.set()
        t = threading.Thread(target=run, name=f"scenario {name}", daemon=True)
        t.start()
        self._threads.append(t)

    def _serve(self) -> None:
        assert self.lockstep is not None
        summaries = self.lockstep.serve(1, connect_timeout_s=self.options.ready_timeout_s)
        if not summaries and not self.errors:
            self.reason = (f"no autopilot connected to the simulator port within "
                           f"{self.options.ready_timeout_s:g} s")
        elif summaries and self.reason in ("not started", "flying"):
            self.reason = summaries[-1].reason
        self.stop.set()

    def _fly(self) -> None:
        gcs, s, o = self.gcs, self.scenario, self.options
        assert gcs is not None
        self.reason = "flying"
        launch = o.launch
        if launch is not None and hasattr(launch, "wait_ready"):
            launch.wait_ready(timeout_s=o.ready_timeout_s)
        gcs.wait_heartbeat(o.ready_timeout_s, self.stop)
        if not o.mission or self.stop.is_set():
            self._watch()
            return
        home = gcs.wait_home(o.ready_timeout_s, self.stop)
        if s.mission:
            gcs.upload(s.mission, home[:2])
        boot = self.now
        while self.now - boot < s.arm_after and not self.stop.is_set():
            gcs.recv(0.1)
        next_try = 0.0
        while gcs.watch.armed_at is None or (self.autopilot.name == "ardupilot"
                                             and not _started(gcs)):
            if self.stop.is_set():
                return
            if time.monotonic() > next_try:
                next_try = time.monotonic() + 2.0
                gcs.start()
            gcs.recv(0.1)
        self._watch()

    def _watch(self) -> None:
        """Receive until done; ArduPilot's sensor events are its SIM_ parameters, set here."""
        gcs = self.gcs
        assert gcs is not None
        ap = self.autopilot.name == "ardupilot"
        sensor = [e for e in self.events if e.kind in SENSOR_KINDS] if ap else []
        defaults = gcs.read_parameters(ARDUPILOT_READ) if sensor else {}
        if gcs.watch.home:
            defaults["_lat"] = gcs.watch.home[0]
        on: set[int] = set()
        while not self.stop.is_set():
            gcs.recv(0.1)
            if ap:
                sensor = [e for e in self.events if e.kind in SENSOR_KINDS]
                t = self.mission_time()
                for i, e in enumerate(sensor):
                    live = (e.at == 0 or t >= e.at) and (e.until is None or t < e.until)
                    if live != (i in on):
                        gcs.set_parameters(ardupilot_parameters(e, start=live,
                                                                defaults=defaults))
                        (on.add if live else on.discard)(i)

    def apply(self, event: Event | Mapping[str, Any]) -> Event:
        """Add an event to the timeline (an Event, or its table as a scenario writes it:
        `{"kind": "motor", "motor": 2, "fraction": 0.0}`). Its `at` counts from the mission
        start as in a scenario; left out (0), from now on. Physical and PX4 sensor events are
        taken from the next tick on, ArduPilot's sensor events within 0.1 s of wall time."""
        if self.gcs is None:
            raise RuntimeError("Flight.apply: start the flight first")
        if isinstance(event, Mapping):
            from .parse import event_from_dict
            event = event_from_dict(event, timeout=self.scenario.timeout,
                                    autopilot=self.autopilot.name, source="Flight.apply")
        t = max(0.0, self.mission_time())
        ev = replace(event, at=max(event.at, t) if event.at else t, where=event.where or
                     "Flight.apply")
        self._extra.append(ev)
        if ev.kind in SENSOR_KINDS:
            self.sensor_faults.events.append(ev)
        else:
            names = self.physics.names(ev)      # a motor that drives nothing: raised here
            live = _sim(self.stepper).parameters
            missing = [n for n in names if n not in live]
            if missing:
                raise ValueError(f"Flight.apply: {missing} are not live parameters of this "
                                 "flight's Sim; name them in the scenario (a parameters event, "
                                 "at any time) so that they are promoted when it is built")
            self.physics.events.append(ev)
        return ev

    def wait(self, timeout_s: float | None = None) -> FlightResult:
        """Until the flight ends (landed and disarmed, the timeout, the autopilot gone, or a
        failure); then judged, the JUnit XML written. A thread that failed is the verdict's
        first check ("flight"), with its error as the reason."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not self.stop.wait(0.1):
            if deadline is not None and time.monotonic() > deadline:
                self.reason = f"wall-clock limit of {timeout_s:g} s"
                break
        return self.finish()

    def finish(self) -> FlightResult:
        """Stop, join, judge and write the report (idempotent)."""
        if self.result is not None:
            return self.result
        self.stop.set()
        if self.lockstep is not None:
            self.lockstep.stop.set()
        for t in self._threads:
            t.join(timeout=10.0)
        self.result = self._judge()
        return self.result

    def _judge(self) -> FlightResult:
        s, o, w = self.scenario, self.options, self.gcs.watch if self.gcs else None
        r = self.recorder
        names = self.truth_names
        times = np.asarray(r.times)
        empty = np.zeros((0, 3))
        position = r.truth(names["position"]) if len(times) else empty
        velocity = r.truth(names["velocity"]) if len(times) else empty
        attitude = r.truth(names["attitude"]) if len(times) else np.zeros((0, 4))
        checks = judge(s.criteria, s.mission, times=times, position=position,
                       velocity=velocity, attitude=attitude,
                       armed_at=w.armed_at if w else None,
                       disarmed_at=w.disarmed_at if w else None,
                       landing_from=self._landing_from(), end_reason=self.reason,
                       vertical_landing=not (w and w.vehicle_type in FIXED_WING))
        if self.errors:
            checks.insert(0, Check("flight", False, None, None, "", self.reason))
        log = next((obs for obs in self.lockstep.observers if isinstance(obs, FlightLog)), None) \
            if self.lockstep else None
        csv = log.paths[-1] if log and log.paths else None
        png = csv.with_suffix(".png") if csv and csv.with_suffix(".png").exists() else None
        wall = time.monotonic() - self._wall0
        result = FlightResult(s.name, checks, self.reason, self.now, wall, csv=csv, plot=png,
                              rrd=o.rrd, messages=list(w.messages) if w else [])
        result.junit = write_junit(Path(o.log) / f"{_slug(s.name)}.junit.xml", suite=s.name,
                                   checks=checks, wall_s=wall, sim_s=self.now,
                                   output="\n".join(f"[{t:8.2f} s] {m}"
                                                    for t, m in result.messages))
        return result

    def _landing_from(self) -> float | None:
        """When the landing began: its mission item (or the land_start before it) current."""
        w = self.gcs.watch if self.gcs else None
        kinds = [m.kind for m in self.scenario.mission]
        if w is None or not any(k in ("land", "rtl") for k in kinds):
            return None
        first = next(i for i, k in enumerate(kinds) if k in ("land_start", "land", "rtl"))
        seq = first + w.offset
        return next((t for t, cur in w.current if cur >= seq), None)

    def close(self) -> None:
        """Stop everything this flight started (also after a failure); idempotent."""
        self.stop.set()
        if self.lockstep is not None:
            self.lockstep.stop.set()
        for t in self._threads:
            t.join(timeout=10.0)
        if self.gcs is not None:
            self.gcs.close()
        if self.lockstep is not None:
            close_lockstep(self.lockstep)
        if self._started_launch and self.options.launch is not None:
            self.options.launch.stop()
            self._started_launch = False

    def __enter__(self) -> "Flight":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- what a test reads ----------------------------------------------------------------------
    @property
    def vehicle(self) -> Any:
        """The ground station's pymavlink connection (`flight.vehicle.mav.command_long_send`,
        `recv_match`); messages it takes are folded into `flight.watch` too."""
        if self.gcs is None:
            raise RuntimeError("Flight.vehicle: start the flight first")
        return self.gcs.mav

    @property
    def watch(self):
        return self.gcs.watch if self.gcs else None

    def truth(self, name: str) -> np.ndarray:
        """manta's truth of `name` over the flight so far, shape (K, size) at `times`."""
        return self.recorder.truth(name)

    @property
    def times(self) -> np.ndarray:
        return np.asarray(self.recorder.times)

    def _log(self, text: str) -> None:
        if not self.options.quiet:
            print(f"[scenario {self.now:8.2f} s] {text}", file=sys.stderr, flush=True)


class _Timeline:
    """The lockstep observer that applies the physical events and ends the flight."""

    def __init__(self, flight: Flight) -> None:
        self.flight = flight

    def on_session_start(self, links: Any, dt_us: int) -> None:
        f = self.flight
        sim = _sim(f.stepper)
        if f.options.dispersion:
            sim.reset(dict(f.options.dispersion))
        calm = calm_turbulence(f.world)         # turbulence waits for its event
        if calm:
            sim.set_parameters(calm)
        self._apply()

    def _apply(self) -> None:
        f = self.flight
        sim = _sim(f.stepper)
        f.physics.update(f.mission_time(), sim.set_parameters, lambda: sim.parameters,
                         now=f.now)

    def on_tick(self, n: int, time_us: int, values: Any, links: Any) -> None:
        f = self.flight
        self._apply()
        now = time_us * 1e-6
        w = f.gcs.watch if f.gcs else None
        assert f.lockstep is not None
        if now >= f.scenario.timeout:
            f.reason = f"timeout: {f.scenario.timeout:g} s of sim time"
            f.lockstep.stop.set()
        elif w is not None and w.done and now - (w.disarmed_at or now) >= SETTLE_S:
            f.reason = "landed and disarmed"
            f.lockstep.stop.set()

    def on_session_end(self, summary: Any) -> None:
        pass


def _sim(stepper: Any) -> Any:
    """The manta Sim under a stepper (a SimStepper's, a RateFollower's present one)."""
    inner = getattr(stepper, "inner", None)
    return (inner if inner is not None else stepper).sim


def _started(gcs: GroundStation) -> bool:
    """ArduCopter's mission has started: armed and in AUTO (ArduPlane: armed)."""
    from .mission import COPTER_AUTO, FIXED_WING
    w = gcs.watch
    return w.armed and (w.vehicle_type in FIXED_WING or w.mode == COPTER_AUTO)


def _only_craft(world: Any, s: Scenario) -> str:
    names = [c.name for c in world.crafts]
    if len(names) != 1:
        raise ValueError(f"{s.source}: craft: the model has crafts {names}; name the one the "
                         "scenario flies (craft = \"...\")")
    return names[0]


def _motors(link: Any, autopilot: str) -> dict[int, str]:
    """Motor k (1-based, the autopilot's numbering) -> the input its channel drives."""
    if autopilot == "ardupilot":
        return {c.index + 1: c.name for c in link.codec.mapping.channels}
    return {a.index + 1: a.name for a in link.mapping.actuators}


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name).strip("_") or \
        "scenario"


def fly(scenario: Scenario, options: FlightOptions = FlightOptions(), *,
        wall_timeout_s: float | None = None) -> FlightResult:
    """Fly a scenario to its end and judge it (closing everything whatever happens)."""
    flight = Flight(scenario, options)
    try:
        flight.start()
        return flight.wait(wall_timeout_s)
    finally:
        flight.close()


def make_launch(autopilot: str, binary: str | Path, *, instance: int,
                airframe: str | None = None, defaults: Any = (), host: str = "127.0.0.1",
                work: str | Path = "out/scenario/autopilots", speed: str = "max",
                speedup: float | None = None,
                home: tuple[float, float, float] | None = None) -> Any:
    """B's launcher (bridge.launch) for one autopilot instance: PX4 from its build folder
    (`airframe`, default none_iris), ArduPilot from its binary (`defaults`: .parm files; its
    --speedup `speedup`, default the launcher's for `speed`; `home` its -l); checked (a
    missing binary, a port in use) before anything starts."""
    import importlib
    try:
        launcher = importlib.import_module("bridge.launch")
    except ImportError as e:
        raise ValueError(f"starting {autopilot} needs the launcher (bridge.launch): {e}") \
            from None
    if isinstance(defaults, str):
        defaults = tuple(d for d in defaults.split(",") if d)
    if autopilot == "px4":
        specs = launcher.px4_specs(str(binary), airframe=airframe or "none_iris",
                                   instances=(instance,), host=host)
    else:
        if speedup is None:
            from ..launch.command import AP_MAX_SPEEDUP
            speedup = AP_MAX_SPEEDUP if speed == "max" else float(speed)
        specs = launcher.ardupilot_specs(
            str(binary), instances=(instance,), defaults=tuple(defaults or ()),
            speedup=speedup, host=host,
            home=None if home is None else ",".join(f"{v:.9g}" for v in home))
    # the launcher's own link (PX4: its ground-station port) beats 20 Hz: PX4 answers it, and
    # its readiness is judged there; the scenario's ground station uses the other link
    launch = launcher.Launch(specs, work=Path(work), heartbeat=True)
    launch.check()
    return launch


def open_flight(scenario: Scenario | str | Path | Mapping[str, Any] | None = None, *,
                model: str | None = None, **options: Any) -> Flight:
    """The pytest plugin's entry (`manta.flights: flight`): a Flight built (not started) from
    a Scenario, a scenario file, a dict of its keys, or just a `model` (no mission)."""
    from .parse import load_scenario, scenario_from_dict
    if isinstance(scenario, (str, Path)):
        sc = load_scenario(scenario)
    elif isinstance(scenario, Mapping):
        sc = scenario_from_dict({**({"model": model} if model else {}), **scenario})
    elif scenario is None:
        if model is None:
            raise TypeError("open_flight: pass a scenario or a model")
        sc = Scenario(model=model)
    else:
        sc = scenario
    if model is not None and not isinstance(scenario, Mapping):
        sc = replace(sc, model=model)
    for key in ("autopilot", "speed", "timeout", "seed", "arm_after", "home", "map",
                "airframe"):
        if options.get(key) is not None:
            sc = replace(sc, **{key: options.pop(key)})
        options.pop(key, None)
    binary = options.pop(sc.autopilot, None)     # px4=BUILD / ardupilot=PATH: launch it
    options.pop("px4", None)
    options.pop("ardupilot", None)
    if binary is not None and options.get("launch") is None:
        options["launch"] = make_launch(sc.autopilot, binary,
                                        instance=options.get("instance", 0),
                                        airframe=sc.airframe, defaults=sc.defaults,
                                        work=Path(options.get("log", "out/scenario"))
                                        / "autopilots", speed=sc.speed, home=sc.home)
    return Flight(sc, FlightOptions(**options))
