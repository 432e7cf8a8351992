"""Similarity transforms and generalised Procrustes alignment of 2-D landmark shapes."""

from __future__ import annotations

import numpy as np

from ..errors import VsynthError


def similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity ``dst ~ s * src @ R.T + t`` (Umeyama 1991) between ``(P, 2)`` point sets.

    ``R`` is a proper rotation (no reflection).

    Parameters
    ----------
    src, dst : arrays ``(n_points, 2)``
        Corresponding points.

    Returns
    -------
    s : float
        Scale.
    R : array ``(2, 2)``
        Rotation.
    t : array ``(2,)``
        Translation.

    Raises
    ------
    VsynthError
        If all points of ``src`` coincide.

    Examples
    --------
    >>> import numpy as np
    >>> src = np.array([[0., 0.], [1., 0.], [0., 1.]])
    >>> c, s_ = np.cos(np.pi / 6), np.sin(np.pi / 6)
    >>> dst = 2 * src @ np.array([[c, -s_], [s_, c]]).T + [1, -1]
    >>> s, R, t = similarity(src, dst)
    >>> round(s, 3), np.round(t, 3).tolist(), bool(np.allclose(apply(s, R, t, src), dst))
    (2.0, [1.0, -1.0], True)
    """
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    var = (a * a).sum()
    if var <= 1e-12:
        raise VsynthError("degenerate shape: all points coincide")
    u, sig, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    D = np.diag([1.0, d])
    R = u @ D @ vt
    s = float((sig * np.diag(D)).sum() / var)
    return s, R, mu_d - s * mu_s @ R.T


def apply(s: float, R: np.ndarray, t: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply the similarity ``(s, R, t)`` to points: ``s * pts @ R.T + t``.

    Parameters
    ----------
    s : float
    R : array ``(2, 2)``
    t : array ``(2,)``
    pts : array ``(n_points, 2)``

    Returns
    -------
    array ``(n_points, 2)``

    Examples
    --------
    >>> import numpy as np
    >>> apply(2.0, np.eye(2), np.array([1.0, 0.0]), np.array([[1.0, 1.0]])).tolist()
    [[3.0, 2.0]]
    """
    return s * pts @ R.T + t


def invert(s: float, R: np.ndarray, t: np.ndarray):
    """The inverse of the similarity ``(s, R, t)``.

    Parameters
    ----------
    s : float
    R : array ``(2, 2)``
    t : array ``(2,)``

    Returns
    -------
    tuple
        ``(1 / s, R.T, -(t @ R) / s)``, which :func:`apply` maps the transformed points back with.

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.array([[1.0, 2.0], [3.0, -1.0]])
    >>> s, R, t = 2.0, np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([1.0, 1.0])
    >>> bool(np.allclose(apply(*invert(s, R, t), apply(s, R, t, pts)), pts))
    True
    """
    return 1.0 / s, R.T, -(t @ R) / s


def similarity_batch(src: np.ndarray, dst: np.ndarray):
    """Per-frame similarities mapping ``src`` ``(N, P, 2)`` onto ``dst`` ``(P, 2)`` or ``(N, P, 2)``.

    Parameters
    ----------
    src : array ``(n_frames, n_points, 2)``
    dst : array ``(n_points, 2)`` or ``(n_frames, n_points, 2)``
        One target for every frame, or one per frame.

    Returns
    -------
    s : array ``(n_frames,)``
    R : array ``(n_frames, 2, 2)``
    t : array ``(n_frames, 2)``

    Raises
    ------
    VsynthError
        If all points of a frame of ``src`` coincide (the message names the first such frame).

    Examples
    --------
    >>> import numpy as np
    >>> shapes = np.random.default_rng(0).normal(size=(4, 5, 2))
    >>> s, R, t = similarity_batch(shapes, shapes[0])
    >>> s.shape, R.shape, t.shape, round(float(s[0]), 3)
    ((4,), (4, 2, 2), (4, 2), 1.0)
    """
    dst = np.broadcast_to(dst, src.shape)
    mu_s, mu_d = src.mean(1, keepdims=True), dst.mean(1, keepdims=True)
    a, b = src - mu_s, dst - mu_d
    var = (a * a).sum((1, 2))
    if np.any(var <= 1e-12):
        bad = int(np.flatnonzero(var <= 1e-12)[0])
        raise VsynthError(f"degenerate shape at frame {bad}: all points coincide")
    M = np.einsum("npi,npj->nij", b, a)
    u, sig, vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(u @ vt))
    D = np.zeros((len(src), 2, 2))
    D[:, 0, 0] = 1
    D[:, 1, 1] = d
    R = u @ D @ vt
    s = (sig * np.stack([np.ones(len(src)), d], 1)).sum(1) / var
    t = mu_d[:, 0] - s[:, None] * np.einsum("nj,nij->ni", mu_s[:, 0], R)
    return s, R, t


def apply_batch(s, R, t, pts):
    """Apply per-frame similarities to ``(N, P, 2)`` points.

    Parameters
    ----------
    s : array ``(n_frames,)``
    R : array ``(n_frames, 2, 2)``
    t : array ``(n_frames, 2)``
    pts : array ``(n_frames, n_points, 2)``

    Returns
    -------
    array ``(n_frames, n_points, 2)``

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.ones((2, 3, 2))
    >>> out = apply_batch(np.array([1.0, 2.0]), np.stack([np.eye(2)] * 2), np.zeros((2, 2)), pts)
    >>> out.shape, out[:, 0, 0].tolist()
    ((2, 3, 2), [1.0, 2.0])
    """
    return s[:, None, None] * np.einsum("npj,nij->npi", pts, R) + t[:, None, :]


def invert_batch(s, R, t):
    """The inverses of per-frame similarities (see :func:`invert`).

    Parameters
    ----------
    s : array ``(n_frames,)``
    R : array ``(n_frames, 2, 2)``
    t : array ``(n_frames, 2)``

    Returns
    -------
    s, R, t : arrays ``(n_frames,)``, ``(n_frames, 2, 2)``, ``(n_frames, 2)``

    Examples
    --------
    >>> import numpy as np
    >>> shapes = np.random.default_rng(0).normal(size=(4, 5, 2))
    >>> s, R, t = similarity_batch(shapes, shapes[0])
    >>> bool(np.allclose(apply_batch(*invert_batch(s, R, t), apply_batch(s, R, t, shapes)), shapes))
    True
    """
    Rt = np.transpose(R, (0, 2, 1))
    return 1.0 / s, Rt, -np.einsum("nj,nji->ni", t, R) / s[:, None]


def generalised_procrustes(shapes: np.ndarray, tol: float = 1e-7, max_iter: int = 100):
    """Generalised Procrustes analysis of ``(N, P, 2)`` shapes.

    Start from the first shape, centred and scaled to unit norm, as the mean; map every shape onto the current
    mean by its least-squares similarity, average them, centre the average, rotate it onto the previous mean
    (so the orientation stays fixed) and scale it to unit norm; repeat until the mean moves less than ``tol``
    or ``max_iter`` rounds have run.

    Parameters
    ----------
    shapes : array ``(n_shapes, n_points, 2)``
    tol : float
        Convergence threshold on the norm of the change of the mean.
    max_iter : int
        Most rounds.

    Returns
    -------
    mean : array ``(n_points, 2)``
        Centred, unit norm.
    transforms : tuple ``(s, R, t)``
        Arrays ``(n_shapes,)``, ``(n_shapes, 2, 2)``, ``(n_shapes, 2)`` mapping each input shape onto the mean
        frame (see :func:`similarity_batch`).

    Raises
    ------
    VsynthError
        If ``shapes`` is not ``(n, n_points, 2)``, holds NaN or inf, or a shape's points all coincide.

    Examples
    --------
    >>> import numpy as np
    >>> shapes = np.random.default_rng(0).normal(size=(4, 5, 2))
    >>> mean, (s, R, t) = generalised_procrustes(shapes)
    >>> mean.shape, round(float(np.linalg.norm(mean)), 3), bool(np.abs(mean.mean(0)).max() < 1e-9), s.shape
    ((5, 2), 1.0, True, (4,))
    """
    x = np.asarray(shapes, dtype=np.float64)
    if x.ndim != 3 or x.shape[2] != 2:
        raise VsynthError(f"shapes must be (n, n_points, 2), got {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x).all(axis=(1, 2)))[0])
        raise VsynthError(f"landmarks of frame {bad} contain NaN or inf")
    mean = x[0] - x[0].mean(0)
    norm = np.linalg.norm(mean)
    if norm < 1e-9:
        raise VsynthError("degenerate shape at frame 0: all points coincide")
    mean /= norm
    for _ in range(max_iter):
        s, R, t = similarity_batch(x, mean)
        aligned = apply_batch(s, R, t, x)
        new = aligned.mean(0)
        new -= new.mean(0)
        s0, R0, _ = similarity(new, mean)  # keep the mean's orientation fixed
        new = (new @ R0.T) / np.linalg.norm(new)
        if np.linalg.norm(new - mean) < tol:
            mean = new
            break
        mean = new
    return mean, similarity_batch(x, mean)
