"""A model's `dispersions` as pytest parameters: one run of a campaign per test."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def dispersions(model: str | Path, *, runs: int, seed: int = 0) -> list[Any]:
    """`runs` draws of the MODEL.py's `dispersions` (as `manta campaign` draws them, from
    `seed`), each a `pytest.param({name: value}, id="dispersion<k>")` to pass to
    `manta_flight(..., dispersion=...)`: states are initial values, the others promoted
    parameters. A model without dispersions is a ValueError naming the file."""
    import pytest

    from ..campaign.dispersions import dispersed_values
    from ..model_file import load_model
    m = load_model(model)
    if not m.dispersions:
        raise ValueError(f"{model}: the model has no `dispersions` (a dict name -> "
                         "manta.campaign.normal(...), ...; `manta docs models`)")
    values, _ = dispersed_values(m.world, m.dispersions, runs, seed)
    out = []
    for k in range(runs):
        run = {name: _value(v[k]) for name, v in values.items()}
        out.append(pytest.param(run, id=f"dispersion{k}"))
    return out


def _value(row: np.ndarray) -> Any:
    return float(row[0]) if row.size == 1 else [float(x) for x in row]
