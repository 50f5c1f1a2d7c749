"""The local cluster's fork server builds the campaign's first simulator once
(manta/campaign/_warm.py): the workers fork with it built, so none of them builds it again, and
the table is the serial one. In a fresh process (the fork server is one per process)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

SCRIPT = """
import json, sys
from manta.model_file import load_model
model = load_model(sys.argv[1])
kw = dict(runs=8, duration=0.4, dt=0.004, seed=2, progress=False)
own = model.campaign(workers=2, **kw)
ref = model.campaign(client="serial", **kw)
import numpy as np
same = list(own.columns) == list(ref.columns)
for c in ref.columns:   # NaN equal to NaN (a metric a 0.4 s run leaves undefined)
    try:
        np.testing.assert_array_equal(own[c], ref[c])
    except AssertionError:
        same = False
print(json.dumps({"same": same, "chunks": own.report.chunks,
                  "build": [w.build_seconds for w in own.report.work.values()],
                  "serial_build": [w.build_seconds for w in ref.report.work.values()]}))
"""
QUAD = Path(__file__).resolve().parents[3] / "examples" / "quadrotor.py"


def test_the_workers_fork_with_the_first_simulator_built():
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(QUAD)], capture_output=True,
                         text=True, timeout=600, check=True).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert got["same"] and got["chunks"] == 8 and len(got["build"]) == 2, got
    # building the example's BatchSim costs this process tenths of a CPU second (serial: the
    # trace, the kernel's source and its cached library); a worker forked with it built, none
    assert min(got["serial_build"]) > 0.05, got
    assert np.max(got["build"]) < 0.02, got
