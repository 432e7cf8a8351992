"""ARKit blendshape weights from the mouth's geometry (:mod:`common.lipsync.geometry`): each weight in [0,
1], a change from the rest pose in units of the rest mouth's width (see :data:`BLENDSHAPES` for the formula
of each), so every weight is 0 at rest.
"""

from __future__ import annotations

import numpy as np

from common.lipsync.shapes import THRESHOLDS


def _u(x, scale):
    return np.clip(np.asarray(x, dtype=np.float64) / scale, 0.0, 1.0)


def _closed(g):
    """How closed the lips are: 1 when the inner lips meet, 0 from the ``closed`` threshold's opening up."""
    return 1.0 - _u(g["opening"], THRESHOLDS["closed"])


BLENDSHAPES = {
    "jawOpen": lambda g: _u(g["jaw"], 0.2),
    # ARKit's mouthClose closes the lips against an open jaw: the jaw's drop where the lips are shut
    "mouthClose": lambda g: _u(g["jaw"], 0.2) * _closed(g),
    "mouthFunnel": lambda g: _u(1 - g["width"], 0.2) * _u(g["opening"], 0.1),
    "mouthPucker": lambda g: _u(1 - g["width"], 0.2) * (1 - _u(g["opening"], 0.1)),
    # the lips pressed together: shut and thinner than at rest (/p b m/)
    "mouthPressLeft": lambda g: _closed(g) * _u(1 - (g["upper_thick"] + g["lower_thick"]) / 2, 0.3),
    "mouthPressRight": lambda g: _closed(g) * _u(1 - (g["upper_thick"] + g["lower_thick"]) / 2, 0.3),
    "mouthSmileLeft": lambda g: _u(g["corner_up_left"], 0.06),
    "mouthSmileRight": lambda g: _u(g["corner_up_right"], 0.06),
    "mouthStretchLeft": lambda g: _u(g["corner_out_left"], 0.08),
    "mouthStretchRight": lambda g: _u(g["corner_out_right"], 0.08),
    "mouthRollLower": lambda g: _u(1 - g["lower_thick"], 0.6),
    "mouthRollUpper": lambda g: _u(1 - g["upper_thick"], 0.6),
    "mouthLowerDownLeft": lambda g: _u(g["lower_down_left"] - 0.5 * g["jaw"], 0.12),
    "mouthLowerDownRight": lambda g: _u(g["lower_down_right"] - 0.5 * g["jaw"], 0.12),
    "mouthUpperUpLeft": lambda g: _u(g["upper_up_left"], 0.06),
    "mouthUpperUpRight": lambda g: _u(g["upper_up_right"], 0.06),
}
"""ARKit blendshape -> its weight from the geometry: a change from the rest pose in W0 units (the rest
pose's mouth width) over the change that makes it 1, clipped to [0, 1] (the jaw fully open at a drop of
0.2 W0, ...). With the geometry measured against the rest pose (:func:`geometry`'s ``rest``: for a trained
system, its own prediction for a pause, :func:`reports.lipsync.rest_pose`) every weight is 0 at rest."""

def blendshapes(g: dict) -> dict[str, np.ndarray]:
    """ARKit blendshape weights per frame, each in [0, 1] (:data:`BLENDSHAPES`).

    Parameters
    ----------
    g : dict, :func:`geometry`'s output ``{name: (n_frames,)}``

    Returns
    -------
    dict ``{ARKit name: (n_frames,) float32}``, the names of :data:`BLENDSHAPES` in its order

    Examples
    --------
    >>> import numpy as np
    >>> from common.lipsync.geometry import geometry
    >>> def mouth(gap, w=40.0, lo=8.0):     # as in geometry's example
    ...     outer = [[0, 0], [w/4, -8], [w/2, -8], [3*w/4, -8], [w, 0], [3*w/4, lo], [w/2, lo], [w/4, lo]]
    ...     return np.array(outer + [[w/5, 0], [w/2, -gap/2], [4*w/5, 0], [w/2, gap/2]], dtype=float)
    >>> lm = np.stack([mouth(1.0), mouth(8.0, lo=12.0), mouth(1.0, w=32.0)])     # rest, open, narrow
    >>> w = blendshapes(geometry(lm, {"outer_lip": (0, 8), "inner_lip": (8, 12)}, rest=lm[0]))
    >>> [w[k].astype(float).round(2).tolist() for k in ("jawOpen", "mouthPucker", "mouthFunnel")]
    [[0.0, 0.5, 0.0], [0.0, 0.0, 0.69], [0.0, 0.0, 0.31]]
    """
    return {name: f(g).astype(np.float32) for name, f in BLENDSHAPES.items()}
