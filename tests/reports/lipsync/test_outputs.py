"""The text of one output (reports.lipsync.outputs): blendshapes against the recording's own rest, and cues
from the folder's lip-shape classifier."""

import numpy as np
from conftest import MOUTH_GROUPS, mouth

from common.lipsync.blendshapes import blendshapes
from common.lipsync.geometry import geometry


def test_blendshape_rest_is_the_mouth_in_the_pauses():
    """The rest pose of a recording is the median predicted shape over its pauses of 0.1 s or more, so the
    mouth between sentences weighs 0; a pause shorter than that does not count."""
    from common.speech.recognise import utterance_from_phones
    from reports.lipsync.outputs import rest_shape
    from reports.lipsync.timing import Timed

    utt = utterance_from_phones([("sil", 0.0, 0.4), ("b", 0.4, 0.48), ("sil", 0.48, 0.52), ("aa", 0.52, 0.8),
                                 ("sil", 0.8, 1.2)], 25.0)
    timed = Timed(utt, "the test's phones")
    pause = timed.long_pauses()
    assert pause[:10].all() and pause[20:].all() and not pause[10:20].any()
    frames = np.stack([mouth(gap=0.8)] * 10 + [mouth(gap=g, jaw=6) for g in np.linspace(2, 9, 10)] +
                      [mouth(gap=0.8)] * 10)
    rest = rest_shape(None, frames, timed)
    w = blendshapes(geometry(frames, MOUTH_GROUPS, rest))
    assert all(np.median(v[pause]) == 0 for v in w.values())
    assert w["jawOpen"][15] > 0.3


def test_cues_follow_the_folders_classifier(small_corpus, small_aam):
    """A model folder whose system.json holds a lip-shape classifier gets its cues from it: here one that
    says E wherever it is asked (its intercept), so every cue outside the long pauses is E."""
    from reports.lipsync.options import Options
    from reports.lipsync.outputs import mouth_cues
    from reports.lipsync.system import LipSyncSystem
    from reports.lipsync.timing import Timed
    from reports.model_folder import TrainedSystem

    uid = small_corpus.split("test")[0]
    utt = small_corpus.utterance(uid)
    n = small_aam.n_components_ + 3
    always_e = {"classes": ["B", "E"], "mean": [0.0] * n, "scale": [1.0] * n, "coef": [[0.0] * n, [0.0] * n],
                "intercept": [0.0, 1.0]}
    track = np.random.default_rng(0).normal(size=(utt.n_frames, small_aam.n_components_)).astype(np.float32)
    plain = LipSyncSystem(TrainedSystem({"system": "DNN_PH", "fps": utt.fps}, None, small_aam))
    learnt = LipSyncSystem(TrainedSystem({"system": "DNN_PH", "fps": utt.fps, "lip_shapes": always_e}, None, small_aam))
    g = learnt.geometry(learnt.points(track))
    assert plain.lip_shapes(track, g) is None and set(learnt.lip_shapes(track, g)) == {"E"}
    timed = Timed(utt, "the corpus's phones")
    cues = mouth_cues(learnt, track, timed, Options())
    assert {s for _, _, s in cues} <= {"E", "X"} and any(s == "E" for _, _, s in cues)
    assert len({s for _, _, s in mouth_cues(plain, track, timed, Options())} - {"E", "X"}) > 0
