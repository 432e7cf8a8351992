"""Similarity transforms and generalised Procrustes alignment of 2-D landmark shapes."""

from __future__ import annotations

import numpy as np

from ..errors import VsynthError


def similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity ``dst ~ s * src @ R.T + t`` (Umeyama 1991) between ``(P, 2)`` point sets.

    Returns ``(s, R, t)``; ``R`` is a proper rotation (no reflection).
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
    return s * pts @ R.T + t


def invert(s: float, R: np.ndarray, t: np.ndarray):
    return 1.0 / s, R.T, -(t @ R) / s


def similarity_batch(src: np.ndarray, dst: np.ndarray):
    """Per-frame similarities mapping ``src`` ``(N, P, 2)`` onto ``dst`` ``(P, 2)`` or ``(N, P, 2)``.

    Returns ``s (N,), R (N, 2, 2), t (N, 2)``.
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
    """Apply per-frame similarities to ``(N, P, 2)`` points."""
    return s[:, None, None] * np.einsum("npj,nij->npi", pts, R) + t[:, None, :]


def invert_batch(s, R, t):
    Rt = np.transpose(R, (0, 2, 1))
    return 1.0 / s, Rt, -np.einsum("nj,nji->ni", t, R) / s[:, None]


def generalised_procrustes(shapes: np.ndarray, tol: float = 1e-7, max_iter: int = 100):
    """Generalised Procrustes analysis of ``(N, P, 2)`` shapes.

    Centre and scale every shape to unit norm, rotate each onto the current mean, recompute and renormalise
    the mean, repeat until it moves less than ``tol``.

    Returns
    -------
    mean : (P, 2), centred, unit norm
    transforms : (s, R, t) arrays mapping each input shape onto the mean frame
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
