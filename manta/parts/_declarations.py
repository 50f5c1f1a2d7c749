"""The declaration model: Parameter, State, Input, Output, Noise (WhiteNoise, RandomWalkNoise),
PartUpdate, and DeclarationHost, which turns class-level declarations into instance attributes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Self, overload

import numpy as np


class _Declaration:
    """Base of the declaration sentinels. `unit` and `description` feed layouts and the FMU."""

    def __init__(self, default: Any = None, *, unit: str = "", description: str = "") -> None:
        self.default = default
        self.unit = unit
        self.description = description
        self.name: str | None = None

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    if TYPE_CHECKING:   # for the type checker only: at run time the instance's value shadows it
        @overload
        def __get__(self, obj: None, owner: type) -> Self: ...
        @overload
        def __get__(self, obj: object, owner: type) -> Any: ...
        def __get__(self, obj: object, owner: type) -> Any:
            """A declaration read on a part is that part's value (a float, a tuple, or the
            graph symbol of a promoted parameter); read on the class, the declaration."""


class Parameter(_Declaration):
    """Frozen-at-config-time value, a constant in the traced graph unless promoted.

    `manifold` (a Manifold or 'R1'/'R3') makes the parameter promotable: a tick compiled with
    `parameters=[...]` turns it into the live graph input `<craft>.<part>.<param>`. Parts read
    promotable parameters through `Scalar.coerce` / `Vec3[F].coerce`, which accept both forms.
    """

    def __init__(self, default: Any, *, manifold: Any = None, frame: Any = None,
                 unit: str = "", description: str = "") -> None:
        super().__init__(default, unit=unit, description=description)
        if manifold is None:
            self.manifold = None
        else:
            from ..ir.manifold import Manifold, manifold_from_shortcut
            self.manifold = (manifold if isinstance(manifold, Manifold)
                             else manifold_from_shortcut(manifold, frame=frame))


class State(_Declaration):
    """Per-tick state slot `<craft>.<part>.<name>`, advanced by `PartUpdate.new_state`."""

    def __init__(self, init: Any, manifold: Any = "R1", frame: Any = None, *,
                 unit: str = "", description: str = "") -> None:
        from ..ir.manifold import (Manifold, R1Manifold, R3Manifold, SO3Manifold,
                                   manifold_from_shortcut)
        if isinstance(manifold, Manifold):
            mfd = manifold
        else:
            if manifold not in ("R1", "R3"):
                raise NotImplementedError(
                    f"State.manifold={manifold!r}: string shortcuts are only defined for 'R1' / "
                    f"'R3'. For SO(3), pass an explicit SO3Manifold(from_frame=..., to_frame=...) "
                    f"instance to capture the dual-frame parametrization.")
            if manifold == "R3" and frame is None:
                from ..ir.frames import CraftFrame
                frame = CraftFrame
            mfd = manifold_from_shortcut(manifold, frame=frame)
        if isinstance(mfd, R3Manifold):
            init = _tuple_of(init, 3, "State(manifold='R3')", "a 3-element sequence")
        elif isinstance(mfd, SO3Manifold):
            if mfd.from_frame is None or mfd.to_frame is None:
                raise ValueError(
                    f"State(SO3Manifold): from_frame and to_frame must both be specified — got "
                    f"from_frame={mfd.from_frame!r}, to_frame={mfd.to_frame!r}.")
            init = _tuple_of(init, 4, "State(SO3Manifold)", "a length-4 quaternion (w, x, y, z)")
        elif isinstance(mfd, R1Manifold):
            try:
                init = float(init)
            except (TypeError, ValueError):
                raise ValueError(f"State(manifold='R1'): init must be a number, got {init!r}")
        else:  # any other Manifold instance: init has its ambient dimension
            n = mfd.ambient_dim
            init = (_tuple_of(init, n, f"State(manifold={mfd.kind!r})", f"{n} numbers") if n > 1
                    else float(init))
        super().__init__(default=init, unit=unit, description=description)
        self.init = init
        self.manifold = mfd
        self.frame = mfd.frame if isinstance(mfd, R3Manifold) else frame


def _tuple_of(init: Any, n: int, who: str, what: str) -> tuple:
    try:
        t = tuple(float(x) for x in init)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: init must be {what}, got {init!r}") from None
    if len(t) != n:
        raise ValueError(f"{who}: init must be length-{n}, got {init!r}")
    return t


class Input(_Declaration):
    """Per-tick external value `<craft>.<part>.<name>`; persists in Sim until overridden."""

    def __init__(self, default: Any, *, unit: str = "", description: str = "") -> None:
        super().__init__(default, unit=unit, description=description)


class Output(_Declaration):
    """Per-tick value a part produces via `PartUpdate.outputs[name]`."""

    def __init__(self, *, unit: str = "", description: str = "") -> None:
        super().__init__(default=None, unit=unit, description=description)


# -- noise ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NoiseInput:
    """One stochastic graph input: `name`, per-tick `sigma` per component."""

    name: str
    size: int
    sigma: np.ndarray
    role: str
    frame: str | None = None


@dataclass(frozen=True)
class NoiseState:
    name: str
    manifold: Any
    init: np.ndarray


@dataclass
class SynthesizedNoise:
    """What one noise channel adds to the tick: inputs, states, and how they combine.

    `build(inputs, states)` takes the casadi nodes of the declared inputs and states (dicts by
    full name) and returns `(signal, next_states)`: the node the part reads as
    `self.<name>` and the next value of each synthesized state.
    """

    inputs: list[NoiseInput] = field(default_factory=list)
    states: list[NoiseState] = field(default_factory=list)
    build: Callable[[dict, dict], tuple[Any, dict]] = lambda i, s: (None, {})


class Noise(_Declaration):
    """Abstract base of noise channels. Backends key on `kind`, never on isinstance."""

    kind = ""
    contributes_state = False

    def __init__(self, signal_manifold: Any = "R3", *, frame: Any = None, sigma: float = 0.0,
                 unit: str = "", description: str = "") -> None:
        super().__init__(default=None, unit=unit, description=description)
        from ..ir.manifold import manifold_from_shortcut
        self.signal_manifold = manifold_from_shortcut(signal_manifold, frame=frame)
        self.sigma = float(sigma)

    def resolved_signal_manifold(self, *, default_frame: Any = None) -> Any:
        from ..ir.manifold import R3Manifold
        if isinstance(self.signal_manifold, R3Manifold) and self.signal_manifold.frame is None:
            return R3Manifold(frame=default_frame)
        return self.signal_manifold

    def state_manifold(self, *, default_frame: Any = None) -> Any:
        if not self.contributes_state:
            return None
        return self.resolved_signal_manifold(default_frame=default_frame)

    def is_active(self, owner: Any, name: str) -> bool:
        return float(getattr(owner, f"{name}_sigma")) > 0.0

    def driver_input_name(self, name: str) -> str:
        return name

    def initial_state_entries(self, name: str, owner: Any) -> dict[str, object]:
        """Names -> values this channel seeds in `Craft.initial_state()` (names relative to
        the part: `<name>` is the slot `<craft>.<part>.<name>`), one per state slot that
        `synthesize` adds, so every key is a slot of `tick.state`. The default: an engaged
        channel that contributes state seeds it at zero (a random walk's bias); a channel
        without state (white noise, drawn anew each tick) and an inert one seed nothing."""
        if not (self.contributes_state and self.is_active(owner, name)):
            return {}
        return {name: self._zero_value()}

    def _zero_value(self) -> Any:
        d = self.signal_manifold.ambient_dim
        return 0.0 if d == 1 else np.zeros(d)

    def synthesize(self, *, base_name: str, name: str, dt: float, default_frame: Any,
                   owner: Any) -> SynthesizedNoise:
        raise NotImplementedError(f"{type(self).__name__}.synthesize must be implemented.")

    def _sigma_vector(self, owner: Any, name: str) -> np.ndarray:
        sigma = float(getattr(owner, f"{name}_sigma"))
        return np.full(self.signal_manifold.ambient_dim, sigma)


def _frame_label(manifold: Any) -> str | None:
    frame = getattr(manifold, "frame", None)
    return frame.__name__ if frame is not None else None


class WhiteNoise(Noise):
    """Per-tick i.i.d. Gaussian; sigma is the per-tick standard deviation (signal units)."""

    kind = "white"

    def synthesize(self, *, base_name: str, name: str, dt: float, default_frame: Any,
                   owner: Any) -> SynthesizedNoise:
        full = f"{base_name}.{name}"
        mfd = self.resolved_signal_manifold(default_frame=default_frame)
        if not self.is_active(owner, name):
            return SynthesizedNoise()
        inp = NoiseInput(full, mfd.ambient_dim, self._sigma_vector(owner, name), self.kind,
                         _frame_label(mfd))
        return SynthesizedNoise(inputs=[inp], build=lambda i, s: (i[full], {}))


class RandomWalkNoise(Noise):
    """Random-walk bias: state `<name>` driven by `<name>_driver` ~ N(0, sigma^2).

    `bias_next = bias + sqrt(dt) * driver`, so the per-tick bias variance is dt * sigma^2
    (sigma is a continuous density, signal units per sqrt(s)).
    """

    kind = "random_walk"
    contributes_state = True

    def driver_input_name(self, name: str) -> str:
        return f"{name}_driver"

    def synthesize(self, *, base_name: str, name: str, dt: float, default_frame: Any,
                   owner: Any) -> SynthesizedNoise:
        if not self.is_active(owner, name):
            return SynthesizedNoise()
        mfd = self.resolved_signal_manifold(default_frame=default_frame)
        state = f"{base_name}.{name}"
        driver = f"{base_name}.{self.driver_input_name(name)}"
        root_dt = math.sqrt(dt)
        inp = NoiseInput(driver, mfd.ambient_dim, self._sigma_vector(owner, name), self.kind,
                         _frame_label(mfd))
        st = NoiseState(state, mfd, np.zeros(mfd.ambient_dim))
        return SynthesizedNoise(
            inputs=[inp], states=[st],
            build=lambda i, s: (s[state], {state: s[state] + root_dt * i[driver]}))


# -- what update() returns --------------------------------------------------------------------
class PartUpdate:
    """A part's contribution for one tick: wrench, new State values, Output values, rates.

    `effort` is a joint's generalized force on its own coordinate (N m for a revolute joint, N
    for a prismatic one): set by `JointUpdate`, None (no effort) for every other part. The
    attributes are slots, so a misspelt one (`upd.efort = ...`) is an AttributeError.
    """

    __slots__ = ("wrench", "new_state", "outputs", "rates", "effort")

    def __init__(self, wrench: Any = None, new_state: dict | None = None,
                 outputs: dict | None = None, rates: dict | None = None) -> None:
        if wrench is None:
            raise TypeError("PartUpdate: wrench is required")
        self.effort: Any = None
        self.wrench = wrench
        self.new_state = dict(new_state) if new_state else {}
        self.outputs = dict(outputs) if outputs else {}
        self.rates = dict(rates) if rates else {}


# -- the host ---------------------------------------------------------------------------------
class DeclarationHost:
    """Collects class-level declarations and applies construction overrides to an instance."""

    _decl_cache: ClassVar[dict[str, _Declaration]]   # per class, filled on first use

    @classmethod
    def _class_declarations(cls) -> dict[str, _Declaration]:
        cache = cls.__dict__.get("_decl_cache")
        if cache is None:
            cache = {}
            for klass in reversed(cls.__mro__):
                for k, v in vars(klass).items():
                    if isinstance(v, _Declaration):
                        cache[k] = v
            cls._decl_cache = cache
        return cache

    def _of(self, kind: type) -> dict[str, Any]:
        return {k: v for k, v in self._class_declarations().items()
                if isinstance(v, kind)}

    def parameter_declarations(self) -> dict[str, Parameter]:
        return self._of(Parameter)

    def state_declarations(self) -> dict[str, State]:
        return self._of(State)

    def input_declarations(self) -> dict[str, Input]:
        return self._of(Input)

    def output_declarations(self) -> dict[str, Output]:
        return self._of(Output)

    def noise_declarations(self) -> dict[str, Noise]:
        return self._of(Noise)

    def override_names(self) -> list[str]:
        names = []
        for k, v in self._class_declarations().items():
            if isinstance(v, Noise):
                names.append(f"{k}_sigma")
            elif not isinstance(v, Output):
                names.append(k)
        return sorted(names)

    def _apply_declarations(self, overrides: dict[str, Any]) -> None:
        overrides = dict(overrides)
        who = f"{type(self).__name__}({getattr(self, 'name', '?')!r})"
        for k, decl in self._class_declarations().items():
            if isinstance(decl, Noise):
                sigma = overrides.pop(f"{k}_sigma", decl.sigma)
                _check_sigma(who, k, sigma)
                setattr(self, f"{k}_sigma", float(sigma))
            elif isinstance(decl, State):
                value = overrides.pop(k, decl.init)
                setattr(self, k, _check_state_value(who, k, decl, value))
            elif isinstance(decl, (Parameter, Input)):
                setattr(self, k, _frozen(overrides.pop(k, decl.default)))
        if overrides:
            raise TypeError(
                f"{who}: unknown override(s) {sorted(overrides)}. Declared: "
                f"{self.override_names()}.")


def _frozen(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _check_sigma(who: str, name: str, sigma: Any) -> None:
    try:
        ok = float(sigma) >= 0.0 and math.isfinite(float(sigma))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{who}: {name}_sigma must be a finite number >= 0, got {sigma!r}. "
                         f"Pass {name}_sigma=0 to switch the channel off.")


def _check_state_value(who: str, name: str, decl: State, value: Any) -> Any:
    size = decl.manifold.ambient_dim
    arr = np.asarray(value, dtype=float).reshape(-1) if not isinstance(value, str) else None
    if arr is None or arr.size != size or not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: state {name!r} takes {size} finite number(s), got {value!r}.")
    return float(arr[0]) if size == 1 else tuple(float(x) for x in arr)
