"""The Dask client a batch runs on: a LocalCluster on 127.0.0.1 sized to the machine (one thread per
worker process: the work is numpy/torch and holds the GIL in places), or a running scheduler."""

from __future__ import annotations

import os


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask.distributed Client. For a local cluster nothing listens beyond 127.0.0.1."""
    from distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout="20s")
    n = int(workers or max(os.cpu_count() or 1, 1))
    # the cores shared out: one worker gets them all (as the single-process loop has), two get half each
    threads = str(max((os.cpu_count() or 1) // n, 1))
    # the scheduler's HTTP endpoint always listens: on loopback, on a free port (no 8787 clashes)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", scheduler_port=0, silence_logs=40,
                           worker_dashboard_address=None, memory_limit="auto",
                           env={"SONARDESK_WORKER_THREADS": threads, "OMP_NUM_THREADS": threads})
    return Client(cluster)
