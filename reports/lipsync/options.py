"""The options of a lip-sync output, checked in one place for ``vsynth lipsync``, ``rhubarb`` and ``--live``.

Each command parses its own flags (Rhubarb's names for ``rhubarb``, vsynth's for ``vsynth lipsync``) into
:class:`Options` and calls :meth:`Options.checked` with the names it gave them, so a bad value is refused
before any work, in words that name the flag the user typed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from common.errors import LipSyncError

FORMATS = {"tsv": ".tsv", "json": ".json", "xml": ".xml", "dat": ".dat", "csv": ".csv", "blendshapes": ".json",
           "livelinkface": ".csv", "landmarks": ".json"}
"""Batch output format -> its file suffix: Rhubarb's cue layouts, ARKit weights (CSV, JSON, Live Link Face's
CSV), the lip and jaw points (JSON)."""
CUE_FORMATS = ("tsv", "json", "xml", "dat")
"""Rhubarb's own formats (the ones ``rhubarb`` writes)."""
DAT_FPS = (24.0, 100.0)
"""The .dat frame rates Moho accepts."""
FPS = (1.0, 1000.0)
"""The frame rates a per-frame output may ask for (animation uses 12-120; more is refused, not computed: 1e9
would ask for gigabytes)."""
VSYNTH_NAMES = {"fmt": "--format", "fps": "--fps", "dat_fps": "--dat-fps", "shapes": "--extended-shapes"}


def parse_shapes(text: str) -> str:
    """The extended shapes a rig has (Rhubarb's ``--extendedShapes``): any of G, H, X in any case, in G, H, X
    order; the basic A-F may be named too and ``""`` (or a literal ``""``, as Spine passes it) means none.

    Parameters
    ----------
    text : str

    Returns
    -------
    str, a subsequence of ``"GHX"``

    Raises
    ------
    LipSyncError
        Naming the first character that is no shape.

    Examples
    --------
    >>> parse_shapes("xg"), parse_shapes('""'), parse_shapes("ABCDEFGHX")
    ('GX', '', 'GHX')
    """
    t = "" if text in ('""', "''") else str(text).upper()
    bad = [c for c in t if c not in "ABCDEFGHX"]
    if bad:
        raise LipSyncError(f"{bad[0]} is not a valid Shape value (the extended shapes are G, H and X).")
    return "".join(c for c in "GHX" if c in t)


@dataclass(frozen=True)
class Options:
    """What a lip-sync output is to be.

    Attributes
    ----------
    fmt : str, one of :data:`FORMATS` (``jsonl`` for live frames)
    fps : float or None, the frame rate of per-frame outputs (None: the model's)
    dat_fps : float, the .dat frame rate (:data:`DAT_FPS`)
    preston_blair : bool, .dat shape names after Preston Blair's
    min_cue : float, seconds: the shortest cue kept as it is (the hold rule)
    shapes : str, the extended shapes the rig has (:func:`parse_shapes`)
    """

    fmt: str = "tsv"
    fps: float | None = None
    dat_fps: float = 24.0
    preston_blair: bool = False
    min_cue: float = 0.06
    shapes: str = "GHX"

    def checked(self, names: dict | None = None) -> "Options":
        """These options, each checked (the extended shapes normalised by :func:`parse_shapes`), or a
        :class:`common.errors.LipSyncError` naming the flag as ``names`` (field -> flag) gives it.

        Examples
        --------
        >>> Options(fmt="dat", shapes="xg").checked().shapes
        'GX'
        >>> Options(fmt="dat", dat_fps=12).checked({"dat_fps": "--datFrameRate"})
        Traceback (most recent call last):
        ...
        common.errors.LipSyncError: --datFrameRate must be between 24 and 100 (Moho's range), got 12
        """
        flag = {**VSYNTH_NAMES, **(names or {})}
        if self.fmt not in FORMATS and self.fmt != "jsonl":
            raise LipSyncError(f"{flag['fmt']} must be one of {', '.join(FORMATS)}, got {self.fmt!r}")
        if self.fps is not None and not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps)
                                         and FPS[0] <= self.fps <= FPS[1]):
            raise LipSyncError(f"{flag['fps']} must be a frame rate from {FPS[0]:g} to {FPS[1]:g} (animation uses "
                               f"12-120), got {self.fps}")
        if self.fmt == "livelinkface" and self.fps is not None and not float(self.fps).is_integer():
            raise LipSyncError(f"{flag['fmt']} livelinkface takes a whole frame rate (30 or 60, as the app records), "
                               f"got {flag['fps']} {self.fps:g}")
        if self.fmt == "dat" and not DAT_FPS[0] <= self.dat_fps <= DAT_FPS[1]:
            raise LipSyncError(f"{flag['dat_fps']} must be between 24 and 100 (Moho's range), got {self.dat_fps:g}")
        if not (math.isfinite(self.min_cue) and self.min_cue >= 0):
            raise LipSyncError(f"the shortest cue must be a non-negative number of seconds, got {self.min_cue}")
        return replace(self, shapes=parse_shapes(self.shapes))
