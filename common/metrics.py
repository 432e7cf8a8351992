"""The paper's objective measures (its Eqs. 9-11) on the first ``D = 5`` AAM coefficients.

With ``a`` the reference and ``â`` the prediction of one utterance, ``N`` frames and ``D`` dimensions:

- ``Corr`` = mean over ``j`` of the Pearson correlation of ``a(j)`` and ``â(j)`` over the frames;
- ``NRMSE`` = mean over ``j`` of ``sqrt(mean_t ((a(j)_t - â(j)_t) / (max_t a(j) - min_t a(j)))^2)``, printed
  in percent (x 100) as the paper's tables do;
- ``GV`` = mean over ``t`` and ``j`` of ``(â(j)_t - mean_t â(j))^2``: the global variance of the prediction.

A dimension that is constant in the reference (or, for Corr, in the prediction) has no correlation: it
counts as 0, so a constant prediction scores Corr 0 and GV 0. Sets of utterances are summarised as
mean (sd) over utterances, as the paper's tables print them.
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
    a, b = _pair(ref, pred, dims, where)
    ac, bc = a - a.mean(0), b - b.mean(0)
    den = np.sqrt((ac ** 2).sum(0) * (bc ** 2).sum(0))
    r = np.where(den > 1e-12, (ac * bc).sum(0) / np.where(den > 1e-12, den, 1), 0.0)
    return float(r.mean())


def nrmse(ref, pred, dims: int = D, where: str = "utterance") -> float:
    """In percent."""
    a, b = _pair(ref, pred, dims, where)
    rng = a.max(0) - a.min(0)
    e = np.sqrt((((a - b) / np.where(rng > 1e-12, rng, 1)) ** 2).mean(0))
    return float(100 * np.where(rng > 1e-12, e, 0.0).mean())


def gv(pred, dims: int = D, where: str = "utterance") -> float:
    b = np.asarray(pred, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] < dims:
        raise VsynthError(f"{where}: prediction {b.shape} must be (n_frames, >= {dims})")
    b = b[:, :dims]
    return float(((b - b.mean(0)) ** 2).mean())


def evaluate(refs, preds, dims: int = D, ids=None) -> dict:
    """Per-utterance Corr / NRMSE / GV and their mean and sd over the set."""
    refs, preds = list(refs), list(preds)
    if len(refs) != len(preds) or not refs:
        raise VsynthError(f"need as many predictions as references (got {len(preds)} and {len(refs)})")
    ids = list(ids) if ids is not None else [str(k) for k in range(len(refs))]
    rows = {"corr": [], "nrmse": [], "gv": []}
    for uid, a, b in zip(ids, refs, preds):
        rows["corr"].append(corr(a, b, dims, f"utterance {uid}"))
        rows["nrmse"].append(nrmse(a, b, dims, f"utterance {uid}"))
        rows["gv"].append(gv(b, dims, f"utterance {uid}"))
    out = {"ids": ids, **{k: np.array(v) for k, v in rows.items()}}
    for k in ("corr", "nrmse", "gv"):
        out[f"{k}_mean"] = float(np.mean(rows[k]))
        out[f"{k}_sd"] = float(np.std(rows[k], ddof=1)) if len(rows[k]) > 1 else 0.0
    return out


def format_row(result: dict) -> str:
    """``Corr 0.83 (0.05) | NRMSE 7.43 (1.20) | GV 992 (310)``, as the paper prints mean (sd)."""
    return (f"Corr {result['corr_mean']:.3f} ({result['corr_sd']:.3f}) | NRMSE {result['nrmse_mean']:.2f} "
            f"({result['nrmse_sd']:.2f}) | GV {result['gv_mean']:.4g} ({result['gv_sd']:.3g})")


def _scorer(name: str, sign: float, dims: int):
    def score(estimator, X, y):
        res = evaluate(list(y), estimator.predict(X), dims)
        return sign * res[f"{name}_mean"]
    score.__name__ = f"{name}_scorer"
    return score


def corr_scorer(dims: int = D):
    """scikit-learn scorer (``estimator, X, y -> float``, higher is better): mean Corr."""
    return _scorer("corr", 1.0, dims)


def nrmse_scorer(dims: int = D):
    """Negated mean NRMSE, so that higher is better as scikit-learn expects."""
    return _scorer("nrmse", -1.0, dims)
