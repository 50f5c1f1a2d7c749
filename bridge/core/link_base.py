"""What every autopilot link shares, whatever its protocol (PX4's MAVLink, ArduPilot's JSON).

- `Verdict`: a command checked against the mapping, as each codec's `inputs()` returns it;
- `LinkBase`: the counted warnings (at the 1st, 2nd, 4th, 8th... time, never a flood), the latest
  accepted command as stepper inputs (`take_inputs()`), the inputs a craft holds while no
  autopilot flies it (`safe_inputs()`), and the join hook the scheduler calls when an autopilot
  (re)joins its craft at a tick.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, NamedTuple, Sequence


class Verdict(NamedTuple):
    """An actuator command checked against the mapping: `inputs` to apply (None: rejected)."""

    inputs: dict[str, float] | None
    clamped: int = 0
    reason: str = ""


class LinkBase:
    """The protocol-free half of a link. A subclass sets `codec` (with `inputs(command)`),
    `stats`, `report`, `name`, `_pending` and `idle_command`: what its autopilot sends with
    every output off (PX4: controls all 0; ArduPilot: no pulse, pwm 0)."""

    codec: Any
    stats: dict[str, int]
    name: str
    _pending: dict[str, float]
    report: Callable[[str, str], None]
    idle_command: Sequence[float] = (0.0,) * 16
    joined: bool = False            # an autopilot flies this craft now (set by the scheduler)

    def _warn(self, key: str, what: str, added: int = 1) -> None:
        """Report `what` when `stats[key]`, just raised by `added`, reaches or passes 1, 2, 4,
        8, ...: counted, never a flood (a command clamping 3 channels at once still warns)."""
        count = self.stats[key]
        if count.bit_length() > max(0, count - added).bit_length():
            self.report("warning", f"{self.name}: {what} (x{count} so far)")

    def take_inputs(self) -> dict[str, float]:
        """The latest accepted command, as stepper inputs."""
        return self._pending

    def safe_inputs(self) -> dict[str, float]:
        """The craft's inputs with its autopilot gone: what the autopilot's idle command maps
        to (motors off: a thruster at the low end of its range; a servo at its idle value)."""
        verdict = self.codec.inputs(self.idle_command)
        return dict(verdict.inputs or {})

    def on_join(self, n: int, initial: Mapping[str, Sequence[float]]) -> None:
        """An autopilot has joined this craft at world tick `n` (after `begin()`, before the
        first `publish()`); `initial` is the world at tick 0. Nothing to do by default."""
