"""A dask client on a LocalCluster bound to 127.0.0.1, or on the user's scheduler.

Every sweep of the rig (``rig tune``, ``rig corpus``) gets its workers here, so the security rule
holds in one place: a local cluster listens on the loopback interface only and has no dashboard;
a user who wants another machine's workers names its scheduler (``--scheduler tcp://HOST:8786``).
Worker processes run one thread each: the plant's kernel and the ECU are single-threaded, and two
processes use both cores of a small machine without fighting over the GIL.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2) -> Iterator[Any]:
    """A ``dask.distributed.Client``; the LocalCluster it started (if any) is closed on exit."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        # no dashboard; the scheduler's own HTTP routes (health, metrics) on a free loopback port, not on 8787:
        # with 8787 taken (a second sweep on the machine) distributed would warn on stderr and pick another anyway
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                               processes=True, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    client = Client(cluster if cluster is not None else scheduler)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
