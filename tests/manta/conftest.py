"""A two-worker local Dask cluster shared by the campaign tests (worker processes, like the
default campaign cluster)."""
from __future__ import annotations

import logging

import distributed
import pytest


@pytest.fixture(scope="session")
def cluster():
    # On loopback, as manta's own cluster: the exposure test (test_execution.py) looks at every
    # listening socket of this process tree, and a session cluster on 0.0.0.0 would be in it.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.ERROR) as lc, \
            distributed.Client(lc) as client:
        yield client
