"""A two-worker local Dask cluster shared by the campaign tests (worker processes, like the
default campaign cluster)."""
from __future__ import annotations

import logging

import distributed
import pytest


@pytest.fixture(scope="session")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=logging.ERROR) as lc, \
            distributed.Client(lc) as client:
        yield client
