"""Rhubarb Lip Sync's mouth shapes, per frame and as timed cues, from the mouth's geometry
(:mod:`common.lipsync.geometry`).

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
A lip-sync system fitted with one (:mod:`common.lipsync.classifier`) decides A-G by a classifier learnt from a
real face. Where the phones are known (a transcript aligned, or phones recognised), the phones whose shape is
not in doubt give it whatever the lips were predicted to do (:data:`RULES`, with ``rules=True``: A on m, b, p,
G on f, v, F on w, uw, ow, as Rhubarb's animation rules give them): a mapper trained on squared error
predicts the mean mouth around a bilabial, which never quite closes, and animators judge lip-sync by its
closures first. Where they disagree the order is: X in a long pause, then the phone rule, then the
classifier (or the thresholds); H only over an /l/ with the lips apart. The motion model keeps the rest:
the timing and opening of every other shape, and the co-articulation between them. A pause of at least
:data:`REST_PAUSE` (0.1 s) is X whatever the predicted lips do (a mapper's mouth drifts in silence; a
character's should be at rest), a shorter one only with the lips not apart (opening < 0.075).

Hold rule: a run of one shape shorter than ``min_cue`` (0.06 s) is merged into the neighbouring run nearer
to it in openness, except closures (A, G) and the shapes the phone rules give, which are kept (a bilabial
that the mouth never closes for looks wrong, however short) and held at least 30 ms (taken from the release
after them first).

A rig's shapes (:func:`check_shapes`, :func:`rig_shape`, :func:`limit_shapes`): the extended shapes a rig
lacks take Rhubarb's fallbacks (:data:`BASIC`). File layouts: :mod:`common.lipsync.exporters`.
"""

from __future__ import annotations

import numpy as np

from common.errors import LipSyncError

SHAPES = "ABCDEFGHX"
BASIC = {"G": "A", "H": "C", "X": "A"}
"""Rhubarb's fallback of each extended shape for a rig without it."""
REST_PAUSE = 0.1
"""Seconds of pause from which the mouth is at rest (X), whatever the predicted lips do."""
THRESHOLDS = {"closed": 0.035, "open": 0.075, "wide": 0.13, "round": 0.94, "pucker": 0.86, "tucked": 0.65}
OPENNESS = {"X": 0, "A": 0, "G": 0, "B": 1, "H": 2, "F": 1, "E": 2, "C": 2, "D": 3}



RULES = {"m": "A", "b": "A", "p": "A", "f": "G", "v": "G", "w": "F", "uw": "F", "ow": "F"}
"""The phones whose mouth shape is not in doubt, whatever a motion model predicts: lips closed on the
bilabials (A), the upper teeth on the lower lip for the labiodentals (G), lips rounded and pushed out for /w/
and the rounded back vowels (F): the shapes Rhubarb's rules give them and animators look for first."""
L_MIN = 0.06
"""Seconds of /l/ from which its frames can show H (the tongue behind the teeth)."""


def rule_shapes(phones) -> list:
    """Each frame's shape by :data:`RULES` (None where its phone has none).

    Examples
    --------
    >>> rule_shapes(["sil", "m", "aa", "f", "uw1"])
    [None, 'A', None, 'G', 'F']
    """
    return [RULES.get(str(p).rstrip("012")) for p in phones]


def frame_shapes(g: dict, phones: list[str] | None = None, thresholds: dict | None = None,
                 fps: float | None = None, lips=None, rules: bool = False) -> list[str]:
    """The Rhubarb shape of every frame (see the module docstring and :func:`shape_of`).

    Parameters
    ----------
    g : dict, :func:`geometry`'s output (``opening``, ``width`` and ``lower_thick`` are used)
    phones : list of str, optional, each frame's phone for X (:data:`PAUSES`) and H (runs of ``l``); None: neither
    thresholds : dict, optional, values that replace those of :data:`THRESHOLDS`
    fps : float, optional; with it (and ``phones``) a pause of :data:`REST_PAUSE` or more is X whatever the lips
        do, and an /l/ needs :data:`L_MIN` seconds for H (without it, 2 frames)
    lips : sequence of str, optional, each frame's lip shape from :mod:`common.lipsync.classifier`
        (``shape_of``'s ``lip``)
    rules : bool, whether the phones of :data:`RULES` give their frames their shape (with ``phones``), in place
        of the lips' or the thresholds'

    Returns
    -------
    list of str, one of ``ABCDEFGHX`` per frame

    Examples
    --------
    >>> g = {"opening": [0.0, 0.05, 0.05, 0.05, 0.2], "width": [1.0] * 5, "lower_thick": [1.0] * 5}
    >>> frame_shapes(g), frame_shapes(g, ["sil", "sil", "l", "l", "aa"]), frame_shapes(g, ["sil"] * 5, fps=50)
    (['A', 'B', 'B', 'B', 'D'], ['X', 'X', 'H', 'H', 'D'], ['X', 'X', 'X', 'X', 'X'])
    >>> frame_shapes(g, ["sil", "b", "b", "uw", "aa"], rules=True)
    ['X', 'A', 'A', 'F', 'D']
    """
    t = {**THRESHOLDS, **(thresholds or {})}
    n = len(g["opening"])
    l_run = _runs_of(phones, "l") if phones is not None else np.zeros(n, int)
    pause_run = _pause_runs(phones) if phones is not None else np.zeros(n, int)
    long_pause = pause_run >= (REST_PAUSE * fps - 1e-9) if fps else np.zeros(n, bool)
    l_min = max(2, int(np.ceil(L_MIN * fps - 1e-9))) if fps else 2
    forced = rule_shapes(phones) if rules and phones is not None else [None] * n
    return [shape_of(g["opening"][k], g["width"][k], g["lower_thick"][k], bool(long_pause[k]), pause_run[k] > 0,
                     int(l_run[k]), t, forced[k] or (None if lips is None else str(lips[k])), l_min) for k in range(n)]


def shape_of(opening: float, width: float, lower_thick: float, long_pause: bool = False, pause: bool = False,
             l_run: int = 0, thresholds: dict | None = None, lip: str | None = None, l_min: int = 2) -> str:
    """One frame's Rhubarb shape (the table of the module docstring).

    Parameters
    ----------
    opening, width, lower_thick : float, the frame's geometry (:func:`geometry`)
    long_pause, pause : bool
        Whether it is in a pause of at least :data:`REST_PAUSE` (X), of any length (X if opening < ``open``).
    l_run : int, the length of the /l/ run it is in (0 outside one); ``l_min`` or more can make it H
    thresholds : dict, optional, all six keys of :data:`THRESHOLDS` (the default), not merged with it
    lip : str, optional, the lips' shape (A-G) from :mod:`common.lipsync.classifier`, not the thresholds'
        (X, H the rules')
    l_min : int, the frames of /l/ that H needs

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
    return "H" if lip in "BC" and l_run >= l_min else lip    # an /l/ with the lips apart, not rounded or wide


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


def cues(shapes: list[str], fps: float, min_cue: float = 0.06, keep=None,
         min_closure: float = 0.03) -> list[tuple[float, float, str]]:
    """Frame shapes -> ``(start s, end s, shape)`` cues with the hold rule (see the module docstring): a run
    shorter than ``min_cue`` that is no closure (A, G) and holds no ``keep`` frame joins the neighbour nearer
    to it in :data:`OPENNESS` (on a tie the longer, then the earlier), one at a time from the start, until
    every short run left is a closure or kept; then a closure or kept run shorter than ``min_closure`` but the
    last is lengthened to it, from its neighbours (the one after first: the release) where they can spare it.

    Parameters
    ----------
    shapes : list of str, one shape per frame (:func:`frame_shapes`)
    fps : float, frame k starts at ``k / fps``
    min_cue : float, seconds: the shortest run kept as it is
    keep : sequence of bool, optional, frames whose runs are never merged away (the shapes of :data:`RULES`)
    min_closure : float, seconds: the shortest closure or kept cue but the last

    Returns
    -------
    list of ``(start, end, shape)``, each cue ending where the next starts, the last at ``len(shapes) / fps``

    Examples
    --------
    >>> cues(list("AAABCCCCX"), fps=50, min_cue=0.04)           # B and X last one frame: merged
    [(0.0, 0.06, 'A'), (0.06, 0.18, 'C')]
    >>> cues(list("CCCCCCCACCCCCCC"), fps=100)                # a 10 ms closure held 30 ms, from the release
    [(0.0, 0.07, 'C'), (0.07, 0.1, 'A'), (0.1, 0.15, 'C')]
    """
    if not shapes:
        return []
    min_frames = max(1, int(np.ceil(min_cue * fps - 1e-9)))
    kept = np.zeros(len(shapes), bool) if keep is None else np.asarray(keep, bool)
    runs = _runs(list(shapes))
    changed = True
    while changed and len(runs) > 1:
        changed = False
        for i, (s, a, b) in enumerate(runs):
            if b - a >= min_frames or s in ("A", "G") or kept[a:b].any():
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
    _hold_closures(runs, kept, max(1, int(np.ceil(min_closure * fps - 1e-9))))
    return [(a / fps, b / fps, s) for s, a, b in runs]


def _hold_closures(runs: list, kept: np.ndarray, need: int) -> None:
    """Lengthen, in place, each closure or kept run (but the last) to ``need`` frames from its neighbours,
    the one after first, each giving what it has beyond ``need`` frames of its own."""
    for i in range(len(runs) - 1):
        s, a, b = runs[i]
        if b - a >= need or not (s in ("A", "G") or kept[a:b].any()):
            continue
        for j in (i + 1, i - 1):
            if not 0 <= j < len(runs):
                continue
            short = need - (runs[i][2] - runs[i][1])
            spare = max(0, (runs[j][2] - runs[j][1]) - need)
            give = min(short, spare)
            if give <= 0:
                continue
            if j > i:
                runs[i][2] += give
                runs[j][1] += give
            else:
                runs[i][1] -= give
                runs[j][2] -= give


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
