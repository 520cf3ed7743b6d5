"""The Dask client a batch runs on: a LocalCluster on 127.0.0.1 sized to the machine (one thread per
worker process: the work is numpy/torch and holds the GIL in places), or a running scheduler."""

from __future__ import annotations

import os


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask.distributed Client. For a local cluster nothing listens beyond 127.0.0.1."""
    import dask
    from distributed import Client, LocalCluster
    # the workers' statistical profiler samples every thread's stack every few ms: off (it costs the
    # per-frame work a quarter of its speed here, and nobody looks at it without the dashboard). And no
    # "pre-spawn environment": the nanny would put MALLOC_TRIM_THRESHOLD_=64 kB (and one-thread BLAS)
    # into each worker's environment before it starts, where glibc reads it once; a 64 kB trim threshold
    # also freezes glibc's adaptive mmap threshold, so every large tensor of the scorer is mapped, faulted
    # in and unmapped again: a quarter to a third of its speed. Workers get the allocator the plain loop has.
    dask.config.set({"distributed.worker.profile.enabled": False, "distributed.nanny.pre-spawn-environ": {}})
    if scheduler:
        return Client(scheduler, timeout="20s")
    n = int(workers or max(os.cpu_count() or 1, 1))
    # the cores shared out: one worker gets them all (as the single-process loop has), two get half each
    threads = str(max((os.cpu_count() or 1) // n, 1))
    # the scheduler's HTTP endpoint always listens: on loopback, on a free port (no 8787 clashes)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", scheduler_port=0, silence_logs=40,
                           worker_dashboard_address=None, memory_limit="auto",
                           env={"SONARDESK_WORKER_THREADS": threads, "OMP_NUM_THREADS": threads,
                                "MKL_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads})
    return Client(cluster)
