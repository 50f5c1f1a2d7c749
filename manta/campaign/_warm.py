"""The first simulator of a campaign, built once in the local cluster's fork server.

`execution.worker_start_method(warm=job)` writes the campaign's first chunk (its model, step,
size, backend, ...; not its runs) to a file named by $MANTA_CAMPAIGN_WARM before it starts the
fork server, which imports this module with the others it preloads. Importing it builds that
chunk's `BatchSim` (`chunks.simulator`: the world, its trace, the batch kernel, loaded from
the content-keyed cache or compiled) into the server's simulator cache, so every worker forked
from the server finds it built: the build happens once per campaign, while this process starts
the cluster, instead of once in each worker after the cluster is up.

Anything that goes wrong here is left for the workers to meet again, where the chunk's error is
reported with its runs: a worker whose simulator is not in the cache builds it itself.
"""
from __future__ import annotations

import os
import time

#: (seconds the build took, or None where it failed or there was nothing to build; the error)
BUILT: tuple[float | None, str] = (None, "")


def _warm() -> None:
    global BUILT
    path = os.environ.pop("MANTA_CAMPAIGN_WARM", "")
    if not path:
        return
    try:
        import cloudpickle

        from .chunks import simulator
        with open(path, "rb") as f:
            job = cloudpickle.load(f)
        t0 = time.perf_counter()
        simulator(job)
        BUILT = (time.perf_counter() - t0, "")
    except Exception as e:  # noqa: BLE001 - the workers build and report it themselves
        BUILT = (None, f"{type(e).__name__}: {e}")
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass


_warm()
