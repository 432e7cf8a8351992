"""Lip-sync outputs that animation tools read: Rhubarb-style mouth cues and ARKit blendshape weights, from
the predicted geometry of the lips and jaw.

Geometry (:func:`geometry`). From landmarks ``(n_frames, n_points, 2)`` (a track's shapes in the AAM's
pose-free template frame) and the speaker's rest shape (the AAM's mean shape), every frame gets, with lengths
in units of the rest shape's mouth width W0: ``opening`` (inner-lip gap over the mouth width, as
:func:`common.lips.lip_aperture`), ``width`` (mouth width over W0), ``jaw`` (chin drop), ``upper_up``
and ``lower_down`` (outer upper lip raised, outer lower lip lowered; also per side), ``upper_thick`` and
``lower_thick`` (each lip's outer-to-inner height over its rest height: below 1 the lip is rolled in or
pressed), and ``corner_up`` / ``corner_out`` per side (smiling, stretching). Sides are the subject's: "left"
is the subject's left, the image's right. Nothing here depends on the order of a corpus's points, only on
its ``outer_lip``, ``inner_lip`` and ``jaw`` groups.

Mouth shapes (:func:`frame_shapes`, :func:`cues`). Rhubarb Lip Sync's nine (A-F, and the extended G, H, X),
chosen per frame in this order:

====== =========================================================== =============================
shape  Rhubarb's meaning                                            when (defaults of THRESHOLDS)
====== =========================================================== =============================
X      idle, mouth at rest                                          in a pause, lips not apart
G      upper teeth on the lower lip (F, V)                          lips together (opening < 0.035)
                                                                    and the lower lip rolled in
                                                                    (lower_thick < 0.65)
A      lips closed with pressure (P, B, M)                          lips together, not G
F      puckered lips (UW, OW, W)                                    width < 0.86
E      slightly rounded (AO, ER)                                    width < 0.94, opening < 0.13
D      wide open (AA)                                               opening >= 0.13
H      tongue raised behind the teeth (long L)                      an /l/ of 2+ frames, lips apart
C      open (EH, AE)                                                opening >= 0.075
B      slightly open, clenched teeth (most consonants, EE)          otherwise
====== =========================================================== =============================

H and X need the tongue and the pauses, which geometry does not show: they come from the utterance's phones.
A lip-sync system fitted with one (:mod:`common.lip_shapes`) decides A-G by a classifier learnt from a real face.
A pause of at least :data:`REST_PAUSE` (0.1 s) is X whatever the predicted lips do (a mapper's mouth drifts in
silence; a character's should be at rest), a shorter one only with the lips not apart (opening < 0.075). Hold rule:
a run of one shape shorter than ``min_cue`` (0.06 s) is merged into the neighbouring run nearer to it in openness,
except closures (A, G), which are kept (a bilabial that the mouth never closes for looks wrong, however short).

File layouts (Rhubarb's cue files, blendshape CSV and JSON, Live Link Face): :mod:`common.lipsync_files`.

Blendshapes (:func:`blendshapes`): ARKit's names, each weight in [0, 1], from the geometry (see
:data:`BLENDSHAPES` for the formula of each).
"""

from __future__ import annotations

import numpy as np

from .errors import VsynthError

SHAPES = "ABCDEFGHX"
BASIC = {"G": "A", "H": "C", "X": "A"}
"""Rhubarb's fallback of each extended shape for a rig without it."""
REST_PAUSE = 0.1
"""Seconds of pause from which the mouth is at rest (X), whatever the predicted lips do."""
THRESHOLDS = {"closed": 0.035, "open": 0.075, "wide": 0.13, "round": 0.94, "pucker": 0.86, "tucked": 0.65}
OPENNESS = {"X": 0, "A": 0, "G": 0, "B": 1, "H": 2, "F": 1, "E": 2, "C": 2, "D": 3}


class LipSyncError(VsynthError):
    """Input the lip-sync exports cannot use (a :class:`common.errors.VsynthError`, so a ``ValueError``).

    Examples
    --------
    >>> issubclass(LipSyncError, ValueError)
    True
    """


# --- geometry ---------------------------------------------------------------------------------------------

def _band(pts, left, right, frac=0.2):
    """Points within the middle ``2 frac`` of the mouth's width: ``(n, P)`` mask."""
    axis = right - left
    w = np.maximum(np.linalg.norm(axis, axis=1), 1e-9)
    along = ((pts - left[:, None]) * (axis / w[:, None])[:, None]).sum(-1) / w[:, None]
    return np.abs(along - 0.5) <= frac, along


def _measures(lm: np.ndarray, groups: dict) -> dict:
    from .lips import mouth_corners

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
    from .lips import lip_aperture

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


# --- mouth shapes ------------------------------------------------------------------------------------------

def frame_shapes(g: dict, phones: list[str] | None = None, thresholds: dict | None = None,
                 fps: float | None = None, lips=None) -> list[str]:
    """The Rhubarb shape of every frame (see the module docstring and :func:`shape_of`).

    Parameters
    ----------
    g : dict, :func:`geometry`'s output (``opening``, ``width`` and ``lower_thick`` are used)
    phones : list of str, optional, each frame's phone for X (:data:`PAUSES`) and H (runs of ``l``); None: neither
    thresholds : dict, optional, values that replace those of :data:`THRESHOLDS`
    fps : float, optional; with it (and ``phones``) a pause of :data:`REST_PAUSE` or more is X whatever the lips do
    lips : sequence of str, optional, each frame's lip shape from :mod:`common.lip_shapes` (``shape_of``'s ``lip``)

    Returns
    -------
    list of str, one of ``ABCDEFGHX`` per frame

    Examples
    --------
    >>> g = {"opening": [0.0, 0.05, 0.05, 0.05, 0.2], "width": [1.0] * 5, "lower_thick": [1.0] * 5}
    >>> frame_shapes(g), frame_shapes(g, ["sil", "sil", "l", "l", "aa"]), frame_shapes(g, ["sil"] * 5, fps=50)
    (['A', 'B', 'B', 'B', 'D'], ['X', 'X', 'H', 'H', 'D'], ['X', 'X', 'X', 'X', 'X'])
    """
    t = {**THRESHOLDS, **(thresholds or {})}
    n = len(g["opening"])
    l_run = _runs_of(phones, "l") if phones is not None else np.zeros(n, int)
    pause_run = _pause_runs(phones) if phones is not None else np.zeros(n, int)
    long_pause = pause_run >= (REST_PAUSE * fps - 1e-9) if fps else np.zeros(n, bool)
    return [shape_of(g["opening"][k], g["width"][k], g["lower_thick"][k], bool(long_pause[k]), pause_run[k] > 0,
                     int(l_run[k]), t, None if lips is None else str(lips[k])) for k in range(n)]


def shape_of(opening: float, width: float, lower_thick: float, long_pause: bool = False, pause: bool = False,
             l_run: int = 0, thresholds: dict | None = None, lip: str | None = None) -> str:
    """One frame's Rhubarb shape (the table of the module docstring).

    Parameters
    ----------
    opening, width, lower_thick : float, the frame's geometry (:func:`geometry`)
    long_pause, pause : bool
        Whether it is in a pause of at least :data:`REST_PAUSE` (X), of any length (X if opening < ``open``).
    l_run : int, the length of the /l/ run it is in (0 outside one); 2 or more can make it H
    thresholds : dict, optional, all six keys of :data:`THRESHOLDS` (the default), not merged with it
    lip : str, optional, the lips' shape (A-G) from :mod:`common.lip_shapes`, not the thresholds' (X, H the rules')

    Returns
    -------
    str, one of ``ABCDEFGHX``

    Examples
    --------
    >>> [shape_of(o, 1.0, 1.0) for o in (0.0, 0.05, 0.1, 0.2)], shape_of(0.1, 0.8, 1.0), shape_of(0.0, 1.0, 0.5)
    (['A', 'B', 'C', 'D'], 'F', 'G')
    >>> shape_of(0.05, 1.0, 1.0, lip="A"), shape_of(0.05, 1.0, 1.0, l_run=3, lip="C")
    ('A', 'H')
    """
    t = thresholds if thresholds is not None else THRESHOLDS
    if long_pause or (pause and opening < t["open"]):
        return "X"
    if lip is None:
        lip = _lips_of(opening, width, lower_thick, t)
    return "H" if lip in "BC" and l_run >= 2 else lip        # an /l/ with the lips apart, not rounded or wide


def _lips_of(opening: float, width: float, lower_thick: float, t: dict) -> str:
    """The thresholds' A-G decision (the module docstring's table without X and H)."""
    if opening < t["closed"]:
        return "G" if lower_thick < t["tucked"] else "A"
    if width < t["pucker"]:
        return "F"
    if width < t["round"] and opening < t["wide"]:
        return "E"
    if opening >= t["wide"]:
        return "D"
    return "C" if opening >= t["open"] else "B"


PAUSES = ("sil", "sp")


def _pause_runs(phones) -> np.ndarray:
    """Per frame, the length of the run of pause phones (:data:`PAUSES`) it is in, 0 in speech."""
    return _runs_of(["pause" if p in PAUSES else "speech" for p in phones], "pause")


def long_pauses(phones, fps: float, min_pause: float = REST_PAUSE) -> np.ndarray:
    """Per frame, whether it is in a pause of at least ``min_pause`` seconds: the frames :func:`frame_shapes`
    makes X whatever the lips do.

    Parameters
    ----------
    phones : list of str, each frame's phone; ``sil`` and ``sp`` (:data:`PAUSES`) are pauses
    fps : float
    min_pause : float, seconds (default :data:`REST_PAUSE`)

    Returns
    -------
    array ``(n_frames,)``, bool

    Examples
    --------
    >>> long_pauses(["sil"] * 5 + ["aa"] * 3 + ["sp"] * 2, fps=50).tolist()      # 0.1 s, then 0.04 s
    [True, True, True, True, True, False, False, False, False, False]
    """
    return _pause_runs(phones) >= (min_pause * fps - 1e-9)


def _runs_of(labels, value) -> np.ndarray:
    """For each position, the length of the run of ``value`` it is in (0 if it is not ``value``)."""
    out = np.zeros(len(labels), int)
    for label, a, b in _runs(labels):
        if label == value:
            out[a:b] = b - a
    return out


def _runs(labels):
    runs, k = [], 0
    while k < len(labels):
        j = k
        while j < len(labels) and labels[j] == labels[k]:
            j += 1
        runs.append([labels[k], k, j])
        k = j
    return runs


def cues(shapes: list[str], fps: float, min_cue: float = 0.06) -> list[tuple[float, float, str]]:
    """Frame shapes -> ``(start s, end s, shape)`` cues with the hold rule (see the module docstring): a run
    shorter than ``min_cue`` that is no closure (A, G) joins the neighbour nearer to it in :data:`OPENNESS` (on a
    tie the longer, then the earlier), one at a time from the start, until every short run left is a closure.

    Parameters
    ----------
    shapes : list of str, one shape per frame (:func:`frame_shapes`)
    fps : float, frame k starts at ``k / fps``
    min_cue : float, seconds: the shortest run kept as it is

    Returns
    -------
    list of ``(start, end, shape)``, each cue ending where the next starts, the last at ``len(shapes) / fps``

    Examples
    --------
    >>> cues(list("AAABCCCCX"), fps=50, min_cue=0.04)           # B and X last one frame: merged
    [(0.0, 0.06, 'A'), (0.06, 0.18, 'C')]
    """
    if not shapes:
        return []
    min_frames = max(1, int(np.ceil(min_cue * fps - 1e-9)))
    runs = _runs(list(shapes))
    changed = True
    while changed and len(runs) > 1:
        changed = False
        for i, (s, a, b) in enumerate(runs):
            if b - a >= min_frames or s in ("A", "G"):
                continue
            nbrs = [j for j in (i - 1, i + 1) if 0 <= j < len(runs)]
            j = min(nbrs, key=lambda j: (abs(OPENNESS[runs[j][0]] - OPENNESS[s]), -(runs[j][2] - runs[j][1])))
            if j < i:
                runs[j][2] = b
            else:
                runs[j][1] = a
            del runs[i]
            merged = []
            for r in runs:
                if merged and merged[-1][0] == r[0]:
                    merged[-1][2] = r[2]
                else:
                    merged.append(r)
            runs = merged
            changed = True
            break
    return [(a / fps, b / fps, s) for s, a, b in runs]


# --- the rig's shapes -----------------------------------------------------------------------------------------

def check_shapes(shapes: str) -> str:
    """``shapes``, the extended shapes a rig has (Rhubarb's ``--extendedShapes``: any of G, H, X), checked.

    Parameters
    ----------
    shapes : str, any of ``G``, ``H``, ``X`` (``""``: the six basic shapes only)

    Returns
    -------
    str, ``shapes`` unchanged

    Raises
    ------
    LipSyncError
        Naming the first (in sorted order) character that is not G, H or X.

    Examples
    --------
    >>> check_shapes("GX"), check_shapes("")
    ('GX', '')
    """
    bad = sorted(set(shapes) - set("GHX"))
    if bad:
        raise LipSyncError(f"{bad[0]} is not a valid extended shape (G, H and X are)")
    return shapes


def rig_shape(shape: str, shapes: str = "GHX") -> str:
    """The shape a rig with the extended ``shapes`` shows for ``shape``: itself, or its fallback (:data:`BASIC`).

    Parameters
    ----------
    shape : str, one of ``ABCDEFGHX``
    shapes : str, the rig's extended shapes (not checked here: :func:`check_shapes`)

    Returns
    -------
    str

    Examples
    --------
    >>> [rig_shape(s, "") for s in "GHXA"], rig_shape("H", "GHX")       # a six-drawing rig, and a full one
    (['A', 'C', 'A', 'A'], 'H')
    """
    return shape if shape in "ABCDEF" or shape in shapes else BASIC.get(shape, shape)


def limit_shapes(cue_list, shapes: str = "GHX"):
    """Cues with each extended shape outside ``shapes`` replaced by its fallback (:data:`BASIC`), and
    neighbouring cues of one shape joined (from the first one's start to the last one's end).

    Parameters
    ----------
    cue_list : list of ``(start, end, shape)``
    shapes : str, the rig's extended shapes; an invalid one raises :class:`LipSyncError` (:func:`check_shapes`)

    Returns
    -------
    list of ``(start, end, shape)``

    Examples
    --------
    >>> limit_shapes([(0.0, 0.1, "X"), (0.1, 0.2, "A"), (0.2, 0.3, "H")], shapes="")
    [(0.0, 0.2, 'A'), (0.2, 0.3, 'C')]
    """
    check_shapes(shapes)
    out = []
    for a, b, s in cue_list:
        s = rig_shape(s, shapes)
        if out and out[-1][2] == s:
            out[-1] = (out[-1][0], b, s)
        else:
            out.append((a, b, s))
    return out


def clip_cues(cue_list, duration: float):
    """Cues within ``[0, duration]``: none starts at or after it, the last one ends at it (cut or lengthened).

    Parameters
    ----------
    cue_list : list of ``(start, end, shape)``
    duration : float, seconds

    Returns
    -------
    list of ``(start, end, shape)``, empty if no cue starts before ``duration``

    Examples
    --------
    >>> c = [(0.0, 0.2, "A"), (0.2, 0.5, "C"), (0.5, 0.7, "X")]
    >>> clip_cues(c, 0.4), clip_cues(c, 1.0)[-1]
    ([(0.0, 0.2, 'A'), (0.2, 0.4, 'C')], (0.5, 1.0, 'X'))
    """
    out = [(a, min(b, duration), s) for a, b, s in cue_list if a < duration - 1e-9]
    if out and out[-1][1] < duration:
        out[-1] = (out[-1][0], duration, out[-1][2])
    return out


# --- blendshapes ----------------------------------------------------------------------------------------------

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
    >>> def mouth(gap, w=40.0, lo=8.0):     # as in geometry's example
    ...     outer = [[0, 0], [w/4, -8], [w/2, -8], [3*w/4, -8], [w, 0], [3*w/4, lo], [w/2, lo], [w/4, lo]]
    ...     return np.array(outer + [[w/5, 0], [w/2, -gap/2], [4*w/5, 0], [w/2, gap/2]], dtype=float)
    >>> lm = np.stack([mouth(1.0), mouth(8.0, lo=12.0), mouth(1.0, w=32.0)])     # rest, open, narrow
    >>> w = blendshapes(geometry(lm, {"outer_lip": (0, 8), "inner_lip": (8, 12)}, rest=lm[0]))
    >>> [w[k].astype(float).round(2).tolist() for k in ("jawOpen", "mouthPucker", "mouthFunnel")]
    [[0.0, 0.5, 0.0], [0.0, 0.0, 0.69], [0.0, 0.0, 0.31]]
    """
    return {name: f(g).astype(np.float32) for name, f in BLENDSHAPES.items()}
