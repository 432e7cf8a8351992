"""The text of one output (reports.lipsync.outputs): blendshapes against the recording's own rest, and cues
from the folder's lip-shape classifier."""

import numpy as np
import pytest
from conftest import MOUTH_GROUPS, ROOT, SPOKEN, mouth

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
    says E wherever it is asked (its intercept), so every cue outside the long pauses and the phones whose shape
    is not in doubt (common.lipsync.shapes.RULES: A on m b p, G on f v, F on w uw ow) is E."""
    from common.lipsync.shapes import RULES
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
    assert {s for _, _, s in cues} <= {"E", "X", *RULES.values()} and any(s == "E" for _, _, s in cues)
    assert len({s for _, _, s in mouth_cues(plain, track, timed, Options())} - {"E", "X", *RULES.values()}) > 0


def _bench():
    import importlib.util

    spec = importlib.util.spec_from_file_location("lipsync_shapes", ROOT / "bench" / "lipsync_shapes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _cues_of(samples, text, uid="speech"):
    from common.lipsync.recording import sound_duration
    from reports.lipsync.defaults import choose
    from reports.lipsync.options import Options
    from reports.lipsync.outputs import mouth_cues
    from reports.lipsync.timing import time_with_hint

    system, timed = time_with_hint(samples, choose().load(), text, uid, lambda m: None)
    duration = sound_duration(len(samples))
    return mouth_cues(system, system.animate(timed.utterance), timed, Options(), duration), duration


def test_the_lips_close_on_m_b_p_and_shape_f_v_and_rounding_with_the_dialog(speech, speech_phones):
    """The committed recording (espeak-ng's en-us voice, not GRID's speaker) with its transcript: every m, b, p
    of espeak's own timing gets an A cue (20 ms either side), every f, v a G, every w, uw, ow an F; no A far
    from the bilabials to speak of; no cue under 30 ms but the last."""
    bench = _bench()
    cue_list, duration = _cues_of(speech, SPOKEN)
    for shape in ("A", "G", "F"):
        hit, total = bench.hits(cue_list, speech_phones, shape)
        assert total > 0 and hit == total, (shape, hit, total)
    false, far = bench.false_closures(cue_list, speech_phones, duration)
    assert false / far <= 0.05 and bench.shortest(cue_list) >= 0.03 - 1e-9


def test_without_the_dialog_the_sound_alone_closes_the_lips(speech, speech_phones):
    """The same recording without its transcript: the shipped sound model's closure detector (learnt from GRID
    s1 and the recipe's voices, espeak-ng's en-us among them, though not this line) closes the lips on most of
    its m, b, p, and not all through the speech (the voices no model trains on: bench/unseen_voices.py)."""
    bench = _bench()
    cue_list, duration = _cues_of(speech, None)
    hit, total = bench.hits(cue_list, speech_phones, "A")
    false, far = bench.false_closures(cue_list, speech_phones, duration)
    assert hit >= total / 2 and false / far <= 0.15, (hit, total, false / far)


def test_cues_are_on_rhubarbs_10_ms_grid_and_end_with_the_sound(speech):
    """Cue starts are whole centiseconds, most of them not on the 25 fps model's 40 ms grid; the last cue ends
    where the recording does."""
    cue_list, duration = _cues_of(speech, SPOKEN)
    starts = np.array([a for a, _, _ in cue_list])
    assert np.allclose(starts * 100, np.round(starts * 100), atol=1e-6)
    assert np.mean(np.abs(starts * 25 - np.round(starts * 25)) > 1e-6) > 0.5
    assert cue_list[-1][1] == pytest.approx(duration) and all(a < b for a, b, _ in cue_list)


@pytest.mark.slow
def test_without_the_dialog_grid_s1s_bilabials_close(grid_corpus):
    """On GRID s1 recordings (the speaker the sound model learnt; clips of the imported test set), without a
    transcript: A on at least 75% of m, b, p (our own alignment's)."""
    from common.speech.timing import align_transcript

    bench = _bench()
    hit = total = 0
    for uid in grid_corpus.split("test")[:8]:
        samples = grid_corpus.audio(uid)
        phones = [(lab.rstrip("012"), a, b) for a, b, lab, _ in align_transcript(samples, grid_corpus.utterance(uid).text,
                                                                                  uid)[0]]
        cue_list, _ = _cues_of(samples, None, uid)
        h, t = bench.hits(cue_list, phones, "A")
        hit, total = hit + h, total + t
    assert total > 0 and hit / total >= 0.75, (hit, total)
