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

from common.errors import VsynthError

WINDOWS = (np.array([1.0]), np.array([-0.5, 0.0, 0.5]), np.array([1.0, -2.0, 1.0]))


def _columns(T: int) -> list[np.ndarray]:
    """For each window, the ``(T, taps)`` frame each tap reads (edges repeat the edge frame)."""
    t = np.arange(T)[:, None]
    return [np.clip(t + np.arange(len(w))[None, :] - len(w) // 2, 0, T - 1) for w in WINDOWS]


def window_matrix(T: int, sparse: bool = False):
    """The ``(3T, T)`` matrix ``W`` stacking the three windows, rows ordered frame by frame (static, delta,
    delta-delta of frame 0, then of frame 1, ...); edges repeat the edge frame. Dense, or a scipy CSR
    matrix with ``sparse``.

    Parameters
    ----------
    T : int
        Number of frames.
    sparse : bool
        Return a ``scipy.sparse.csr_matrix`` instead of a dense array.

    Returns
    -------
    ndarray or csr_matrix, shape ``(3 * T, T)``

    Examples
    --------
    >>> import numpy as np
    >>> window_matrix(3)[:3].tolist()                    # frame 0: static, delta, delta-delta
    [[1.0, 0.0, 0.0], [-0.5, 0.5, 0.0], [-1.0, 1.0, 0.0]]
    >>> x = np.array([0.0, 1.0, 4.0, 9.0])
    >>> bool(np.allclose((window_matrix(4) @ x).reshape(4, 3), deltas(x[:, None])))
    True
    """
    from scipy.sparse import coo_matrix

    rows, cols, vals = [], [], []
    for k, (win, c) in enumerate(zip(WINDOWS, _columns(T))):
        rows.append(np.repeat(3 * np.arange(T) + k, len(win)))
        cols.append(c.ravel())
        vals.append(np.tile(win, T))
    W = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * T, T)).tocsr()
    return W if sparse else W.toarray()


def deltas(x: np.ndarray) -> np.ndarray:
    """``[static, delta, delta-delta]`` ``(T, 3D)`` of a track ``(T, D)`` (edges repeat the edge frame).

    Parameters
    ----------
    x : array_like, shape ``(n_frames, n_dims)``

    Returns
    -------
    ndarray of float64, shape ``(n_frames, 3 * n_dims)``
        The statics, then all the deltas, then all the delta-deltas.

    Raises
    ------
    VsynthError
        If ``x`` is not two-dimensional or has no frames.

    Examples
    --------
    >>> deltas([[0.0], [1.0], [4.0]]).tolist()
    [[0.0, 0.5, 1.0], [1.0, 2.0, 2.0], [4.0, 1.5, -3.0]]
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or len(x) == 0:
        raise VsynthError(f"track must be (n_frames, n_dims), got {x.shape}")
    p = np.concatenate([x[:1], x, x[-1:]])
    d = 0.5 * (p[2:] - p[:-2])
    dd = p[2:] - 2 * p[1:-1] + p[:-2]
    return np.concatenate([x, d, dd], axis=1)


def _banded_systems(prec: np.ndarray, mu: np.ndarray):
    """``W^T P W`` of every dimension in upper banded form ``(3, T, D)`` and ``W^T P mu`` ``(T, D)``, with
    ``prec`` and ``mu`` ``(T, 3, D)`` (static, delta, delta-delta). Taps that land on the same frame at the
    edges add up, as in ``W``."""
    T, _, D = prec.shape
    ab = np.zeros((3, T, D))
    rhs = np.zeros((T, D))
    for k, (win, cols) in enumerate(zip(WINDOWS, _columns(T))):
        p = prec[:, k]
        for j1, w1 in enumerate(win):
            np.add.at(rhs, cols[:, j1], w1 * p * mu[:, k])
            for j2, w2 in enumerate(win):
                c1, c2 = cols[:, j1], cols[:, j2]
                upper = c2 >= c1
                np.add.at(ab, (2 - (c2 - c1)[upper], c2[upper]), w1 * w2 * p[upper])
    return ab, rhs


def _check(mu, var):
    mu, var = np.asarray(mu, dtype=np.float64), np.asarray(var, dtype=np.float64)
    if mu.shape != var.shape or mu.ndim != 2 or mu.shape[1] % 3:
        raise VsynthError(f"means {mu.shape} and variances {var.shape} must both be (T, 3 * D)")
    if np.any(var <= 0):
        raise VsynthError("variances must be positive")
    return mu, var


def mlpg(mu: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Static trajectory ``(T, D)`` from means and variances ``(T, 3D)`` of static, delta and delta-delta.

    Parameters
    ----------
    mu, var : array_like, shape ``(n_frames, 3 * n_dims)``
        Per-frame means and variances, laid out as :func:`deltas` lays out its output.

    Returns
    -------
    ndarray of float64, shape ``(n_frames, n_dims)``

    Raises
    ------
    VsynthError
        If the shapes differ or are not ``(n_frames, 3 * n_dims)``, or a variance is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.cumsum(np.random.default_rng(0).normal(size=(20, 2)), 0)
    >>> mu = deltas(x)                                  # means that are a trajectory's own windows ...
    >>> bool(np.allclose(mlpg(mu, np.ones_like(mu)), x))   # ... give that trajectory back
    True
    """
    mu, var = _check(mu, var)
    T, D3 = mu.shape
    D = D3 // 3
    ab, rhs = _banded_systems(1.0 / var.reshape(T, 3, D), mu.reshape(T, 3, D))
    out = np.empty((T, D))
    for d in range(D):
        out[:, d] = solveh_banded(ab[:, :, d], rhs[:, d])
    return out


def _objective_and_grad(c, mu, var, W, gv_mean, gv_var, omega):
    T, D = c.shape
    err = mu.reshape(T, 3, D) - (W @ c).reshape(T, 3, D)
    r = err / var.reshape(T, 3, D)
    m = c.mean(0)
    v = ((c - m) ** 2).mean(0)
    obj = -0.5 * float((r * err).sum()) - 0.5 * omega * float(((v - gv_mean) ** 2 / gv_var).sum())
    grad = W.T @ r.reshape(3 * T, D) - omega * ((v - gv_mean) / gv_var) * 2 * (c - m) / T
    return obj, grad


def mlpg_gv(mu, var, gv_mean, gv_var, omega: float = 1.0, n_iter: int = 30) -> np.ndarray:
    """MLPG with a global-variance term (see the module docstring); ``gv_mean`` and ``gv_var`` ``(D,)``.

    Starts from the MLPG trajectory with each dimension's variance scaled to ``gv_mean`` (Toda and Tokuda's
    initialisation), then climbs the combined objective by gradient steps with backtracking, so the
    objective never decreases.

    Parameters
    ----------
    mu, var : array_like, shape ``(n_frames, 3 * n_dims)``
        As :func:`mlpg` takes them.
    gv_mean, gv_var : array_like, shape ``(n_dims,)``
        Mean and variance of the per-utterance variance of each dimension (of the training tracks).
    omega : float
        Weight of the global-variance term.
    n_iter : int
        Most gradient steps taken (fewer where backtracking finds no step that does not lower the objective).

    Returns
    -------
    ndarray of float64, shape ``(n_frames, n_dims)``

    Examples
    --------
    >>> import numpy as np
    >>> x = np.cumsum(np.random.default_rng(0).normal(size=(20, 2)), 0)
    >>> mu = deltas(x)
    >>> c = mlpg_gv(mu, np.ones_like(mu), gv_mean=2 * x.var(0), gv_var=np.ones(2))
    >>> bool(np.all(c.var(0) > mlpg(mu, np.ones_like(mu)).var(0)))    # pulled towards the larger variance
    True
    """
    mu, var = _check(mu, var)
    gv_mean, gv_var = np.asarray(gv_mean, dtype=np.float64), np.asarray(gv_var, dtype=np.float64)
    c = mlpg(mu, var)
    m = c.mean(0)
    v = c.var(0)
    c = m + (c - m) * np.sqrt(np.where(v > 1e-12, gv_mean / np.maximum(v, 1e-12), 1.0))
    W = window_matrix(len(c), sparse=True)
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
    """The objective :func:`mlpg_gv` climbs, at trajectory ``c``.

    Parameters
    ----------
    c : array_like, shape ``(n_frames, n_dims)``
    mu, var, gv_mean, gv_var, omega
        As :func:`mlpg_gv` takes them.

    Returns
    -------
    float
        ``log N(W c; mu, U) + omega * log N(v(c); gv_mean, gv_var)`` without their constant terms.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.cumsum(np.random.default_rng(0).normal(size=(20, 2)), 0)
    >>> mu = deltas(x)
    >>> f = lambda c: gv_objective(c, mu, np.ones_like(mu), gv_mean=x.var(0), gv_var=np.ones(2))
    >>> abs(f(x)) < 1e-9, bool(f(0.5 * x) < f(x))                # both terms at their best at x itself
    (True, True)
    """
    c = np.asarray(c, dtype=np.float64)
    return _objective_and_grad(c, np.asarray(mu, float), np.asarray(var, float), window_matrix(len(c), sparse=True),
                               np.asarray(gv_mean, float), np.asarray(gv_var, float), omega)[0]
