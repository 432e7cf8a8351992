"""The paper's objective measures (its Eqs. 9-11) on the first ``D = 5`` AAM coefficients.

With ``a`` the reference and ``â`` the prediction of one utterance, ``N`` frames and ``D`` dimensions:

- ``Corr`` = mean over ``j`` of the Pearson correlation of ``a(j)`` and ``â(j)`` over the frames;
- ``NRMSE`` = mean over ``j`` of ``sqrt(mean_t ((a(j)_t - â(j)_t) / (a_max(j) - a_min(j)))^2)``, printed in
  percent (x 100) as the paper's tables do;
- ``GV`` = mean over ``t`` and ``j`` of ``(â(j)_t - mean_t â(j))^2``: the global variance of the prediction.

**Which range normalises NRMSE.** Eq. 10 divides by ``a_max(j) - a_min(j)``, "their maximum and minimum
values", with ``N`` "the number of vectors under test". It admits two readings: the range of coefficient
``j`` over the *whole set under test* (one normaliser per coefficient, the same for every utterance), or over
*each utterance* alone. We use the first (``nrmse_range="set"``, the default of :func:`evaluate` and of the
scorers): it is what "the vectors under test" names, it makes utterances comparable (a short or still
utterance has a small range of its own, which inflates its error and made it weigh most), and its
magnitude is the paper's on sentences like the paper's. The per-utterance reading stays available as
``nrmse_range="utterance"``. On GRID s1's test split (fast preset, ``python bench/nrmse_readings.py``) the
two readings give DNN_PH 19.2 (per utterance) against 9.0 (set), DNN_PH_DV 13.9 against 6.7; the paper
prints 7.43 and 6.02 on its own corpus.

Sets of utterances are summarised as mean (sd) over utterances, as the paper's tables print them; each
utterance's NRMSE uses the set's range, so its mean and sd and the paired tests of the findings all use one
definition. ``nrmse_pooled`` is Eq. 10 taken literally over all ``N`` frames of the set at once (the frames of
long utterances weigh more). Corr stays per utterance: pooled over the set it would count the offsets
between utterances as correlation.

A dimension that is constant in the reference (or, for Corr, in the prediction) has no correlation: it
counts as 0, so a constant prediction scores Corr 0 and GV 0.
"""

from __future__ import annotations

import numpy as np

from .errors import VsynthError

D = 5


def _pair(ref, pred, dims: int, where: str):
    a = np.asarray(ref, dtype=np.float64)
    b = np.asarray(pred, dtype=np.float64)
    if a.ndim != 2 or a.shape != b.shape:
        raise VsynthError(f"{where}: reference {a.shape} and prediction {b.shape} must both be (n_frames, n_dims)")
    if a.shape[0] < 2:
        raise VsynthError(f"{where}: need at least 2 frames, got {a.shape[0]}")
    if a.shape[1] < dims:
        raise VsynthError(f"{where}: need {dims} dimensions, got {a.shape[1]}")
    return a[:, :dims], b[:, :dims]


def corr(ref, pred, dims: int = D, where: str = "utterance") -> float:
    """Eq. 9 for one utterance: Pearson's r between reference and prediction per coefficient, averaged over the
    first ``dims`` (a coefficient constant in either counts as 0).

    Parameters
    ----------
    ref, pred : arrays ``(n_frames, n_dims)``
        Reference and prediction, at least 2 frames and ``dims`` dimensions.
    dims : int
        How many leading coefficients to score.
    where : str
        What the error messages name (e.g. ``"utterance bbaf2n"``).

    Returns
    -------
    float
        The mean correlation, in [-1, 1].

    Raises
    ------
    VsynthError
        If the shapes differ, or there are fewer than 2 frames or ``dims`` dimensions.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 6, 60)[:, None]
    >>> ref = np.hstack([np.sin(t * k) for k in range(1, 6)])
    >>> round(corr(ref, 2 * ref + 1), 3), round(corr(ref, -ref), 3)       # blind to scale and offset
    (1.0, -1.0)
    """
    a, b = _pair(ref, pred, dims, where)
    ac, bc = a - a.mean(0), b - b.mean(0)
    den = np.sqrt((ac ** 2).sum(0) * (bc ** 2).sum(0))
    r = np.where(den > 1e-12, (ac * bc).sum(0) / np.where(den > 1e-12, den, 1), 0.0)
    return float(r.mean())


def reference_range(refs, dims: int = D) -> np.ndarray:
    """``a_max(j) - a_min(j)`` of each of the first ``dims`` coefficients over a set of reference tracks: the
    normaliser of Eq. 10 over the set under test.

    Parameters
    ----------
    refs : list of arrays ``(n_frames_i, n_dims)``
        The reference tracks, at least one, each with at least ``dims`` dimensions.
    dims : int
        How many leading coefficients.

    Returns
    -------
    array ``(dims,)``, float64
        Each coefficient's range over all frames of all tracks.

    Examples
    --------
    >>> import numpy as np
    >>> refs = [np.array([[0., 1, 2, 3, 4], [1, 1, 1, 1, 1]]), np.array([[3., 0, 0, 0, 0]])]
    >>> reference_range(refs).tolist()
    [3.0, 1.0, 2.0, 3.0, 4.0]
    """
    refs = [np.asarray(r, dtype=np.float64) for r in refs]
    if not refs or any(r.ndim != 2 or r.shape[1] < dims for r in refs):
        raise VsynthError(f"reference_range needs tracks of shape (n_frames, >= {dims})")
    return np.max([r[:, :dims].max(0) for r in refs], 0) - np.min([r[:, :dims].min(0) for r in refs], 0)


def nrmse(ref, pred, dims: int = D, where: str = "utterance", value_range=None) -> float:
    """NRMSE in percent of one utterance, normalised by ``value_range`` ``(dims,)`` (the set's range:
    :func:`reference_range`), or by this utterance's own range when it is None (the per-utterance reading).
    A coefficient whose range is 0 counts as 0.

    Parameters
    ----------
    ref, pred : arrays ``(n_frames, n_dims)``
        Reference and prediction, at least 2 frames and ``dims`` dimensions.
    dims : int
        How many leading coefficients to score.
    where : str
        What the error messages name.
    value_range : array ``(dims,)``, optional
        The normaliser of each coefficient.

    Returns
    -------
    float
        The mean over the coefficients of the normalised RMSE, in percent.

    Examples
    --------
    >>> import numpy as np
    >>> ref = np.zeros((10, 5))
    >>> round(nrmse(ref, ref + 0.1, value_range=np.full(5, 2.0)), 6)       # 0.1 off a range of 2: 5%
    5.0
    """
    a, b = _pair(ref, pred, dims, where)
    rng = a.max(0) - a.min(0) if value_range is None else np.asarray(value_range, dtype=np.float64)[:dims]
    if rng.shape != (dims,):
        raise VsynthError(f"{where}: value_range must have {dims} values, got {np.shape(value_range)}")
    e = np.sqrt((((a - b) / np.where(rng > 1e-12, rng, 1)) ** 2).mean(0))
    return float(100 * np.where(rng > 1e-12, e, 0.0).mean())


def gv(pred, dims: int = D, where: str = "utterance") -> float:
    """Eq. 11 for one utterance: the variance over the frames of each of the first ``dims`` coefficients of the
    prediction, averaged over the coefficients.

    Parameters
    ----------
    pred : array ``(n_frames, n_dims)``
        The prediction, with at least ``dims`` dimensions.
    dims : int
        How many leading coefficients.
    where : str
        What the error message names.

    Returns
    -------
    float
        The global variance.

    Examples
    --------
    >>> import numpy as np
    >>> gv(np.array([[0.] * 5, [2.] * 5]))            # each coefficient 1 away from its mean
    1.0
    """
    b = np.asarray(pred, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] < dims:
        raise VsynthError(f"{where}: prediction {b.shape} must be (n_frames, >= {dims})")
    b = b[:, :dims]
    return float(((b - b.mean(0)) ** 2).mean())


NRMSE_RANGES = ("set", "utterance")


def evaluate(refs, preds, dims: int = D, ids=None, nrmse_range="set") -> dict:
    """Per-utterance Corr / NRMSE / GV and their mean and sd over the set.

    Parameters
    ----------
    refs, preds : lists of arrays ``(n_frames_i, n_dims)``
    dims : int
        How many leading coefficients to score.
    ids : list of str, optional
        The utterances' names, for the result and the error messages (default: their positions).
    nrmse_range : "set", "utterance" or array ``(dims,)``
        NRMSE's normaliser (see the module docstring): each coefficient's range over these references (the
        default), each utterance's own, or a given range (e.g. a larger set's).

    Returns
    -------
    dict
        ``ids``; ``corr``, ``nrmse``, ``gv`` (per utterance, arrays); their ``*_mean`` and ``*_sd``;
        ``nrmse_pooled`` (Eq. 10 over all frames at once, with the same range) and ``nrmse_range`` (the
        range used, or ``"utterance"``).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 6, 50)[:, None]
    >>> refs = [np.hstack([np.sin(t * k) for k in range(1, 6)]) for _ in range(2)]
    >>> res = evaluate(refs, [r * 0.5 for r in refs])            # the right shape, half the size
    >>> round(res["corr_mean"], 3), bool(res["nrmse_mean"] > 0), bool(res["gv_mean"] < refs[0].var(0).mean())
    (1.0, True, True)
    """
    refs, preds = list(refs), list(preds)
    if len(refs) != len(preds) or not refs:
        raise VsynthError(f"need as many predictions as references (got {len(preds)} and {len(refs)})")
    ids = list(ids) if ids is not None else [str(k) for k in range(len(refs))]
    if isinstance(nrmse_range, str):
        if nrmse_range not in NRMSE_RANGES:
            raise VsynthError(f"nrmse_range must be one of {', '.join(NRMSE_RANGES)} or an array, got {nrmse_range!r}")
        rng = reference_range(refs, dims) if nrmse_range == "set" else None
    else:
        rng = np.asarray(nrmse_range, dtype=np.float64)
    rows = {"corr": [], "nrmse": [], "gv": []}
    sq, n = np.zeros(dims), 0
    for uid, a, b in zip(ids, refs, preds):
        rows["corr"].append(corr(a, b, dims, f"utterance {uid}"))
        rows["nrmse"].append(nrmse(a, b, dims, f"utterance {uid}", rng))
        rows["gv"].append(gv(b, dims, f"utterance {uid}"))
        if rng is not None:
            d = (np.asarray(a, dtype=np.float64)[:, :dims] - np.asarray(b, dtype=np.float64)[:, :dims])
            sq += (d ** 2).sum(0)
            n += len(d)
    out = {"ids": ids, **{k: np.array(v) for k, v in rows.items()}}
    if rng is not None:
        e = np.sqrt(sq / n) / np.where(rng > 1e-12, rng, 1)
        out["nrmse_pooled"] = float(100 * np.where(rng > 1e-12, e, 0.0).mean())
        out["nrmse_range"] = [float(x) for x in rng]
    else:
        out["nrmse_range"] = "utterance"
    for k in ("corr", "nrmse", "gv"):
        out[f"{k}_mean"] = float(np.mean(rows[k]))
        out[f"{k}_sd"] = float(np.std(rows[k], ddof=1)) if len(rows[k]) > 1 else 0.0
    return out


def format_row(result: dict) -> str:
    """``Corr 0.831 (0.051) | NRMSE 7.43 (1.20) | GV 992.1 (310)``, as the paper prints mean (sd).

    Parameters
    ----------
    result : dict
        With ``corr_mean``, ``corr_sd``, ``nrmse_mean``, ``nrmse_sd``, ``gv_mean`` and ``gv_sd`` (as from
        :func:`evaluate`).

    Returns
    -------
    str
        One line: Corr to 3 decimals, NRMSE to 2, GV to 4 significant digits (its sd to 3).

    Examples
    --------
    >>> format_row({"corr_mean": 0.8312, "corr_sd": 0.051, "nrmse_mean": 7.432, "nrmse_sd": 1.2,
    ...             "gv_mean": 992.1, "gv_sd": 310.4})
    'Corr 0.831 (0.051) | NRMSE 7.43 (1.20) | GV 992.1 (310)'
    """
    return (f"Corr {result['corr_mean']:.3f} ({result['corr_sd']:.3f}) | NRMSE {result['nrmse_mean']:.2f} "
            f"({result['nrmse_sd']:.2f}) | GV {result['gv_mean']:.4g} ({result['gv_sd']:.3g})")


def _scorer(name: str, sign: float, dims: int):
    def score(estimator, X, y):
        res = evaluate(list(y), estimator.predict(X), dims)
        return sign * res[f"{name}_mean"]
    score.__name__ = f"{name}_scorer"
    return score


def corr_scorer(dims: int = D):
    """scikit-learn scorer (``estimator, X, y -> float``, higher is better): mean Corr.

    Parameters
    ----------
    dims : int
        How many leading coefficients to score.

    Returns
    -------
    callable
        ``score(estimator, X, y)``: the mean Corr over utterances of ``y`` and ``estimator.predict(X)``.

    Examples
    --------
    >>> import numpy as np
    >>> class Echo:                                        # any object with predict(X)
    ...     def predict(self, X):
    ...         return X
    >>> y = [np.linspace(0, 1, 11)[:, None] * np.ones(5)]
    >>> round(corr_scorer()(Echo(), [y[0] + 0.1], y), 3)
    1.0
    """
    return _scorer("corr", 1.0, dims)


def nrmse_scorer(dims: int = D):
    """Negated mean NRMSE, so that higher is better as scikit-learn expects.

    Parameters
    ----------
    dims : int
        How many leading coefficients to score.

    Returns
    -------
    callable
        ``score(estimator, X, y)``: minus the mean NRMSE (percent, the set's range) of ``estimator.predict(X)``.

    Examples
    --------
    >>> import numpy as np
    >>> class Echo:
    ...     def predict(self, X):
    ...         return X
    >>> y = [np.linspace(0, 1, 11)[:, None] * np.ones(5)]
    >>> round(nrmse_scorer()(Echo(), [y[0] + 0.1], y), 3)     # 0.1 off a range of 1
    -10.0
    """
    return _scorer("nrmse", -1.0, dims)
