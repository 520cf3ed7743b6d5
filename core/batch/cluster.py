"""The Dask client a batch runs on: a LocalCluster on 127.0.0.1 sized to the machine (one thread per
worker process: the work is numpy/torch and holds the GIL in places), or a running scheduler."""

from __future__ import annotations

import os


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask.distributed Client. No dashboard, nothing listening beyond loopback for a local cluster."""
    from distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout="20s")
    n = int(workers or max(os.cpu_count() or 1, 1))
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, scheduler_port=0, silence_logs=40,
                           worker_dashboard_address=None, memory_limit="auto")
    return Client(cluster)
