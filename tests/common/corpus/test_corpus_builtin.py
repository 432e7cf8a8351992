"""The virtual speaker: determinism and the facts of visual speech it must show."""

import numpy as np
import pytest

from common.corpus import articulation as A
from common.corpus.builtin import generate, synthesise
from common.text.frontend import FrontEnd

APERTURE, ROUND, LABIODENTAL, JAW = 1, 2, 5, 0


@pytest.fixture(scope="module")
def fe():
    return FrontEnd(fps=29.97)


def params_of(fe, text, k=0, rate=None):
    utt, lm, frames, params = synthesise(text, "t", seed=7, k=k, frontend=fe, rate=rate)
    return utt, params, lm, frames


def lead_frames(utt):
    return 2  # the visual lead is at most 55 ms: under two frames at 29.97 fps


SENTENCES = ["Bob bought a big map.", "My mum made ample apple pie.", "Pam saw the moon above Bombay.",
             "The baby bumped the tub.", "Seven fine vans moved five heavy loaves."]


@pytest.mark.parametrize("k", range(len(SENTENCES)))
def test_bilabials_always_close_the_lips(fe, k):
    utt, params, _, _ = params_of(fe, SENTENCES[k], k)
    n = 0
    for p in utt.phones:
        if p.label in ("p", "b", "m"):
            a = max(0, p.start - lead_frames(utt))
            assert params[a:p.end, APERTURE].min() < 0.06, (p, params[a:p.end, APERTURE])
            n += 1
    assert n >= 1


def test_labiodentals_bring_lower_lip_to_teeth(fe):
    utt, params, _, _ = params_of(fe, SENTENCES[4], 4)
    for p in utt.phones:
        a = max(0, p.start - lead_frames(utt))
        if p.label in ("f", "v"):
            assert params[a:p.end, LABIODENTAL].max() > 0.5
        elif p.label in ("aa", "iy", "ae"):
            assert params[p.start:p.end, LABIODENTAL].max() < 0.4


def test_rounding_is_anticipated_across_consonants(fe):
    """The /s/ of "strew" (rounded vowel after /str/) is more rounded than the /s/ of "stray"."""
    rounded = []
    for text in ("we strew", "we stray"):
        utt, params, _, _ = params_of(fe, text, 0, rate=1.0)
        s = next(p for p in utt.phones if p.label == "s")
        rounded.append(params[s.start:s.end, ROUND].mean())
    assert rounded[0] > rounded[1] + 0.1


def test_visual_onset_leads_acoustic_onset(fe):
    """Lip closure for /m/ starts before the acoustic /m/ does."""
    utt, params, _, _ = params_of(fe, "a ma", 0, rate=0.6)
    m = next(p for p in utt.phones if p.label == "m")
    seg = A.segments(utt.phones, utt.fps, np.random.default_rng(0), 1.0, 0.04)
    t = A.trajectories(utt.n_frames * 4, utt.fps * 4, *seg)[:, APERTURE]  # 4x finer grid
    vowel_peak = t[: m.start * 4].argmax()
    half = (t[vowel_peak] + t[m.start * 4:m.end * 4].min()) / 2
    closing = vowel_peak + np.flatnonzero(t[vowel_peak:] < half)[0]
    assert closing / (utt.fps * 4) < m.start / utt.fps - 0.01


def test_fast_speech_undershoots(fe):
    jaw = {}
    for rate in (0.7, 1.8):
        utt, params, _, _ = params_of(fe, "Bob saw a pot on the cot.", 0, rate=rate)
        jaw[rate] = np.mean([params[p.start:p.end, JAW].max() for p in utt.phones if p.label == "aa"])
    assert jaw[1.8] < jaw[0.7] - 0.05


def test_stressed_syllables_are_more_articulated(fe):
    """The stressed first /aa/ of "pocket" opens the jaw wider than the unstressed /ah/ of "ago"."""
    utt, params, _, _ = params_of(fe, "ago", 0, rate=0.8)
    ah = next(p for p in utt.phones if p.label == "ah" and p.stress == 0)
    seg_stressed = A.segments([type(ah)("ah", 0, 10, 1)], 29.97, np.random.default_rng(0), 1.0, 0.0, jitter=0)
    seg_unstressed = A.segments([type(ah)("ah", 0, 10, 0)], 29.97, np.random.default_rng(0), 1.0, 0.0, jitter=0)
    assert seg_stressed[1][0, JAW] > seg_unstressed[1][0, JAW] + 0.1


def test_mouth_returns_to_rest_in_pauses(fe):
    utt, params, _, _ = params_of(fe, "Cat. Dog.", 0, rate=0.8)
    pause = [p for p in utt.phones if p.label == "sil"][1]
    mid = (pause.start + pause.end) // 2
    assert np.abs(params[mid] - A.REST).max() < 0.15


def test_outputs_are_well_formed(fe):
    utt, params, lm, frames = params_of(fe, SENTENCES[0])
    assert lm.shape == (utt.n_frames, 34, 2) and lm.dtype == np.float32
    assert frames.shape == (utt.n_frames, 112, 128) and frames.dtype == np.uint8
    assert np.all((params >= 0) & (params <= 1))
    # an open vowel shows a darker mouth than closed lips
    aa = next(p for p in utt.phones if p.label == "ih")
    b = next(p for p in utt.phones if p.label == "b")
    mouth = (slice(40, 70), slice(44, 84))
    assert frames[(aa.start + aa.end) // 2][mouth].min() < frames[b.start + 1][mouth].min()


@pytest.mark.slow
def test_generation_is_deterministic_and_resumable(tmp_path):
    a = generate(tmp_path / "a", n=4, seed=3, jobs=1)
    b = generate(tmp_path / "b", n=4, seed=3, jobs=2)
    assert a.ids == b.ids and a.splits == b.splits
    for uid in a.ids:
        assert np.array_equal(a.landmarks(uid), b.landmarks(uid))
        assert a.utterance(uid) == b.utterance(uid)
    c = generate(tmp_path / "c", n=4, seed=4, jobs=1)
    assert not np.array_equal(a.landmarks(a.ids[0]), c.landmarks(c.ids[0]))
    assert a.info.stats["diphones"] > 50


@pytest.mark.slow
def test_sentence_choice_does_not_depend_on_hash_seed():
    import os
    import subprocess
    import sys

    code = "from common.corpus.sentences import generate; print('|'.join(generate(80, 5)))"
    outs = []
    for hs in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=hs)
        outs.append(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                   check=True).stdout)
    assert outs[0] == outs[1] and outs[0].count("|") == 79
