"""Grid search over linguistic contexts with scikit-learn's GridSearchCV, split by utterance.

The estimator is :func:`reports.systems.estimator` of any system, so any parameter of its steps is
searchable: ``features__context=[1, 5, 11, 17]`` (the paper's window M), ``features__units`` (for the DNN,
the LSTM and the HSMM alike), ``model__n_output_frames``, and for a _PRED system its stages'
(``first__features__context``)... Folds are :class:`~sklearn.model_selection.GroupKFold`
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
                   overrides: dict | None = None, split: str = "train", log=print, cache=None):
    """GridSearchCV of ``system``'s estimator over ``grid`` (default: ``features__context`` 1, 5, 11, 17)
    on ``corpus``'s ``split`` (its AAM tracks kept in ``cache``); returns ``(DataFrame of cv_results_,
    seconds)``."""
    import pandas as pd
    from sklearn.model_selection import GridSearchCV, GroupKFold

    from common.corpus.cache import corpus_data
    from common.metrics import corr_scorer, nrmse_scorer

    from . import parallel
    from reports.systems import estimator

    parallel.check(backend, n_jobs)
    if not isinstance(cv, int) or cv < 2:
        raise VsynthError(f"--cv must be at least 2 folds (one to train on, one to test), got {cv!r}")
    grid = grid or {"features__context": [1, 5, 11, 17]}
    est = estimator(system, preset, **(overrides or {}))
    valid = est.get_params(deep=True)
    unknown = [k for k in grid if k not in valid]
    if unknown:
        near = ", ".join(sorted(k for k in valid if "__" in k and not k.endswith(("steps", "memory"))))
        raise VsynthError(f"{system} has no parameter {', '.join(unknown)}; searchable ones: {near}")
    for k, values in grid.items():
        if not values:
            raise VsynthError(f"--grid {k}= lists no values")
    X, y = corpus_data(corpus, split, log=log, cache=cache)
    ids = [u.id for u in X]
    if len(ids) < cv:
        raise VsynthError(f"{len(ids)} utterances in the {split} split cannot make {cv} folds")
    search = GridSearchCV(est, grid, cv=GroupKFold(cv),
                          scoring={"corr": corr_scorer(), "nrmse": nrmse_scorer()}, refit=False, n_jobs=n_jobs,
                          error_score="raise")
    t0 = time.perf_counter()
    n_fits = cv * len(list(_combinations(grid)))
    log(f"grid search: {n_fits} fits of {system} on {len(ids)} utterances, {cv} folds by utterance, "
        f"backend {backend}")
    with parallel.backend(backend, n_jobs, scheduler):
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
