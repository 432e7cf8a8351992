"""Lip-sync's ground floor: what animation tools read, from a mouth's predicted geometry.

- :mod:`~common.lipsync.geometry`: the lips' corners, opening and per-frame measures from landmarks;
- :mod:`~common.lipsync.shapes`: Rhubarb's mouth shapes per frame and as timed cues, a rig's shapes;
- :mod:`~common.lipsync.classifier`: the shapes learnt from a real face's tracked lips;
- :mod:`~common.lipsync.blendshapes`: ARKit blendshape weights;
- :mod:`~common.lipsync.exporters`: the files (Rhubarb's cue layouts, blendshape CSV and JSON, Live Link Face);
- :mod:`~common.lipsync.recording`: a recording's checks (no sound, clipping) and its duration as Rhubarb says it;
- :mod:`~common.lipsync.pauses`: the pauses of a recording from its energy, offline and as a stream.

The product built on them (models, timing, batch and live lip-sync, ``rhubarb``) is :mod:`reports.lipsync`.
"""
