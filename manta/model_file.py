"""The one loader of a user's MODEL.py, and the contract it reads (docs/models.md).

A MODEL.py defines `build() -> World` and, to say how it runs, optionally:

- `inputs`: a dict of input name -> value, applied from t = 0 (open loop); or
- `controller(t, outputs, state) -> dict | None`: called before every step (closed loop);
  in a campaign `outputs` and `state` hold arrays with one row per run (write it with numpy
  and `[..., i]` indexing and the same function serves `manta run` and `manta campaign`).
  A campaign calls it once per step for a whole chunk, with read-only mappings that copy a
  slot when it is read, and writes its commands into the batch's inputs, checked in full only
  when their names or shapes change (`manta.campaign.ArrayControl`; docs/models.md);
- `dispersions`: a dict name -> `manta.campaign.normal(...)` etc., or a function returning one;
- `metrics`: a dict name -> `f(traj)`, or one function `f(traj) -> dict`;
- `record`: the state/output/input names the metrics read (a campaign keeps only those, so
  its chunks stay large; default everything).

An SDFormat vehicle (`.sdf`, `.sdf.jinja`, a model folder with model.config, `model://name`)
is a model too: its world is `manta.load_sdf(path)`, with no inputs, dispersions or metrics
(`SdfFile`; `manta run iris.sdf` flies it open loop, motors off).

`manta run`, `manta campaign`, `manta sitl`, `python -m fmu.demo` and the Python API
(`manta.load_model(path)`) all read it here, with one error for each way a file can be wrong:
`ModelWithoutBuild`, `BuildNotAWorld`, `WorldNotValid`, `ModelFileRaised` (all
`ModelFileError`), each naming the file and, where there is one, the line.
"""
from __future__ import annotations

import hashlib
import importlib.util
import sys
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    from .stepping.batch import BatchSim
    from .stepping.sim import Sim
    from .world import World


class ModelFileError(ValueError):
    """A MODEL.py that cannot be used as it is; the message names the file, line and fix.
    (A ValueError, so callers that catch bad arguments catch a bad model file too.)"""


class ModelWithoutBuild(ModelFileError, AttributeError):
    """The file defines no callable `build`."""


class BuildNotAWorld(ModelFileError, TypeError):
    """`build()` returned something other than a `manta.World`."""


class ModelFileRaised(ModelFileError, RuntimeError):
    """Importing the file, or calling its `build()`, raised (the cause is chained)."""


class WorldNotValid(ModelFileError):
    """`build()` returned a World that cannot run (no craft, two parts of one name, ...): the
    problems `World.finalize` found, with the file and the line of `def build`."""


class ModelContractError(ModelFileError):
    """`inputs`, `controller`, `dispersions` or `metrics` do not follow the contract."""


def file_digest(path: str | Path) -> str:
    """sha256 of the file's bytes: what identifies a model across edits and processes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class ModelFile:
    """A MODEL.py by path and content. Picklable: a Dask worker imports the same file (its
    folder goes on sys.path for the model's own imports) and refuses a file whose content
    differs from the one the client hashed, so an edited model is never silently reused."""

    path: str
    digest: str = field(default="", compare=True)

    def __post_init__(self) -> None:
        p = Path(self.path).resolve()
        object.__setattr__(self, "path", str(p))
        if not self.digest:
            if not p.is_file():
                raise FileNotFoundError(f"model file {str(p)!r} does not exist")
            object.__setattr__(self, "digest", file_digest(p))

    @property
    def key(self) -> str:
        """What caches (compiled sims on workers) are keyed by: the content, not the path."""
        return f"file:{self.digest}"

    def module(self) -> ModuleType:
        """The imported file, once per process and content."""
        name = "manta_model_" + self.digest[:16]
        mod = sys.modules.get(name)
        if mod is not None:
            return mod
        p = Path(self.path)
        if not p.is_file():
            raise FileNotFoundError(f"model file {self.path!r} does not exist (on a "
                                    f"cluster, every worker must see it at that path)")
        if file_digest(p) != self.digest:
            raise ModelFileError(f"{self.path} changed since it was loaded (its content "
                                 f"differs from the one this run started with); start again")
        return _import(p, name)

    def build_function(self) -> Callable[..., Any]:
        build = getattr(self.module(), "build", None)
        if not callable(build):
            raise ModelWithoutBuild(f"{self.path} must define build() -> World"
                                    f"{_near_miss(self.module())}")
        return build

    def world(self, **kwargs: Any) -> "World":
        """`build(**kwargs)`, checked to be a World."""
        from .world import World
        build = self.build_function()
        try:
            world = build(**kwargs)
        except Exception as e:  # noqa: BLE001 - any failure inside the user's build()
            raise _raised(self.path, e, "calling build()") from e
        line = getattr(getattr(build, "__code__", None), "co_firstlineno", "?")
        if not isinstance(world, World):
            raise BuildNotAWorld(f"{self.path}:{line}: build() must return a manta.World,"
                                 f" got {type(world).__name__}; end build() with `return world`")
        try:
            world.finalize()  # idempotent: compile() finalizes again, finding nothing new
        except ValueError as e:
            raise WorldNotValid(f"{self.path}:{line}: the world build() returns cannot run: "
                                f"{_problems(e)}") from e
        return world

    def __call__(self) -> "World":
        """The world (what a campaign calls as its `build`)."""
        return self.world()

    def attribute(self, name: str, default: Any = None) -> Any:
        return getattr(self.module(), name, default)


def _import(p: Path, name: str) -> ModuleType:
    if str(p.parent) not in sys.path:
        sys.path.insert(0, str(p.parent))  # the model's own imports, kept for its later calls
    spec = importlib.util.spec_from_file_location(name, p)
    if spec is None or spec.loader is None:
        raise ModelFileError(f"{p}: not a Python file (pass a MODEL.py)")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # before executing it: dataclasses in the file look it up
    try:
        spec.loader.exec_module(mod)
    except Exception as e:  # noqa: BLE001 - any failure of the user's file
        del sys.modules[name]
        raise _raised(str(p), e, "importing it") from e
    return mod


def _raised(path: str, exc: BaseException, doing: str) -> ModelFileRaised:
    """The error for a model that raised: the file's deepest line in the traceback."""
    line = next((f.lineno for f in reversed(traceback.extract_tb(exc.__traceback__))
                 if Path(f.filename).resolve() == Path(path).resolve()), None)
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        line = exc.lineno
    where = f"{path}:{line}" if line is not None else path
    return ModelFileRaised(f"{where}: {type(exc).__name__}: {exc} (while {doing})")


def _problems(exc: BaseException) -> str:
    """`World.finalize`'s problems on one line: "World.finalize:\n  a\n  b" -> "a; b"."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    if len(lines) > 1 and lines[0].endswith(":"):
        lines = lines[1:]
    return "; ".join(lines)


def _near_miss(mod: ModuleType) -> str:
    """A hint naming a function that looks like the missing build()."""
    for attr, obj in vars(mod).items():
        code = getattr(obj, "__code__", None)
        if callable(obj) and code is not None and "build" in attr.lower() and attr != "build":
            return f" (it defines {attr}() at line {code.co_firstlineno}: rename it build?)"
    return ""


# -- the contract ------------------------------------------------------------------------
@dataclass(frozen=True)
class SdfFile:
    """An SDFormat vehicle by where it is (a file, a model folder or `model://name`) and the
    content of every file it reads (includes too): what a ModelFile is for a MODEL.py, so a
    campaign's workers build the same vehicle and refuse an edited one. `dt` (s) is the tick the
    IMU plugin's noise densities are converted at (`manta.load_sdf`'s dt)."""

    path: str
    digest: str = field(default="", compare=True)
    dt: float = 0.004

    def __post_init__(self) -> None:
        if not self.path.startswith("model://"):
            object.__setattr__(self, "path", str(Path(self.path).resolve()))
        if not self.digest:
            object.__setattr__(self, "digest", self._content_digest())

    def _content_digest(self) -> str:
        from .sdf import read_tree_cached
        h = hashlib.sha256()
        for f in read_tree_cached(self.path).files:
            h.update(str(f).encode() + b"\0" + Path(f).read_bytes() + b"\0")
        return h.hexdigest()

    @property
    def key(self) -> str:
        return f"sdf:{self.digest}:{self.dt!r}"

    def world(self, **kwargs: Any) -> "World":
        """`manta.load_sdf(path, dt=..., **kwargs)`; an SdfError names file:line. On a worker,
        a vehicle whose files changed since the run started is refused."""
        from .sdf import load_sdf
        if self._content_digest() != self.digest:
            raise ModelFileError(f"{self.path} changed since it was loaded (its files differ "
                                 f"from the ones this run started with); start again")
        return load_sdf(self.path, **{"dt": self.dt, **kwargs})

    def __call__(self) -> "World":
        return self.world()

    def attribute(self, name: str, default: Any = None) -> Any:
        """An SDF vehicle says nothing of how it runs: every attribute is its default."""
        return default


@dataclass(frozen=True)
class ControllerInputs:
    """A MODEL.py's `controller(t, outputs, state)` as the `inputs(t, sim)` a campaign and
    `manta run` drive a Sim or BatchSim with (resolved on the worker, so it pickles)."""

    model: ModelFile

    def controller(self) -> Callable[..., Any]:
        """The file's `controller(t, outputs, state)` itself: a campaign that finds this method
        on its `inputs` runs it on the fast path (`manta.campaign.ArrayControl`)."""
        return self.model.attribute("controller")

    def __call__(self, t: float, sim: Sim | BatchSim) -> Any:
        return self.controller()(t, sim.outputs, sim.state)


@dataclass(frozen=True)
class ModelCallable:
    """A callable defined in a MODEL.py, resolved on the worker (`module.<attr>[<key>]`)."""

    model: ModelFile
    attr: str
    key: str | None = None

    def __call__(self, *args: Any) -> Any:
        obj = self.model.attribute(self.attr)
        return (obj[self.key] if self.key is not None else obj)(*args)


@dataclass(frozen=True)
class Model:
    """What a MODEL.py says: its world, how it runs, what a campaign disperses and measures.

    `inputs` is a dict (open loop), a picklable `inputs(t, sim)` (closed loop: the file's
    controller) or None; `dispersions` a dict or None; `metrics` a dict of picklable
    `f(traj)`, one such callable, or None (the campaign's default: final states).
    """

    file: ModelFile | SdfFile
    inputs: Any = None
    dispersions: Mapping[str, Any] | None = None
    metrics: Any = None
    record: tuple[str, ...] | None = None

    @property
    def path(self) -> str:
        return self.file.path

    def world(self, **kwargs: Any) -> "World":
        return self.file.world(**kwargs)

    def drive(self, sim: Sim | BatchSim) -> Any:
        """What `sim.run(..., inputs=)` takes for this model: a dict, `f(t, outputs)` or None
        (the campaign's closed-loop rule, `manta.campaign.closed_loop`)."""
        from .campaign.loop import closed_loop
        return closed_loop(self.inputs, sim)

    def simulator(self, dt: float = 0.004, *, seed: int = 0, **sim_kwargs: Any
                  ) -> tuple[Sim, Any]:
        """The model's Sim, started, and its controller's plan (None without a controller): a
        controller that traces runs in the Sim's tick (`manta.control.traced`; run the Sim
        without inputs), one that does not from Python (`drive`); `plan.line` says which."""
        from .campaign.loop import controller_plan, in_tick
        from .stepping.sim import Sim
        world = (self.file.world(dt=dt) if isinstance(self.file, SdfFile) else self.world())
        plan = controller_plan(self.inputs, world, dt)
        sim = Sim(world, dt, seed=seed, **sim_kwargs)
        if in_tick(plan):
            from .control.traced import start
            start(sim)
        return sim, plan

    def run(self, duration: float, *, dt: float = 0.004, seed: int = 0, **sim_kwargs: Any) -> Any:
        """One run under the model's inputs or controller (in the tick where it traces): a
        Trajectory."""
        from .campaign.loop import in_tick
        progress = sim_kwargs.pop("progress", None)
        sim, plan = self.simulator(dt, seed=seed, **sim_kwargs)
        if in_tick(plan):
            from .control.traced import run_in_tick
            return run_in_tick(sim, duration, progress=progress)
        return sim.run(duration, inputs=self.drive(sim), progress=progress)

    def campaign(self, *, runs: int, duration: float, dt: float = 0.004, **kwargs: Any) -> Any:
        """`manta.campaign.monte_carlo` of this model with its dispersions, metrics, inputs."""
        from .campaign import final_state, monte_carlo
        parts = {"dispersions": self.dispersions, "inputs": self.inputs, "record": self.record,
                 "metrics": self.metrics if self.metrics is not None else final_state}
        build = (SdfFile(self.file.path, self.file.digest, dt) if isinstance(self.file, SdfFile)
                 else self.file)
        return monte_carlo(build, runs=runs, duration=duration, dt=dt, **{**parts, **kwargs})


def load_model(path: str | Path) -> Model:
    """Import MODEL.py and read its contract (see the module docstring); errors name the file.
    An SDF vehicle (`manta.sdf.is_sdf_path`) is read at once, so its errors come here."""
    from .sdf import is_sdf_path
    if is_sdf_path(path):
        sdf = SdfFile(str(path))
        sdf.world()
        return Model(sdf)
    file = ModelFile(str(path))
    mod = file.module()
    file.build_function()
    return Model(file, _inputs(file, mod), _dispersions(file, mod), _metrics(file, mod),
                 _record(file, mod))


def load_world(path: str | Path, **kwargs: Any) -> "World":
    """`build(**kwargs)` of MODEL.py, checked to be a World; an SDF model (`.sdf`,
    `.sdf.jinja`, a model folder, `model://name`) is `manta.load_sdf(path, **kwargs)`."""
    from .sdf import is_sdf_path, load_sdf
    if is_sdf_path(path):
        return load_sdf(path, **kwargs)
    return ModelFile(str(path)).world(**kwargs)


def _inputs(file: ModelFile, mod: ModuleType) -> Any:
    inputs, controller = getattr(mod, "inputs", None), getattr(mod, "controller", None)
    if inputs is not None and controller is not None:
        raise ModelContractError(f"{file.path} defines both `inputs` and `controller()`: "
                                 f"keep one (the controller can return the constant inputs too)")
    if controller is not None:
        if not callable(controller):
            raise ModelContractError(f"{file.path}: `controller` must be a function "
                                     f"controller(t, outputs, state) -> dict of inputs")
        return ControllerInputs(file)
    if callable(inputs):  # the campaign's older closed-loop form, inputs(t, sim)
        return ModelCallable(file, "inputs")
    if inputs is not None and not isinstance(inputs, Mapping):
        raise ModelContractError(f"{file.path}: `inputs` must be a dict of input name -> "
                                 f"value, got {type(inputs).__name__}")
    return dict(inputs) if inputs is not None else None


def _dispersions(file: ModelFile, mod: ModuleType) -> Mapping[str, Any] | None:
    disp = getattr(mod, "dispersions", None)
    if callable(disp):
        try:
            disp = disp()
        except Exception as e:  # noqa: BLE001 - the user's function
            raise _raised(file.path, e, "calling dispersions()") from e
    if disp is not None and not isinstance(disp, Mapping):
        raise ModelContractError(f"{file.path}: `dispersions` must be a dict (or a "
                                 f"function returning one) of name -> normal(...), uniform(...)"
                                 f", got {type(disp).__name__}")
    return disp


def _metrics(file: ModelFile, mod: ModuleType) -> Any:
    metrics = getattr(mod, "metrics", None)
    if metrics is None:
        return None
    if isinstance(metrics, Mapping):
        bad = [k for k, f in metrics.items() if not callable(f)]
        if bad:
            raise ModelContractError(f"{file.path}: metrics {bad} are not functions of "
                                     f"the trajectory (metrics = {{name: f(traj)}})")
        return {k: ModelCallable(file, "metrics", k) for k in metrics}
    if callable(metrics):
        return ModelCallable(file, "metrics")
    raise ModelContractError(f"{file.path}: `metrics` must be a dict name -> f(traj) or "
                             f"one function f(traj) -> dict, got {type(metrics).__name__}")


def _record(file: ModelFile, mod: ModuleType) -> tuple[str, ...] | None:
    record = getattr(mod, "record", None)
    if record is None:
        return None
    if isinstance(record, str) or not all(isinstance(r, str) for r in record):
        raise ModelContractError(f"{file.path}: `record` must be a list of state, output "
                                 f"or input names, got {record!r}")
    return tuple(record)
