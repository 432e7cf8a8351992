"""Lip geometry from landmarks: the mouth's corners and its opening. Below the AAM, the corpora and the
lip-sync exports, which all measure the mouth the same way; it needs only a layout's ``outer_lip`` and
``inner_lip`` groups (``{name: (start, end)}`` into the points), not a particular point order."""

from __future__ import annotations

import numpy as np


def mouth_corners(landmarks: np.ndarray, groups: dict):
    """The outer and inner lip points and the mouth's corners of every frame.

    Parameters
    ----------
    landmarks : array ``(n_frames, n_points, 2)``
        Points as ``(x, y)``.
    groups : dict
        ``{name: (start, end)}`` slices into the points; ``outer_lip`` and ``inner_lip`` are used.

    Returns
    -------
    outer, inner : arrays ``(n_frames, n_outer, 2)`` and ``(n_frames, n_inner, 2)``, float64
        The two groups' points.
    left, right : arrays ``(n_frames, 2)``
        The leftmost and rightmost outer-lip points in the image (smallest and largest ``x``).

    Examples
    --------
    >>> import numpy as np
    >>> lm = np.array([[[0, 0], [2, -1], [4, 0], [2, 1], [1, 0], [2, -0.2], [3, 0], [2, 0.2]]])
    >>> outer, inner, left, right = mouth_corners(lm, {"outer_lip": (0, 4), "inner_lip": (4, 8)})
    >>> outer.shape, inner.shape, left.tolist(), right.tolist()
    ((1, 4, 2), (1, 4, 2), [[0.0, 0.0]], [[4.0, 0.0]])
    """
    o0, o1 = groups["outer_lip"]
    i0, i1 = groups["inner_lip"]
    outer = landmarks[:, o0:o1].astype(np.float64)
    inner = landmarks[:, i0:i1].astype(np.float64)
    rows = np.arange(len(landmarks))
    return outer, inner, outer[rows, outer[..., 0].argmin(1)], outer[rows, outer[..., 0].argmax(1)]


def lip_aperture(landmarks: np.ndarray, groups: dict) -> np.ndarray:
    """Inner-lip gap over mouth width, per frame, ``(n_frames,)``.

    The mouth axis runs through the leftmost and rightmost outer-lip points; the gap is the spread, across
    that axis, of the inner-lip points within the middle 40% of the mouth's width (0 where none is). It needs
    only the ``outer_lip`` and ``inner_lip`` groups, not a particular point order, so it serves every corpus.

    Parameters
    ----------
    landmarks : array ``(n_frames, n_points, 2)``
        Points as ``(x, y)``.
    groups : dict
        ``{name: (start, end)}`` slices into the points, with ``outer_lip`` and ``inner_lip``.

    Returns
    -------
    array ``(n_frames,)``, float64
        The gap over the width of each frame.

    Examples
    --------
    >>> import numpy as np
    >>> outer = [[0, 0], [2, -1], [4, 0], [2, 1]]                   # a mouth 4 wide
    >>> shut, open_ = [[1, 0], [2, -0.2], [3, 0], [2, 0.2]], [[1, 0], [2, -0.5], [3, 0], [2, 0.5]]
    >>> lm = np.array([outer + shut, outer + open_], dtype=float)
    >>> lip_aperture(lm, {"outer_lip": (0, 4), "inner_lip": (4, 8)}).round(3).tolist()   # gaps 0.4 and 1
    [0.1, 0.25]
    """
    _, inner, left, right = mouth_corners(landmarks, groups)
    axis = right - left
    width = np.linalg.norm(axis, axis=1)
    u = axis / np.maximum(width, 1e-9)[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], 1)
    rel = inner - left[:, None]
    along = (rel * u[:, None]).sum(-1) / np.maximum(width, 1e-9)[:, None]
    across = (rel * v[:, None]).sum(-1)
    central = np.abs(along - 0.5) <= 0.2
    hi = np.where(central, across, -np.inf).max(1)
    lo = np.where(central, across, np.inf).min(1)
    gap = np.where(central.any(1), hi - lo, 0.0)
    return gap / np.maximum(width, 1e-9)
