"""Lip and jaw geometry from landmarks: the mouth's corners and opening (what the AAM, the corpora and the
lip-sync outputs all measure the same way) and the per-frame measures the mouth shapes and blendshapes are
read from. Only a layout's ``outer_lip``, ``inner_lip`` (and ``jaw``) groups are used (``{name: (start,
end)}`` slices into the points), never a particular point order.

:func:`geometry`: from landmarks ``(n_frames, n_points, 2)`` (a track's shapes in the AAM's pose-free template
frame) and the speaker's rest shape, every frame gets, with lengths in units of the rest shape's mouth width
W0: ``opening`` (inner-lip gap over the mouth width, as :func:`lip_aperture`), ``width`` (mouth width over
W0), ``jaw`` (chin drop), ``upper_up`` and ``lower_down`` (outer upper lip raised, outer lower lip lowered;
also per side), ``upper_thick`` and ``lower_thick`` (each lip's outer-to-inner height over its rest height:
below 1 the lip is rolled in or pressed), and ``corner_up`` / ``corner_out`` per side (smiling, stretching).
Sides are the subject's: "left" is the subject's left, the image's right.
"""

from __future__ import annotations

import numpy as np

from common.errors import LipSyncError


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


def _band(pts, left, right, frac=0.2):
    """Points within the middle ``2 frac`` of the mouth's width: ``(n, P)`` mask."""
    axis = right - left
    w = np.maximum(np.linalg.norm(axis, axis=1), 1e-9)
    along = ((pts - left[:, None]) * (axis / w[:, None])[:, None]).sum(-1) / w[:, None]
    return np.abs(along - 0.5) <= frac, along


def _measures(lm: np.ndarray, groups: dict) -> dict:
    outer, inner, left, right = mouth_corners(lm, groups)       # image left = the subject's right
    mid = (left + right) / 2
    band_o, along_o = _band(outer, left, right)
    band_i, _ = _band(inner, left, right)
    above_o, above_i = outer[..., 1] < mid[:, None, 1], inner[..., 1] < mid[:, None, 1]

    def top(pts, mask, sign=1):   # the highest (least y) point of the mask (sign -1: the lowest); NaN if empty
        y = sign * np.where(mask, sign * pts[..., 1], np.inf).min(1)
        return np.where(np.isfinite(y), y, np.nan)

    m = {"width": np.linalg.norm(right - left, axis=1), "mid_y": mid[:, 1], "right_corner": left,
         "left_corner": right, "upper_outer": top(outer, band_o & above_o),
         "lower_outer": top(outer, band_o & ~above_o, -1),
         "upper_inner": top(inner, band_i & above_i), "lower_inner": top(inner, band_i & ~above_i, -1)}
    for side, sel in (("right", along_o < 0.4), ("left", along_o > 0.6)):
        m[f"upper_{side}"] = top(outer, sel & above_o)
        m[f"lower_{side}"] = top(outer, sel & ~above_o, -1)
    m["chin"] = lm[:, slice(*groups["jaw"]), 1].max(1) if "jaw" in groups else m["lower_outer"]
    for k, v in m.items():
        if v.ndim == 1:
            m[k] = np.where(np.isfinite(v), v, m["mid_y"])
    return m


def geometry(landmarks: np.ndarray, groups: dict, rest: np.ndarray) -> dict:
    """Per-frame mouth geometry ``{name: (n_frames,)}`` (see the module docstring).

    Parameters
    ----------
    landmarks : array ``(n_frames, n_points, 2)``, points as ``(x, y)``, y down
    groups : dict
        ``{name: (start, end)}`` slices: ``outer_lip``, ``inner_lip``, and ``jaw`` (else the chin is the lower lip).
    rest : array ``(n_points, 2)``, the rest shape in the coordinates and layout of ``landmarks`` (width W0)

    Returns
    -------
    dict of arrays ``(n_frames,)``, float64: the module docstring's measures (``upper_up_left``, ...)

    Raises
    ------
    LipSyncError
        If ``groups`` has no ``outer_lip`` or no ``inner_lip``.

    Examples
    --------
    >>> import numpy as np
    >>> def mouth(gap, w=40.0, lo=8.0):     # outer lip: 2 corners, 3 points above, 3 below; inner lip: 4
    ...     outer = [[0, 0], [w/4, -8], [w/2, -8], [3*w/4, -8], [w, 0], [3*w/4, lo], [w/2, lo], [w/4, lo]]
    ...     return np.array(outer + [[w/5, 0], [w/2, -gap/2], [4*w/5, 0], [w/2, gap/2]], dtype=float)
    >>> groups, rest = {"outer_lip": (0, 8), "inner_lip": (8, 12)}, mouth(1.0)
    >>> g = geometry(np.stack([rest, mouth(8.0, lo=12.0), mouth(1.0, w=32.0)]), groups, rest)  # open, narrow
    >>> [g[k].round(3).tolist() for k in ("opening", "width", "lower_down")]
    [[0.025, 0.2, 0.031], [1.0, 1.0, 0.8], [0.0, 0.1, 0.0]]
    """
    for need in ("outer_lip", "inner_lip"):
        if need not in groups:
            raise LipSyncError(f"mouth geometry needs the {need} landmark group; the layout has {sorted(groups)}")
    lm = np.asarray(landmarks, dtype=np.float64)
    m, r = _measures(lm, groups), _measures(np.asarray(rest, dtype=np.float64)[None], groups)
    W0 = float(r["width"][0])
    g = {"opening": lip_aperture(lm, groups), "width": m["width"] / W0,
         "jaw": (m["chin"] - r["chin"][0]) / W0,
         "upper_up": (r["upper_outer"][0] - m["upper_outer"]) / W0,
         "lower_down": (m["lower_outer"] - r["lower_outer"][0]) / W0,
         "upper_thick": (m["upper_inner"] - m["upper_outer"]) / max(r["upper_inner"][0] - r["upper_outer"][0], 1e-9),
         "lower_thick": (m["lower_outer"] - m["lower_inner"]) / max(r["lower_outer"][0] - r["lower_inner"][0], 1e-9)}
    for side, sign in (("left", 1), ("right", -1)):
        g[f"upper_up_{side}"] = (r[f"upper_{side}"][0] - m[f"upper_{side}"]) / W0
        g[f"lower_down_{side}"] = (m[f"lower_{side}"] - r[f"lower_{side}"][0]) / W0
        corner, corner0 = m[f"{side}_corner"], r[f"{side}_corner"][0]
        # the corner's height over the upper lip (which moves least in speech): a smile raises it
        g[f"corner_up_{side}"] = ((corner0[1] - r["upper_outer"][0]) - (corner[:, 1] - m["upper_outer"])) / W0
        g[f"corner_out_{side}"] = sign * ((corner[:, 0] - (m["left_corner"][:, 0] + m["right_corner"][:, 0]) / 2)
                                          - (corner0[0] - (r["left_corner"][0, 0] + r["right_corner"][0, 0]) / 2)) / W0
    return g
