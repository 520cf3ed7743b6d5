"""Campaign batch processing on Dask (dask.distributed): many sessions at once, from one laptop (a
LocalCluster, the default) to a cluster (a scheduler address). Workers get paths and frame ranges, read
the session files themselves, and return results; one writer per session (the client) stores each
range in one transaction, so a dead worker's task is simply run again and nothing lands twice."""

from .campaign import BatchReport, campaign_status, run
from .cluster import open_client

__all__ = ["BatchReport", "campaign_status", "run", "open_client"]
