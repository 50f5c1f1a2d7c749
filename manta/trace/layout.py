"""Named layouts: how the tick's flat vectors pack and unpack into `<craft>.<part>.<slot>` dicts."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any, Iterable, Mapping, cast

import numpy as np

from ..ir.manifold import Manifold, manifold_for


class UnknownNameError(KeyError, ValueError):
    """A name that is not a slot of the layout(s) asked. One type everywhere (Sim, BatchSim,
    the EKF, layouts): a KeyError for lookups and a ValueError for refused start values, so
    code written against either keeps working. `str(e)` is the message (not its repr)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class SlotRole(str, Enum):
    """What a slot is to the tick. The values are the readable strings of the docs (and
    compare equal to them: `slot.role == "rigid.position"`). Continuous roles are integrated
    by the integrators; the other state roles are discrete (`PartUpdate.new_state`)."""

    NONE = ""
    RIGID_POSITION = "rigid.position"
    RIGID_VELOCITY = "rigid.velocity"
    RIGID_ATTITUDE = "rigid.attitude"
    RIGID_ANGULAR_VELOCITY = "rigid.angular_velocity"
    JOINT_ANGLE = "joint.angle"
    JOINT_DISPLACEMENT = "joint.displacement"
    JOINT_RATE = "joint.rate"
    PART_STATE = "part_state"
    RANDOM_WALK = "random_walk"
    INPUT = "input"
    OUTPUT = "output"
    PARAMETER = "parameter"
    WHITE = "white"

    def __str__(self) -> str:
        return self.value

    @classmethod
    def _missing_(cls, value: object) -> "SlotRole | None":
        """A role string not listed (a part's or a hand-made layout's own) becomes an open
        member of that value, discrete unless it starts with "rigid." or "joint."."""
        if not isinstance(value, str):
            return None
        member = str.__new__(cls, value)
        member._name_ = value
        member._value_ = value
        return cast("SlotRole", cls._value2member_map_.setdefault(value, member))

    @property
    def is_continuous(self) -> bool:
        """Integrated state (the rigid body and joint coordinates and rates)."""
        return self.value.startswith(("rigid.", "joint."))

    @property
    def is_velocity(self) -> bool:
        """A state that other states' `velocity` declarations point at."""
        return self in (SlotRole.RIGID_VELOCITY, SlotRole.RIGID_ANGULAR_VELOCITY,
                        SlotRole.JOINT_RATE)


@dataclass(frozen=True)
class Slot:
    """One named entry of a flat vector.

    `kind` is the slot's Manifold (`manta.ir.manifold`; a shortcut string "R1", "R3", "SO3",
    "Rn" given here is turned into one), `role` a `SlotRole` (its string value accepted).
    `velocity` names the state slot whose value is this slot's rate of change on its tangent
    space (a position's velocity, an attitude's angular velocity, a joint coordinate's rate):
    the integrators read it instead of deriving names.
    """

    name: str
    size: int
    kind: Manifold | str = "Rn"
    offset: int = 0
    default: np.ndarray = field(default_factory=lambda: np.zeros(0))
    unit: str = ""
    description: str = ""
    rate: float | None = None
    sigma: np.ndarray | None = None
    frame: str | None = None
    part: str | None = None
    role: SlotRole | str = SlotRole.NONE
    velocity: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, Manifold):
            object.__setattr__(self, "kind", manifold_for(self.kind, self.size))
        if not isinstance(self.role, SlotRole):
            try:
                object.__setattr__(self, "role", SlotRole(self.role))
            except ValueError:
                raise ValueError(f"Slot {self.name!r}: a role is a SlotRole or its string "
                                 f"value, got {self.role!r}") from None

    @property
    def manifold(self) -> Manifold:
        """The slot's manifold (the same object as `kind`)."""
        return self.kind  # type: ignore[return-value]

    @property
    def tangent_size(self) -> int:
        return self.manifold.tangent_dim

    @property
    def index(self) -> slice:
        return slice(self.offset, self.offset + self.size)

    def component_names(self) -> list[str]:
        """FMI structured per-component names: `name[1]`..`name[n]`, or the bare name for 1."""
        if self.size == 1:
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.size)]


class Layout:
    """An ordered set of Slots laid end to end in one vector."""

    def __init__(self, slots: Iterable[Slot], *, what: str = "layout") -> None:
        placed: list[Slot] = []
        offset = 0
        seen: set[str] = set()
        for s in slots:
            if s.name in seen:
                raise ValueError(f"{what}: duplicate slot name {s.name!r}")
            seen.add(s.name)
            default = np.broadcast_to(np.asarray(s.default, dtype=float).reshape(-1)
                                      if np.size(s.default) else np.zeros(s.size),
                                      (s.size,)).copy()
            placed.append(replace(s, offset=offset, default=default))
            offset += s.size
        self.slots: tuple[Slot, ...] = tuple(placed)
        self.size = offset
        self.what = what
        self._by_name = {s.name: s for s in self.slots}

    # -- lookup -----------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    def __getitem__(self, name: str) -> Slot:
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownNameError(self.describe_unknown(name)) from None

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __iter__(self):
        return iter(self.slots)

    def __len__(self) -> int:
        return len(self.slots)

    def describe_unknown(self, name: str) -> str:
        """The message for a name that is not a slot here: close matches and the known names."""
        import difflib
        close = difflib.get_close_matches(name, self.names, n=3)
        hint = f" Did you mean {close}?" if close else ""
        return f"{self.what}: no slot named {name!r}.{hint} Known: {list(self.names)}"

    _unknown = describe_unknown  # the old private spelling, kept for code outside manta

    # -- packing ----------------------------------------------------------------
    def defaults(self) -> np.ndarray:
        out = np.zeros(self.size)
        for s in self.slots:
            out[s.index] = s.default
        return out

    def pack(self, values: Mapping[str, Any] | None = None, *, base: np.ndarray | None = None
             ) -> np.ndarray:
        """A vector from a dict; names not given keep `base` (default: the slot defaults)."""
        out = self.defaults() if base is None else np.array(base, dtype=float, copy=True)
        for name, v in (values or {}).items():
            self.write(out, name, v)
        return out

    def write(self, vec: np.ndarray, name: str, value: Any) -> None:
        """Write one slot's value into `vec` in place, checking its size."""
        s = self[name]
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.size == 1 and s.size > 1:
            raise ValueError(f"{self.what}: {name!r} takes {s.size} numbers, got one ({value!r})")
        if arr.size != s.size:
            raise ValueError(f"{self.what}: {name!r} takes {s.size} numbers, got {arr.size} "
                             f"({value!r})")
        vec[s.index] = arr

    def unpack(self, vec: np.ndarray) -> dict[str, np.ndarray]:
        v = np.asarray(vec, dtype=float).reshape(-1)
        return {s.name: (v[s.offset].copy() if s.size == 1 else v[s.index].copy())
                for s in self.slots}

    def component_names(self) -> list[str]:
        return [c for s in self.slots for c in s.component_names()]

    # -- per component: what Sim's C runtime, the batch kernel and the FMU's table read ----
    def component_rates(self) -> np.ndarray:
        """The rate (Hz) of every component, 0 for a slot without one (every tick)."""
        return component_rates(self.slots)

    def rate_runs(self) -> list[tuple[int, int, float]]:
        """(first, count, rate) of each run of adjacent components of one rate (Hz, 0: every
        tick), in order: a schedule checks a run once per tick, not each component."""
        return rate_runs(self.component_rates())

    def component_sigmas(self) -> np.ndarray:
        """The per-tick sigma of every component of a noise layout (0 for a slot without one),
        in layout order: what scales noise block n's standard normals."""
        return component_sigmas(self.slots)

    # -- tangent space ----------------------------------------------------------
    @property
    def tangent_size(self) -> int:
        return sum(s.tangent_size for s in self.slots)

    def tangent_slices(self) -> dict[str, slice]:
        out, off = {}, 0
        for s in self.slots:
            out[s.name] = slice(off, off + s.tangent_size)
            off += s.tangent_size
        return out

    def __repr__(self) -> str:
        return f"Layout({self.what}: {', '.join(f'{s.name}[{s.size}]' for s in self.slots)})"


def component_rates(slots: Iterable[Any]) -> np.ndarray:
    """The rate (Hz) of every component of `slots` (anything with `size` and `rate`), 0 where
    the rate is None (every tick: the C schedules' convention)."""
    out: list[float] = []
    for s in slots:
        rate = getattr(s, "rate", None)
        out += [0.0 if rate is None else float(rate)] * s.size
    return np.asarray(out, dtype=float)


def rate_runs(rates: Iterable[float]) -> list[tuple[int, int, float]]:
    """(first, count, rate) of each run of adjacent entries of `rates` with one rate."""
    runs: list[tuple[int, int, float]] = []
    for j, rate in enumerate(float(r) for r in rates):
        if runs and runs[-1][2] == rate:
            first, count, _ = runs[-1]
            runs[-1] = (first, count + 1, rate)
        else:
            runs.append((j, 1, rate))
    return runs


def component_sigmas(slots: Iterable[Any]) -> np.ndarray:
    """The per-tick sigma of every component of `slots` (noise slots: `size` and `sigma`, one
    value or one per component; None: 0)."""
    out: list[float] = []
    for s in slots:
        sig = getattr(s, "sigma", None)
        sig = np.zeros(s.size) if sig is None else np.broadcast_to(
            np.asarray(sig, dtype=float).reshape(-1), (s.size,))
        out += [float(v) for v in sig]
    return np.asarray(out, dtype=float)
