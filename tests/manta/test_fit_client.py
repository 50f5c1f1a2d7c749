"""`Fit.run(records, client=...)` takes the campaign's client: several flight logs evaluated on
the two-worker cluster of the campaign tests give the fit of one process."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import identify_quadrotor as iq  # noqa: E402

import manta.fit as fit_mod  # noqa: E402

DT = 0.01


@pytest.fixture(scope="module")
def logs():
    world = iq.build()
    return world, [iq.fly(world, seed=s, duration=1.5) for s in (21, 22, 23)]


def test_scale_fit_with_client_equals_local(logs, cluster):
    world, records = logs
    fit = fit_mod.Fit(world, parameters=["quad.body.mass"], dt=DT, segment=0.5)
    local = fit.run(records, guess={"quad.body.mass": 1.7}, progress=False)
    remote = fit.run(records, guess={"quad.body.mass": 1.7}, progress=False, client=cluster)
    np.testing.assert_allclose(remote.estimates["quad.body.mass"],
                               local.estimates["quad.body.mass"], rtol=1e-9)
    np.testing.assert_allclose(remote.stderr["quad.body.mass"], local.stderr["quad.body.mass"],
                               rtol=1e-9)
    assert abs(local.estimates["quad.body.mass"] - 1.5) < 0.05
