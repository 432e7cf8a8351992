"""Dynamic features and maximum-likelihood parameter generation (MLPG; Tokuda et al. 2000).

Windows: static ``[1]``, delta ``[-0.5, 0, 0.5]``, delta-delta ``[1, -2, 1]`` (frames beyond the ends repeat
the edge frame). Given per-frame means ``mu`` ``(T, 3D)`` and variances ``var`` ``(T, 3D)`` of
``[static, delta, delta-delta]``, the static trajectory ``c`` of each dimension maximises
``N(W c; mu, U)``: ``c = (W^T U^-1 W)^-1 W^T U^-1 mu``. ``W^T U^-1 W`` is symmetric, positive definite and
banded (two diagonals either side for these windows), solved with ``scipy.linalg.solveh_banded`` in O(T).

Global-variance-aware generation (Toda and Tokuda 2007) maximises
``log N(W c; mu, U) + omega * log N(v(c); mu_v, var_v)`` with ``v(c)`` the per-dimension variance of ``c``
over the utterance, by gradient ascent from the MLPG solution (:func:`mlpg_gv`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solveh_banded

from .errors import VsynthError

WINDOWS = (np.array([1.0]), np.array([-0.5, 0.0, 0.5]), np.array([1.0, -2.0, 1.0]))


def window_matrix(T: int) -> np.ndarray:
    """The dense ``(3T, T)`` matrix ``W`` stacking the three windows, rows ordered frame by frame
    (static, delta, delta-delta of frame 0, then of frame 1, ...); edges repeat the edge frame."""
    W = np.zeros((3 * T, T))
    for t in range(T):
        for k, win in enumerate(WINDOWS):
            half = len(win) // 2
            for j, w in enumerate(win):
                W[3 * t + k, min(max(t + j - half, 0), T - 1)] += w
    return W


def deltas(x: np.ndarray) -> np.ndarray:
    """``[static, delta, delta-delta]`` ``(T, 3D)`` of a track ``(T, D)`` (edges repeat the edge frame)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or len(x) == 0:
        raise VsynthError(f"track must be (n_frames, n_dims), got {x.shape}")
    p = np.concatenate([x[:1], x, x[-1:]])
    d = 0.5 * (p[2:] - p[:-2])
    dd = p[2:] - 2 * p[1:-1] + p[:-2]
    return np.concatenate([x, d, dd], axis=1)


def _banded_system(prec: np.ndarray, mu: np.ndarray):
    """``W^T P W`` in upper banded form ``(3, T)`` and ``W^T P mu`` ``(T,)`` for one dimension, where
    ``prec`` and ``mu`` are ``(T, 3)`` (static, delta, delta-delta)."""
    T = len(prec)
    ab = np.zeros((3, T))
    rhs = np.zeros(T)
    for k, win in enumerate(WINDOWS):
        half = len(win) // 2
        for t in range(T):
            cols = [min(max(t + j - half, 0), T - 1) for j in range(len(win))]
            coef = {}
            for c, w in zip(cols, win):
                coef[c] = coef.get(c, 0.0) + w
            for c1, w1 in coef.items():
                rhs[c1] += w1 * prec[t, k] * mu[t, k]
                for c2, w2 in coef.items():
                    if c2 >= c1:
                        ab[2 - (c2 - c1), c2] += w1 * w2 * prec[t, k]
    return ab, rhs


def mlpg(mu: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Static trajectory ``(T, D)`` from means and variances ``(T, 3D)`` of static, delta and delta-delta."""
    mu, var = np.asarray(mu, dtype=np.float64), np.asarray(var, dtype=np.float64)
    if mu.shape != var.shape or mu.ndim != 2 or mu.shape[1] % 3:
        raise VsynthError(f"means {mu.shape} and variances {var.shape} must both be (T, 3 * D)")
    if np.any(var <= 0):
        raise VsynthError("variances must be positive")
    T, D3 = mu.shape
    D = D3 // 3
    out = np.empty((T, D))
    for d in range(D):
        cols = [d, D + d, 2 * D + d]
        ab, rhs = _banded_system(1.0 / var[:, cols], mu[:, cols])
        out[:, d] = solveh_banded(ab, rhs)
    return out


def _objective_and_grad(c, mu, var, W, gv_mean, gv_var, omega):
    T, D = c.shape
    obj, grad = 0.0, np.empty_like(c)
    for d in range(D):
        cols = [d, D + d, 2 * D + d]
        r = (mu[:, cols] - (W @ c[:, d]).reshape(T, 3)) / var[:, cols]
        obj += -0.5 * float((r * (mu[:, cols] - (W @ c[:, d]).reshape(T, 3))).sum())
        m = c[:, d].mean()
        v = float(((c[:, d] - m) ** 2).mean())
        obj += -0.5 * omega * (v - gv_mean[d]) ** 2 / gv_var[d]
        grad[:, d] = W.T @ r.ravel() - omega * (v - gv_mean[d]) / gv_var[d] * 2 * (c[:, d] - m) / T
    return obj, grad


def mlpg_gv(mu, var, gv_mean, gv_var, omega: float = 1.0, n_iter: int = 30) -> np.ndarray:
    """MLPG with a global-variance term (see the module docstring); ``gv_mean`` and ``gv_var`` ``(D,)``.

    Starts from the MLPG trajectory with each dimension's variance scaled to ``gv_mean`` (Toda and Tokuda's
    initialisation), then climbs the combined objective by gradient steps with backtracking, so the
    objective never decreases."""
    mu, var = np.asarray(mu, dtype=np.float64), np.asarray(var, dtype=np.float64)
    gv_mean, gv_var = np.asarray(gv_mean, dtype=np.float64), np.asarray(gv_var, dtype=np.float64)
    c = mlpg(mu, var)
    m = c.mean(0)
    v = c.var(0)
    c = m + (c - m) * np.sqrt(np.where(v > 1e-12, gv_mean / np.maximum(v, 1e-12), 1.0))
    W = window_matrix(len(c))
    obj, grad = _objective_and_grad(c, mu, var, W, gv_mean, gv_var, omega)
    step = 1.0 / (np.abs(grad).max() + 1e-12)
    for _ in range(n_iter):
        while step > 1e-12:
            trial = c + step * grad
            t_obj, t_grad = _objective_and_grad(trial, mu, var, W, gv_mean, gv_var, omega)
            if t_obj >= obj:
                c, obj, grad = trial, t_obj, t_grad
                step *= 1.5
                break
            step *= 0.5
        else:
            break
    return c


def gv_objective(c, mu, var, gv_mean, gv_var, omega: float = 1.0) -> float:
    """The objective :func:`mlpg_gv` climbs, at trajectory ``c``."""
    c = np.asarray(c, dtype=np.float64)
    return _objective_and_grad(c, np.asarray(mu, float), np.asarray(var, float), window_matrix(len(c)),
                               np.asarray(gv_mean, float), np.asarray(gv_var, float), omega)[0]
