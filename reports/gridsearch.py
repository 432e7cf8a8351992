"""Grid search over linguistic contexts with scikit-learn's GridSearchCV, split by utterance.

The estimator is the Pipeline of :func:`reports.systems.estimator` (``features`` then ``model``), so any
parameter of either is searchable: ``features__context=[1, 5, 11, 17]`` (the paper's window M),
``features__units``, ``model__n_output_frames``... Folds are :class:`~sklearn.model_selection.GroupKFold`
over utterance ids, so no utterance is split between training and testing. Scores are Corr and NRMSE on
the first 5 AAM coefficients (:mod:`common.metrics`); the table is ``cv_results_`` as a DataFrame.

Parallelism goes through joblib: ``backend="loky"`` (the default: worker processes on this machine; each
fit is one task) or ``backend="dask"`` for a dask.distributed cluster. With dask, ``scheduler`` is the
address of a running scheduler (``tcp://host:8786``, started with ``dask scheduler`` and ``dask worker``
on the cluster's machines, each with vsynth installed) or None for a LocalCluster of ``n_jobs`` worker
processes here::

    vsynth gridsearch --corpus builtin --contexts 1,5,11,17 --backend dask --scheduler tcp://10.0.0.5:8786

Each worker needs the corpus at the same path (a shared filesystem) only for what the client does not
send: the client loads utterances and AAM tracks and ships them with the tasks.
"""

from __future__ import annotations

import time

from common.errors import VsynthError


def context_search(corpus, system: str = "DNN_PH", grid: dict | None = None, preset: str = "fast", cv: int = 3,
                   n_jobs: int = 1, backend: str = "loky", scheduler: str | None = None,
                   overrides: dict | None = None, split: str = "train", log=print):
    """GridSearchCV of ``system``'s Pipeline over ``grid`` (default: ``features__context`` 1, 5, 11, 17)
    on ``corpus``'s ``split``; returns ``(DataFrame of cv_results_, seconds)``."""
    import joblib
    import pandas as pd
    from sklearn.model_selection import GridSearchCV, GroupKFold

    from common.metrics import corr_scorer, nrmse_scorer

    from .pipeline import corpus_aam, corpus_dvs, corpus_tracks, label_dvs
    from .systems import estimator, spec, uses_dvs

    s = spec(system)
    if "stages" in s or s["features"] is None:
        raise VsynthError(f"{system} has no feature Pipeline to search; pick a DNN or LSTM system")
    if backend not in ("loky", "threading", "dask"):
        raise VsynthError(f"backend must be loky, threading or dask, got {backend!r}")
    grid = grid or {"features__context": [1, 5, 11, 17]}
    aam, _ = corpus_aam(corpus, log)
    ids = corpus.split(split)
    if len(ids) < cv:
        raise VsynthError(f"{len(ids)} utterances in the {split} split cannot make {cv} folds")
    tracks = corpus_tracks(corpus, aam, ids, log)
    X, y = corpus.utterances(split), [tracks[u] for u in ids]
    if uses_dvs(s):
        X = label_dvs(corpus_dvs(corpus, aam, log), X, y)
    search = GridSearchCV(estimator(system, preset, **(overrides or {})), grid, cv=GroupKFold(cv),
                          scoring={"corr": corr_scorer(), "nrmse": nrmse_scorer()}, refit=False, n_jobs=n_jobs,
                          error_score="raise")
    t0 = time.perf_counter()
    n_fits = cv * len(list(_combinations(grid)))
    log(f"grid search: {n_fits} fits of {system} on {len(ids)} utterances, {cv} folds by utterance, "
        f"backend {backend}")
    if backend == "dask":
        from distributed import Client, LocalCluster

        cluster = None if scheduler else LocalCluster(n_workers=max(n_jobs, 1), threads_per_worker=1,
                                                      processes=True, dashboard_address=None)
        client = Client(scheduler or cluster)
        try:
            with joblib.parallel_backend("dask"):
                search.fit(X, y, groups=ids)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        with joblib.parallel_backend(backend, n_jobs=n_jobs):
            search.fit(X, y, groups=ids)
    res = pd.DataFrame(search.cv_results_)
    res["mean_test_nrmse"] = -res["mean_test_nrmse"]
    keep = [c for c in res.columns if c.startswith("param_")] + ["mean_test_corr", "std_test_corr",
                                                                  "mean_test_nrmse", "std_test_nrmse",
                                                                  "mean_fit_time"]
    return res[keep], time.perf_counter() - t0


def _combinations(grid):
    from sklearn.model_selection import ParameterGrid

    return ParameterGrid(grid)
