"""The FMU's exact model structure, read from the sparsity of the tick's graph.

After a step the outputs are those of the tick just run, held until the next one: setting an
input or a tunable parameter changes no output at the same communication point, so no output
depends on a known there (`<Outputs>` with empty dependencies: no algebraic loop through this
FMU). In initialization mode the outputs are `outputs(t0, normalise(x_start), u, w0, p)`, and
each initial output depends exactly on the inputs, parameters and initial states its row of
the outputs' Jacobian touches (a quaternion start value through its normalisation: all four
components). An IMU output that sees the throttles only through the state lists no throttle.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi

from .variables import VariableTable

_ARG = {"state": 1, "input": 2, "noise": 3, "param": 4}
_ORDER = ("input", "param", "start", "noise")


@dataclass(frozen=True)
class Structure:
    """For each output component (its index in the output vector): what it depends on in
    initialization mode, as (range, index) with range "input", "param" or "start", and
    ("noise", i) for each noise component i it reads (then its sigma, noise_seed and
    noise_enabled matter: `noise_vrs`)."""

    initial: tuple[tuple[tuple[str, int], ...], ...]

    def initial_vrs(self, table: VariableTable, j: int) -> list[int]:
        """The value references (FMI 2.0 numbering) output component `j` depends on."""
        return noise_vrs(self.initial[j], table)


def noise_vrs(deps, table: VariableTable) -> list[int]:
    """Dependencies (range, i) as FMI 2.0 value references: ("noise", i) is noise component
    i's sigma, with noise_seed and noise_enabled."""
    from .variables import NOISE_ENABLED, NOISE_SEED
    vrs = {table.first_vr("sigma" if r == "noise" else r) + i for r, i in deps}
    if any(r == "noise" for r, _ in deps):
        vrs |= {table[NOISE_SEED].vr, table[NOISE_ENABLED].vr}
    return sorted(vrs)


def _pattern(f: casadi.Function, arg: int) -> list[set[int]]:
    """rows[j] = the components of input `arg` that output component j depends on."""
    n_out = f.size1_out(0) * f.size2_out(0)
    rows: list[set[int]] = [set() for _ in range(n_out)]
    if n_out == 0 or f.numel_in(arg) == 0:
        return rows
    out_i, in_i = f.jac_sparsity(0, arg).get_triplet()
    for j, i in zip(out_i, in_i):
        rows[j].add(i)
    return rows


def _so3_blocks(tick) -> dict[int, range]:
    """state component -> the four components of its quaternion block (normalised at start)."""
    blocks: dict[int, range] = {}
    for s in tick.state.slots:
        if s.manifold.is_rotation:
            for i in range(s.offset, s.offset + 4):
                blocks[i] = range(s.offset, s.offset + 4)
    return blocks


def model_structure(tick) -> Structure:
    """The initial-output dependencies of `tick` (duck-typed: `.outputs`, `.state`)."""
    from manta.runtime.backend import renamed
    f = renamed(tick.outputs, "outputs")
    by_range = {r: _pattern(f, a) for r, a in _ARG.items()}
    blocks = _so3_blocks(tick)
    rows = []
    for j in range(f.numel_out(0)):
        deps = {("input", i) for i in by_range["input"][j]}
        deps |= {("param", i) for i in by_range["param"][j]}
        deps |= {("noise", i) for i in by_range["noise"][j]}
        for i in by_range["state"][j]:
            deps |= {("start", k) for k in blocks.get(i, (i,))}
        rows.append(tuple(sorted(deps, key=lambda d: (_ORDER.index(d[0]), d[1]))))
    return Structure(tuple(rows))
