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
from common.lipsync.shapes import clip_cues, cues, frame_shapes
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


def mouth_cues(system: LipSyncSystem, track, timed: Timed, opts: Options, sound_seconds: float | None = None):
    """The mouth cues ``(start s, end s, shape)`` of a track as the outputs show it, within the sound's
    duration (default the utterance's)."""
    g = system.geometry(system.points(track))
    lips = system.lip_shapes(track, g)
    cue_list = cues(frame_shapes(g, timed.phones, fps=system.fps, lips=lips), system.fps, opts.min_cue)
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
