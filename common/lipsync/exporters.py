"""The files animation tools read: Rhubarb Lip Sync's cue layouts, blendshape weights as CSV or JSON, and
Live Link Face's CSV; the shapes and weights themselves come from :mod:`common.lipsync`.

Cues (:func:`export_cues`), byte for byte the layouts of Rhubarb Lip Sync 1.13: TSV (a start time and a
shape per line; the last line is the end, at rest), JSON (``metadata`` with ``soundFile`` and ``duration``,
``mouthCues`` of ``start``, ``end``, ``value``, one cue per line, two decimals), XML (``rhubarbResult``,
indented by two spaces) and Moho switch data (``.dat``: ``MohoSwitch1``, then ``frame shape`` lines at a frame
rate of 24-100, frames counted from 1, the rest shape at the end), times truncated to 0.01 s as Rhubarb does.
Shapes outside the rig's set (``shapes``: A-F and any of G, H, X, Rhubarb's ``--extendedShapes``) take
Rhubarb's fallbacks, G -> A, H -> C, X -> A. :func:`read_cues` reads all four back.

Blendshapes (:func:`export_blendshapes`): ``csv`` (``frame,time,<names>``, four decimals), ``json``, or
Live Link Face's CSV (:func:`export_livelinkface`): ``Timecode,BlendShapeCount,`` ARKit's 52 columns in its
order (:data:`LIVE_LINK_FACE`) and the 9 head and eye angles, the layout the Blender, Maya and Unreal
importers read by column position. :func:`interpolate_frames` resamples per-frame values to another rate.
"""

from __future__ import annotations

import json
from xml.etree import ElementTree

import numpy as np

from common.errors import LipSyncError
from common.lipsync.shapes import BASIC, limit_shapes


def _xml_escaped(text: str) -> str:
    """XML text as Rhubarb's exporter (boost's property tree) escapes it: ``& < > " '`` all as entities."""
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("'", "&apos;"))


def _t(x: float) -> str:
    return f"{int(x * 100 + 1e-6) / 100:.2f}"


def export_cues(cue_list, fmt: str, sound_file: str = "", duration: float | None = None, dat_fps: float = 24.0,
                preston_blair: bool = False, shapes: str = "GHX") -> str:
    """Cues as Rhubarb's ``tsv``, ``json``, ``xml`` or Moho ``dat`` text (see the module docstring).

    Parameters
    ----------
    cue_list : list of ``(start, end, shape)``
        Times in seconds (:func:`common.lipsync.shapes.cues`). TSV and .dat keep only the starts (and ``duration``).
    fmt : {"tsv", "json", "xml", "dat"}
    sound_file : str
        The ``soundFile`` of the JSON and XML metadata.
    duration : float, optional
        Seconds: where the closing rest shape of TSV and .dat starts, and the metadata's ``duration`` (default:
        the last cue's end, 0 without cues).
    dat_fps : float
        The .dat frame rate, 24 to 100.
    preston_blair : bool
        In .dat, Preston Blair's names (``MBP``, ``etc``, ``E``, ``AI``, ``O``, ``U``, ``FV``, ``L``, ``rest``
        for A-H and X) instead of the letters.
    shapes : str
        The extended shapes the rig has (Rhubarb's ``--extendedShapes``: any of G, H, X); the others take
        Rhubarb's fallbacks, and the rest shape is X, or A without it.

    Returns
    -------
    str
        The file's text, ending in a newline.

    Raises
    ------
    LipSyncError
        For an unknown ``fmt``, a ``dat_fps`` outside 24-100 (for .dat), or ``shapes`` other than G, H, X.

    Examples
    --------
    >>> export_cues([(0.0, 0.1, "X"), (0.1, 0.25, "A"), (0.25, 0.5, "C")], "tsv", shapes="").split()   # X -> A
    ['0.00', 'A', '0.25', 'C', '0.50', 'A']
    >>> print(export_cues([(0.0, 0.1, "X"), (0.1, 0.25, "A")], "dat", preston_blair=True), end="")   # 24 fps
    MohoSwitch1
    1 rest
    3 MBP
    7 rest
    """
    rest = "X" if "X" in shapes else BASIC["X"]
    cue_list = limit_shapes(cue_list, shapes)
    duration = (cue_list[-1][1] if cue_list else 0.0) if duration is None else duration
    if fmt == "tsv":
        return "".join(f"{_t(a)}\t{s}\n" for a, _, s in cue_list) + f"{_t(duration)}\t{rest}\n"
    if fmt in ("json", "xml") and not cue_list:      # Rhubarb's dummy cue for an empty animation
        cue_list = [(0.0, 0.0, rest)]
    if fmt == "json":
        cues = ",\n".join(f'    {{ "start": {_t(a)}, "end": {_t(b)}, "value": "{s}" }}' for a, b, s in cue_list)
        return ('{\n  "metadata": {\n    "soundFile": ' + json.dumps(str(sound_file)) + ',\n    "duration": '
                + _t(duration) + '\n  },\n  "mouthCues": [\n' + cues + '\n  ]\n}\n')
    if fmt == "xml":
        root = ElementTree.Element("rhubarbResult")
        meta = ElementTree.SubElement(root, "metadata")
        ElementTree.SubElement(meta, "soundFile").text = "\0"      # set below, with boost's escapes
        ElementTree.SubElement(meta, "duration").text = _t(duration)
        mc = ElementTree.SubElement(root, "mouthCues")
        for a, b, s in cue_list:
            ElementTree.SubElement(mc, "mouthCue", start=_t(a), end=_t(b)).text = s
        ElementTree.indent(root)
        body = ElementTree.tostring(root, encoding="unicode").replace("\0", _xml_escaped(str(sound_file)), 1)
        return '<?xml version="1.0" encoding="utf-8"?>\n' + body + "\n"
    if fmt == "dat":
        if not 24 <= dat_fps <= 100:
            raise LipSyncError(f"the .dat frame rate must be between 24 and 100 fps (Moho's), got {dat_fps:g}")
        names = {"A": "MBP", "B": "etc", "C": "E", "D": "AI", "E": "O", "F": "U", "G": "FV", "H": "L", "X": "rest"}
        name = (lambda s: names[s]) if preston_blair else (lambda s: s)
        # each cue from the Moho frame its start falls in; where two cues fall in one frame the later one
        # is shown (the earlier would get no frame), except after a closure, which keeps its frame
        rows: list[list] = []
        for a, _, s in cue_list:
            frame = 1 + int(dat_fps * a + 1e-9)
            while rows and frame <= rows[-1][0]:
                if rows[-1][1] in "AG" and s not in "AG":
                    frame = rows[-1][0] + 1
                else:
                    rows.pop()
            if not rows or rows[-1][1] != s:
                rows.append([frame, s])
        end = max(1 + int(dat_fps * duration + 1e-9), rows[-1][0] + 1 if rows else 1)
        lines = ["MohoSwitch1"] + [f"{f} {name(s)}" for f, s in rows] + [f"{end} {name(rest)}"]
        return "\n".join(lines) + "\n"
    raise LipSyncError(f"unknown cue format {fmt!r}; use tsv, json, xml or dat")


def read_cues(text: str, fmt: str, dat_fps: float = 24.0) -> list[tuple[float, float, str]]:
    """The cues of an exported file (the inverse of :func:`export_cues`, but for what that changes: times
    truncated to 0.01 s or to the .dat frame grid, the rig's fallbacks, and in TSV and .dat the gaps between cues).

    Parameters
    ----------
    text : str
        The file's text.
    fmt : {"tsv", "json", "xml", "dat"}
    dat_fps : float
        The frame rate the .dat was written at.

    Returns
    -------
    list of ``(start, end, shape)``
        Times in seconds, shapes as the file names them (Preston Blair's names in a .dat written with them).
        In TSV and .dat each cue ends where the next line starts; the last line (the rest shape) is no cue.

    Raises
    ------
    LipSyncError
        For an unknown ``fmt``, or .dat text that does not start with ``MohoSwitch1``.

    Examples
    --------
    >>> read_cues(export_cues([(0.0, 0.1, "X"), (0.1, 0.25, "A")], "xml"), "xml")
    [(0.0, 0.1, 'X'), (0.1, 0.25, 'A')]
    >>> read_cues(export_cues([(0.0, 0.1, "X"), (0.1, 0.25, "A")], "dat", dat_fps=50), "dat", dat_fps=50)
    [(0.0, 0.1, 'X'), (0.1, 0.24, 'A')]
    """
    if fmt == "tsv":
        rows = [ln.split("\t") for ln in text.splitlines() if ln.strip()]
        return [(float(a), float(b), s) for (a, s), (b, _) in zip(rows, rows[1:])]
    if fmt == "json":
        return [(c["start"], c["end"], c["value"]) for c in json.loads(text)["mouthCues"]]
    if fmt == "xml":
        root = ElementTree.fromstring(text)
        return [(float(c.get("start")), float(c.get("end")), c.text) for c in root.iter("mouthCue")]
    if fmt == "dat":
        lines = text.splitlines()
        if not lines or lines[0] != "MohoSwitch1":
            raise LipSyncError("not Moho switch data (no MohoSwitch1 header)")
        rows = [ln.split() for ln in lines[1:] if ln.strip()]
        return [((int(a) - 1) / dat_fps, (int(b) - 1) / dat_fps, s) for (a, s), (b, _) in zip(rows, rows[1:])]
    raise LipSyncError(f"unknown cue format {fmt!r}")


LIVE_LINK_FACE = (
    "EyeBlinkLeft EyeLookDownLeft EyeLookInLeft EyeLookOutLeft EyeLookUpLeft EyeSquintLeft EyeWideLeft "
    "EyeBlinkRight EyeLookDownRight EyeLookInRight EyeLookOutRight EyeLookUpRight EyeSquintRight EyeWideRight "
    "JawForward JawRight JawLeft JawOpen MouthClose MouthFunnel MouthPucker MouthRight MouthLeft MouthSmileLeft "
    "MouthSmileRight MouthFrownLeft MouthFrownRight MouthDimpleLeft MouthDimpleRight MouthStretchLeft "
    "MouthStretchRight MouthRollLower MouthRollUpper MouthShrugLower MouthShrugUpper MouthPressLeft "
    "MouthPressRight MouthLowerDownLeft MouthLowerDownRight MouthUpperUpLeft MouthUpperUpRight BrowDownLeft "
    "BrowDownRight BrowInnerUp BrowOuterUpLeft BrowOuterUpRight CheekPuff CheekSquintLeft CheekSquintRight "
    "NoseSneerLeft NoseSneerRight TongueOut").split()
"""ARKit's 52 blendshapes in the order of Live Link Face's CSV columns (which importers read by position)."""
LIVE_LINK_FACE_POSE = ("HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll",
                       "RightEyeYaw", "RightEyePitch", "RightEyeRoll")


def _frame_count(weights: dict) -> int:
    """The frames of blendshape weights ``{name: (n_frames,)}``, all of one length, or an error naming why not."""
    lengths = {name: len(v) for name, v in weights.items()}
    if not lengths:
        raise LipSyncError("no blendshape weights to write")
    if len(set(lengths.values())) > 1:
        raise LipSyncError("blendshape weights of different lengths: " +
                           ", ".join(f"{name} {n}" for name, n in lengths.items()))
    return next(iter(lengths.values()))


def export_blendshapes(weights: dict, fps: float, fmt: str) -> str:
    """Blendshape weights ``{name: (n_frames,)}`` at ``fps`` as ``csv`` (``frame,time,<names>``), ``json``
    or ``livelinkface`` (:func:`export_livelinkface`).

    Parameters
    ----------
    weights : dict
        ``{name: (n_frames,)}`` (:func:`common.lipsync.blendshapes`), every array as long as the first; the
        columns in the dict's order.
    fps : float
        Frame rate; frame k is at ``k / fps`` s.
    fmt : {"csv", "json", "livelinkface"}

    Returns
    -------
    str
        ``csv``: a header and one row per frame, time and weights to four decimals; ``json``: one line,
        ``{"fps", "names", "frames"}`` with a list of weights (rounded to four decimals) per frame.

    Raises
    ------
    LipSyncError
        For an unknown ``fmt``, and as :func:`export_livelinkface` raises.

    Examples
    --------
    >>> import numpy as np
    >>> w = {"jawOpen": np.array([0.0, 0.5]), "mouthClose": np.array([0.25, 0.0])}
    >>> print(export_blendshapes(w, 50, "csv"), end="")
    frame,time,jawOpen,mouthClose
    0,0.0000,0.0000,0.2500
    1,0.0200,0.5000,0.0000
    >>> print(export_blendshapes(w, 50, "json"), end="")
    {"fps": 50, "names": ["jawOpen", "mouthClose"], "frames": [[0.0, 0.25], [0.5, 0.0]]}
    """
    if fmt == "livelinkface":
        return export_livelinkface(weights, fps)
    names = list(weights)
    n = _frame_count(weights)
    if fmt == "csv":
        rows = ["frame,time," + ",".join(names)]
        rows += [f"{k},{k / fps:.4f}," + ",".join(f"{weights[m][k]:.4f}" for m in names) for k in range(n)]
        return "\n".join(rows) + "\n"
    if fmt == "json":
        return json.dumps({"fps": fps, "names": names, "frames": [[round(float(weights[m][k]), 4) for m in names]
                                                                  for k in range(n)]}) + "\n"
    raise LipSyncError(f"unknown blendshape format {fmt!r}; use csv, json or livelinkface")


def timecode(frame: int, fps: int) -> str:
    """Live Link Face's timecode of a frame: ``HH:MM:SS:FF.mmm`` (the last part the sub-frame, 0 here).

    Parameters
    ----------
    frame : int
        The frame's number, from 0.
    fps : int
        Frames per second.

    Returns
    -------
    str
        Hours, minutes, seconds and the frame within its second (hours not wrapped at 24).

    Examples
    --------
    >>> timecode(61, 30), timecode(108001, 30)
    ('00:00:02:01.000', '01:00:00:01.000')
    """
    s, f = divmod(int(frame), int(fps))
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return f"{h:02d}:{m:02d}:{s:02d}:{f:02d}.000"


def export_livelinkface(weights: dict, fps: float) -> str:
    """Live Link Face's CSV: ``Timecode,BlendShapeCount,`` the 52 ARKit columns in its order
    (:data:`LIVE_LINK_FACE`; 0 for those not modelled), the 9 head and eye angles (0: the head is not
    modelled), one row per frame from timecode 00:00:00:00 at an integer ``fps``.

    Parameters
    ----------
    weights : dict
        ``{ARKit name: (n_frames,)}``, every array as long as the first; a name may start in lower case
        (``jawOpen``, as :func:`common.lipsync.blendshapes` names them) or upper (``JawOpen``).
    fps : float
        A whole number of frames per second.

    Returns
    -------
    str
        The header and one row per frame (:func:`timecode`, ``BlendShapeCount`` 61, then the 61 values to
        eight decimals).

    Raises
    ------
    LipSyncError
        If ``fps`` is not a whole number of at least 1, or a name is not one of :data:`LIVE_LINK_FACE`.

    Examples
    --------
    >>> import numpy as np
    >>> rows = [r.split(",") for r in export_livelinkface({"jawOpen": np.array([0.0, 0.5])}, 30).splitlines()]
    >>> len(rows), len(rows[0]), rows[0][:3], rows[2][:2], rows[2][2 + LIVE_LINK_FACE.index("JawOpen")]
    (3, 63, ['Timecode', 'BlendShapeCount', 'EyeBlinkLeft'], ['00:00:00:01.000', '61'], '0.50000000')
    """
    if abs(fps - round(fps)) > 1e-9 or round(fps) < 1:
        raise LipSyncError(f"Live Link Face takes a whole number of frames per second, got {fps:g}: give --fps "
                           f"(30 or 60, as the app records)")
    fps = int(round(fps))
    n = _frame_count(weights)
    ours = {name[0].upper() + name[1:]: np.asarray(v) for name, v in weights.items()}
    unknown = sorted(set(ours) - set(LIVE_LINK_FACE))
    if unknown:
        raise LipSyncError(f"not ARKit blendshapes: {', '.join(unknown)}")
    zero = "0.00000000"
    rows = ["Timecode,BlendShapeCount," + ",".join(LIVE_LINK_FACE + list(LIVE_LINK_FACE_POSE))]
    count = len(LIVE_LINK_FACE) + len(LIVE_LINK_FACE_POSE)
    for k in range(n):
        vals = [f"{ours[c][k]:.8f}" if c in ours else zero for c in LIVE_LINK_FACE]
        rows.append(f"{timecode(k, fps)},{count}," + ",".join(vals + [zero] * len(LIVE_LINK_FACE_POSE)))
    return "\n".join(rows) + "\n"


def interpolate_frames(values: np.ndarray, fps: float, to_fps: float, rows: tuple | None = None) -> np.ndarray:
    """Per-frame values ``(n, ...)`` at ``fps`` resampled to ``to_fps`` by linear interpolation between the
    two nearest frames (frame k at time k / fps; past the last frame, the last frame), as float32.

    Parameters
    ----------
    values : array ``(n_frames, ...)``
        At least one frame.
    fps, to_fps : float
        The frame rates of ``values`` and of the result.
    rows : ``(start, stop)``, optional
        Only these frames of the result (the same values as the whole one's), for working in blocks.

    Returns
    -------
    array ``(m, ...)``, float32
        ``m = round(n_frames * to_fps / fps)`` frames (at least 1), the same duration at the new rate.

    Examples
    --------
    >>> interpolate_frames([0.0, 1.0, 2.0], fps=10, to_fps=20).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0, 2.0]
    >>> interpolate_frames(np.array([[0.0, 10.0], [1.0, 20.0], [2.0, 30.0], [3.0, 40.0]]), 20, 10).tolist()
    [[0.0, 10.0], [2.0, 30.0]]
    """
    values = np.asarray(values, dtype=np.float64)
    n = len(values)
    m = max(1, int(round(n * to_fps / fps)))            # the same duration at the new rate
    a, b = (0, m) if rows is None else (max(0, rows[0]), min(m, rows[1]))
    t = np.minimum(np.arange(a, b) * fps / to_fps, n - 1)
    lo = np.minimum(np.floor(t).astype(int), n - 1)
    hi = np.minimum(lo + 1, n - 1)
    w = (t - lo).reshape(-1, *([1] * (values.ndim - 1)))
    return ((1 - w) * values[lo] + w * values[hi]).astype(np.float32)
