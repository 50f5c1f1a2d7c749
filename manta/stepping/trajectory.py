"""Trajectory: what Sim.run returns (time, states, outputs, inputs), and its recorder."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterable

import numpy as np

from .rates import due, due_range

if TYPE_CHECKING:
    from .sim import Sim
    from ..world import World


class Trajectory:
    """Samples at t_0 .. t_n. `traj["quad.position"]` is an (n + 1, 3) array.

    `states`, `outputs` (published values, held between fixes) and `inputs` are dicts of
    arrays; `inputs[name][i]` is what was applied over [t_i, t_{i+1}) (the last row repeats).
    `fresh[name][i]` says whether a rated output was published at t_i (unrated: always).
    """

    def __init__(self, t: np.ndarray, states: dict, outputs: dict, inputs: dict, fresh: dict,
                 *, dt: float, seed: int) -> None:
        self.t, self.states, self.outputs, self.inputs, self.fresh = t, states, outputs, inputs, fresh
        self.dt, self.seed = dt, seed

    def __getitem__(self, name: str) -> np.ndarray:
        for d in (self.states, self.outputs, self.inputs):
            if name in d:
                return d[name]
        raise KeyError(f"Trajectory: nothing recorded under {name!r}. Recorded: "
                       f"{sorted(self.keys())}")

    def __contains__(self, name: str) -> bool:
        return name in self.states or name in self.outputs or name in self.inputs

    def keys(self) -> list[str]:
        return [*self.states, *self.outputs, *self.inputs]

    def __len__(self) -> int:
        return len(self.t)

    def to_rerun(self, path: Any = None, *, world: World | None = None, connect: str | None = None,
                 **kwargs: Any) -> Any:
        """This run as a Rerun recording (`rerun PATH` opens it); with `world`, also its parts'
        frames, thrust and camera frusta. Needs the view extra; see `manta.view`."""
        from ..view import to_rerun
        return to_rerun(self, path, world=world, connect=connect, **kwargs)

    @classmethod
    def recorder(cls, sim: Sim, record: Iterable[str] | None, n_steps: int) -> "_Recorder":
        return _Recorder(sim, record, n_steps)


class _Recorder:
    def __init__(self, sim: Sim, record: Iterable[str] | None, n_steps: int) -> None:
        tick = sim.tick
        self.sim, self.n_steps, self.n0 = sim, n_steps, sim.n
        layouts = (("state", tick.state), ("output", tick.output), ("input", tick.inputs))
        wanted = None if record is None else set(record)
        if wanted is not None:
            known = {s.name for _, lay in layouts for s in lay.slots}
            unknown = wanted - known
            if unknown:
                raise KeyError(f"Sim.run: cannot record {sorted(unknown)}: not a state, output or "
                               f"input. Known: {sorted(known)}")
        self.cols = {kind: [s for s in lay.slots if wanted is None or s.name in wanted]
                     for kind, lay in layouts}
        # every row is written (sample 0, the steps, the repeated last input row): no zeroing
        self.X = np.empty((n_steps + 1, tick.state.size))
        self.Y = np.empty((n_steps + 1, tick.output.size))
        self.U = np.empty((n_steps + 1, tick.inputs.size))
        self.F: np.ndarray | None = None   # per output slot, the fresh flag of every sample

    def sample(self, i: int, sim: Sim) -> None:
        """Sample i after tick i: the state, the published outputs, and (for i >= 1) what the
        step into it applied."""
        self.X[i] = sim.state_vector
        self.Y[i] = sim.y
        if i >= 1:
            self.U[i - 1] = sim.u_applied

    def rows(self, first: int, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Views of samples first .. first + k - 1 (state, outputs) and of the inputs applied
        into them (rows first - 1 ..), for a runtime that writes a block of ticks in place."""
        return (self.X[first:first + k], self.Y[first:first + k],
                self.U[first - 1:first - 1 + k])

    def fresh_rows(self, first: int, k: int) -> np.ndarray:
        """A view of the fresh flags (uint8, one column per output slot) of samples first ..
        first + k - 1, for a runtime that records them with the block; once asked for, the
        trajectory's fresh masks are these columns (sample 0 from the schedule)."""
        if self.F is None:
            slots = self.sim.tick.output.slots
            self.F = np.empty((self.n_steps + 1, len(slots)), dtype=np.uint8)
            self.F[0] = [due(self.n0, self.sim.dt, s.rate) for s in slots]
        return self.F[first:first + k]

    def block(self, first: int, X: np.ndarray, Y: np.ndarray, U: np.ndarray) -> None:
        k = len(X)
        self.X[first:first + k] = X
        self.Y[first:first + k] = Y
        self.U[first - 1:first - 1 + k] = U

    def finish(self) -> Trajectory:
        sim, n = self.sim, self.n_steps
        self.U[n] = self.U[n - 1] if n > 0 else sim.u
        t = np.arange(self.n0, self.n0 + n + 1) * sim.dt + sim.t0   # = t0 + n dt, bit for bit

        def cut(M: np.ndarray, slots: list) -> dict:
            # column views of the recorder's own arrays (a copy per slot cost more than the
            # C loop's ticks); each slot's array is its own, nothing else writes them
            return {s.name: (M[:, s.offset] if s.size == 1 else M[:, s.index]) for s in slots}

        fresh, by_rate = {}, {}   # one mask per rate, a copy per slot
        column = {s.name: i for i, s in enumerate(sim.tick.output.slots)}
        flags = None if self.F is None else self.F.view(bool)
        for s in self.cols["output"]:
            if flags is not None:   # recorded by the runtime with every block
                fresh[s.name] = flags[:, column[s.name]]
            elif s.rate not in by_rate:
                by_rate[s.rate] = due_range(self.n0, n + 1, sim.dt, s.rate)
                fresh[s.name] = by_rate[s.rate]
            else:
                fresh[s.name] = by_rate[s.rate].copy()
        return Trajectory(t, cut(self.X, self.cols["state"]), cut(self.Y, self.cols["output"]),
                          cut(self.U, self.cols["input"]), fresh, dt=sim.dt, seed=sim.seed)
