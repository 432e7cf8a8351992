"""The text of one lip-sync output file, from a system's track for a timed recording.

- ``tsv``, ``json``, ``xml``, ``dat``: Rhubarb Lip Sync's mouth cues (A-F, G, H, X) in its own layouts
  (:func:`mouth_cues`: the shapes of :mod:`common.lipsync.shapes`, named by the system's classifier where it
  has one, and the hold rule);
- ``csv``, ``blendshapes``, ``livelinkface``: per-frame ARKit blendshape weights as CSV, JSON or Live Link
  Face's CSV (the 52 ARKit columns in its order, integer frame rates: the model's when whole, else 30), at
  ``fps`` (interpolated); measured against the recording's own rest pose (:func:`rest_shape`: the mouth in
  its pauses), so a pause weighs 0;
- ``landmarks``: the predicted lip and jaw points per frame in the training corpus's image coordinates (the
  face where the AAM's plate has it), with the point layout named, as JSON.
"""

from __future__ import annotations

import json

import numpy as np

from common.lipsync import exporters
from common.lipsync.blendshapes import blendshapes
from common.lipsync.classifier import GEOMETRY
from common.lipsync.shapes import clip_cues, cues, frame_shapes, rule_shapes
from reports.lipsync.options import Options
from reports.lipsync.system import LipSyncSystem
from reports.lipsync.timing import Timed


def rest_shape(system: LipSyncSystem, points: np.ndarray, timed: Timed) -> np.ndarray:
    """The rest pose blendshapes are measured from, for one recording: the median predicted shape over its
    pauses of at least :data:`common.lipsync.shapes.REST_PAUSE` (at least 3 frames of them), so that the mouth
    between sentences weighs 0 whatever the recording's silence sounds like; without pauses, the system's
    own rest pose (:attr:`~reports.lipsync.system.LipSyncSystem.rest_pose`)."""
    pause = timed.long_pauses()[: len(points)]
    if pause.sum() >= 3:
        return np.median(points[pause], axis=0)
    return system.rest_pose


CUE_RATE = 100.0
"""Frames per second the mouth cues are decided at: Rhubarb's 10 ms grid, so that a cue lands within a
frame of where it belongs at any animation frame rate."""


CLOSURE_REACH = 0.1
"""Seconds from speech within which a closure heard in a pause still closes the lips (a stop's closure is
silent: the energy can read the start of a word's b or p as the pause before it)."""


def _near(mask: np.ndarray, reach: int) -> np.ndarray:
    """Frames within ``reach`` frames of a True frame of ``mask``."""
    if not mask.any():
        return mask
    idx = np.flatnonzero(mask)
    k = np.arange(len(mask))
    pos = np.clip(np.searchsorted(idx, k), 1, len(idx) - 1) if len(idx) > 1 else np.zeros(len(k), int)
    dist = np.minimum(np.abs(k - idx[pos]), np.abs(k - idx[pos - 1])) if len(idx) > 1 else np.abs(k - idx[0])
    return dist <= reach


FINE_BLOCK = 6000
"""Frames at :data:`CUE_RATE` whose points and geometry :func:`mouth_cues` makes at a time (a minute)."""


def _fine_geometry(system: LipSyncSystem, track):
    """The geometry and lip shapes of the track interpolated to :data:`CUE_RATE`, :data:`FINE_BLOCK` frames at
    a time (memory flat in the recording's length: the points of an hour at 100 fps would take 350 MB)."""
    m = max(1, int(round(len(track) * CUE_RATE / system.fps)))          # interpolate_frames' length
    parts, shapes = [], []
    for a in range(0, m, FINE_BLOCK):
        fine = exporters.interpolate_frames(track, system.fps, CUE_RATE, rows=(a, a + FINE_BLOCK))
        g = system.geometry(system.points(fine))
        shapes.append(system.lip_shapes(fine, g))
        parts.append({k: g[k] for k in GEOMETRY})          # what the shapes are read from (frame_shapes)
    g = {k: np.concatenate([p[k] for p in parts]) for k in GEOMETRY}
    return g, (None if shapes[0] is None else np.concatenate([np.asarray(s) for s in shapes]))


def mouth_cues(system: LipSyncSystem, track, timed: Timed, opts: Options, sound_seconds: float | None = None):
    """The mouth cues ``(start s, end s, shape)`` of a track as the outputs show it, within the sound's
    duration (default the utterance's): the track interpolated to :data:`CUE_RATE`, each 10 ms frame's shape
    from its geometry, the system's classifier and the phone the timing puts there, the phones of
    :data:`common.lipsync.shapes.RULES` giving their own shape (closed lips on m, b, p; G on f, v; F on
    w, uw, ow), which the hold rule keeps (at least 30 ms). Where the timing knows only the pauses (the
    sound alone, no transcript), the frames the system's closure detector hears the lips shut in
    (:meth:`~reports.lipsync.system.LipSyncSystem.closures`) are closed as a bilabial's are."""
    g, lips = _fine_geometry(system, track)
    n_fine = len(g["opening"])
    phones = timed.labels_at(CUE_RATE, n_fine)
    audio = getattr(timed.utterance, "audio", None)
    speech = np.array([p not in ("sil", "sp") for p in phones])
    closed = None if timed.heard or audio is None else system.closures(audio, CUE_RATE, n_fine, speech)
    if closed is not None:          # no phones, but the lips heard shut: an m, b or p's closure (a stop's silence
        near = _near(speech, int(CLOSURE_REACH * CUE_RATE))     # may read as a pause: those next to speech count)
        phones = ["m" if c and n else p for c, n, p in zip(closed, near, phones)]
    shapes = frame_shapes(g, phones, fps=CUE_RATE, lips=lips, rules=True)
    keep = [r is not None for r in rule_shapes(phones)]
    cue_list = cues(shapes, CUE_RATE, opts.min_cue, keep=keep)
    return clip_cues(cue_list, timed.utterance.duration if sound_seconds is None else sound_seconds)


def output_text(system: LipSyncSystem, track, timed: Timed, opts: Options, sound_file: str = "",
                sound_seconds: float | None = None) -> str:
    """The text of one output file (see the module docstring) for a track as the outputs show it;
    ``sound_seconds`` the recording's duration (the last cue ends there)."""
    aam, fps = system.aam, system.fps
    if opts.fmt == "landmarks":
        pts = aam.shapes_in_image(track)
        if opts.fps:
            pts = exporters.interpolate_frames(pts, fps, opts.fps)
        layout = {k: list(v) for k, v in system.groups.items()}
        return json.dumps({"fps": opts.fps or fps, "units": "pixels of the training corpus's frames (x right, y down)",
                           "image_size": list(aam.image_size_), "layout": layout, "corpus": aam.corpus_name_,
                           "points": np.round(pts, 2).tolist()}) + "\n"
    if opts.fmt in ("csv", "blendshapes", "livelinkface"):
        points = system.points(track)
        w = blendshapes(system.geometry(points, rest_shape(system, points, timed)))
        out_fps = opts.fps or (fps if opts.fmt != "livelinkface" or float(fps).is_integer() else 30.0)
        if out_fps != fps:
            w = {k: exporters.interpolate_frames(v, fps, out_fps) for k, v in w.items()}
        return exporters.export_blendshapes(w, out_fps, {"blendshapes": "json"}.get(opts.fmt, opts.fmt))
    duration = timed.utterance.duration if sound_seconds is None else sound_seconds
    return exporters.export_cues(mouth_cues(system, track, timed, opts, duration), opts.fmt, sound_file=sound_file,
                                 duration=duration, dat_fps=opts.dat_fps, preston_blair=opts.preston_blair,
                                 shapes=opts.shapes)
