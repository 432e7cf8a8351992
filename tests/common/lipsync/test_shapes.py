"""Mouth shapes from geometry (common.lipsync.shapes, common.lipsync.geometry) and ARKit blendshapes
(common.lipsync.blendshapes), on a synthetic mouth."""

import json

import numpy as np
import pytest
from conftest import MOUTH_GROUPS, mouth

from common.lipsync import exporters as lf
from common.lipsync.blendshapes import blendshapes
from common.lipsync.geometry import geometry
from common.lipsync.shapes import cues, frame_shapes

REST = mouth()


def shape_of(**kw):
    g = geometry(mouth(**kw)[None], MOUTH_GROUPS, REST)
    return frame_shapes(g)[0]


def test_a_shape_per_geometry():
    assert shape_of(gap=0.3) == "A"                                    # lips together
    assert shape_of(gap=0.3, lower_thick=3.0) == "G"                   # the lower lip tucked under the teeth
    assert shape_of(gap=2.5) == "B"                                    # slightly open
    assert shape_of(gap=4.0, jaw=4) == "C"                             # open
    assert shape_of(gap=8.0, jaw=10) == "D"                            # wide open
    assert shape_of(gap=3.0, width=0.9) == "E"                         # slightly rounded
    assert shape_of(gap=2.0, width=0.8) == "F"                         # puckered
    g = geometry(np.stack([mouth(gap=0.3), mouth(gap=2.5), mouth(gap=2.5), mouth(gap=2.5)]), MOUTH_GROUPS, REST)
    assert frame_shapes(g, ["sil", "l", "l", "ah"]) == ["X", "H", "H", "B"]   # X in pauses, H on a long l


def test_hold_rule_merges_short_runs_but_keeps_closures():
    shapes = list("BBBBDBBBBAABBCC")
    c = cues(shapes, 25.0, min_cue=0.06)                           # 0.06 s = 2 frames at 25 fps
    labels = [s for _, _, s in c]
    assert "D" not in labels                                          # a one-frame D is absorbed
    assert "A" in labels                                              # the closure stays
    assert c[0][0] == 0 and c[-1][1] == pytest.approx(15 / 25)
    assert all(a[1] == b[0] for a, b in zip(c, c[1:]))


def test_blendshapes_stay_in_range_and_jaw_open_rises_with_the_opening():
    frames = np.stack([mouth(gap=g, jaw=j) for g, j in zip(np.linspace(0.3, 10, 12), np.linspace(0, 12, 12))] +
                      [mouth(width=0.8, gap=2), mouth(smile=4), mouth(lower_thick=3)])
    w = blendshapes(geometry(frames, MOUTH_GROUPS, REST))
    for name in ("jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthPressLeft", "mouthPressRight",
                 "mouthSmileLeft", "mouthSmileRight",
                 "mouthStretchLeft", "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthLowerDownLeft",
                 "mouthLowerDownRight", "mouthUpperUpLeft", "mouthUpperUpRight"):
        assert (w[name] >= 0).all() and (w[name] <= 1).all(), name
    assert np.all(np.diff(w["jawOpen"][:12]) >= 0) and w["jawOpen"][11] > w["jawOpen"][0] + 0.3
    assert w["mouthPucker"][12] > 0.3 and w["mouthSmileLeft"][13] > 0.3 and w["mouthRollLower"][14] > 0.3
    csv = lf.export_blendshapes(w, 30.0, "csv").splitlines()
    assert csv[0].startswith("frame,time,jawOpen") and len(csv) == len(frames) + 1
    assert json.loads(lf.export_blendshapes(w, 30.0, "json"))["names"][0] == "jawOpen"


def test_blendshapes_are_zero_at_rest_and_closures_close():
    """Measured against the rest pose, rest weighs 0 on every shape; lips shut over a dropped jaw drive
    mouthClose; shut and thinned lips drive mouthPress."""
    w = blendshapes(geometry(REST[None], MOUTH_GROUPS, REST))
    assert all(float(v[0]) == 0.0 for v in w.values()), {k: float(v[0]) for k, v in w.items() if v[0]}
    w = blendshapes(geometry(np.stack([mouth(gap=0.1, jaw=6), mouth(gap=8, jaw=6),
                                             mouth(gap=0.1, lower_thick=5)]), MOUTH_GROUPS, REST))
    assert w["mouthClose"][0] > 0.5 and w["mouthClose"][1] == 0            # shut over an open jaw; open
    assert w["mouthPressLeft"][2] > 0.2 and w["mouthPressLeft"][1] == 0 and w["mouthPressRight"][2] > 0.2
