"""Where the report's and the grid search's jobs run: joblib on this machine, or a dask.distributed cluster.

``backend="loky"`` (the default) runs jobs in ``n_jobs`` worker processes here; ``"threading"`` in threads;
``"dask"`` on a dask cluster: the running scheduler at ``scheduler`` (``tcp://host:8786``, started with
``dask scheduler`` and ``dask worker`` on the cluster's machines, each with vsynth installed), or, without
one, a LocalCluster of ``n_jobs`` single-threaded worker processes here.
"""

from __future__ import annotations

from contextlib import contextmanager

from common.errors import VsynthError

BACKENDS = ("loky", "threading", "dask")


def check(backend: str, n_jobs: int) -> None:
    if backend not in BACKENDS:
        raise VsynthError(f"backend must be {', '.join(BACKENDS)}, got {backend!r}")
    if n_jobs == 0 or n_jobs < -1:
        raise VsynthError(f"--jobs must be a positive number of workers (or -1 for all cores), got {n_jobs}")


@contextmanager
def backend(name: str = "loky", n_jobs: int = 1, scheduler: str | None = None):
    """A joblib parallel backend for the block (see the module docstring)."""
    import joblib

    check(name, n_jobs)
    if name != "dask":
        with joblib.parallel_backend(name, n_jobs=n_jobs):
            yield
        return
    from distributed import Client, LocalCluster

    cluster = None if scheduler else LocalCluster(n_workers=max(n_jobs, 1), threads_per_worker=1,
                                                  processes=True, dashboard_address=None)
    client = Client(scheduler or cluster)
    try:
        with joblib.parallel_backend("dask"):
            yield
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
