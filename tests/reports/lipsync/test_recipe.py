"""The sound model's training recipes (:mod:`reports.lipsync.recipe`): what they record, and the clips they
add, each paired with the corpus speaker's motion warped onto its own timing."""

import numpy as np
import pytest
from conftest import SPOKEN

from common.audio import RATE
from common.speech.voices import available
from reports.lipsync.recipe import HELD_OUT, SHIPPED_RECIPE, TRAIN_VOICES, Recipe, extend


def test_a_recipe_round_trips_through_its_info_and_names_itself():
    for r in (Recipe(), SHIPPED_RECIPE, Recipe(copies=2, normalise="running")):
        assert Recipe.from_info(r.info()) == r
    assert Recipe.from_info(None) is None and Recipe.from_info({}) is None
    names = {r.name() for r in (Recipe(), Recipe(copies=1), SHIPPED_RECIPE)}
    assert len(names) == 3 and Recipe(jobs=1).name() == Recipe().name()
    assert Recipe().params() == {} and SHIPPED_RECIPE.params() == {"features__normalise": "running"}


def test_no_held_out_voice_is_trained_on():
    assert not set(HELD_OUT) & set(TRAIN_VOICES) and set(SHIPPED_RECIPE.voices) <= set(TRAIN_VOICES)


@pytest.mark.slow
@pytest.mark.skipif(not available("espeak:en-us"), reason="espeak-ng is not installed")
def test_extended_clips_carry_the_speakers_motion_on_their_own_timing(speech, tmp_path):
    """The track's first column is the corpus clip's time: on a copy and on another voice, the warped track
    reads, at each of the new clip's phone starts, the time that phone starts in the corpus recording."""
    from common.files import Cache
    from common.speech.timing import align_transcript, utterance_from_alignment

    phones, words = align_transcript(speech, SPOKEN, id="speech")
    u = utterance_from_alignment(phones, words, len(speech) / RATE, 25.0, "speech", SPOKEN).with_audio(speech)
    track = np.repeat(((np.arange(u.n_frames) + 0.5) / 25.0)[:, None], 2, 1).astype(np.float32)
    recipe = Recipe(voices=("espeak:en-us+f3",), copies=1, perturb_voices=True, jobs=1)
    lines = []
    X, y = extend(recipe, "train", [u], [track], cache=Cache(tmp_path), log=lines.append)
    assert [x.id for x in X] == ["speech", "speech~0", "speech@espeak:en-us+f3"] and len(y) == 3
    assert "1 perturbed copies, 1 espeak:en-us+f3" in lines[-1]
    src = np.array([a for a, _, lab, _ in phones if lab != "sil"])           # seconds, as aligned
    for x, t in zip(X[1:], y[1:]):
        assert len(t) == x.n_frames and t.dtype == np.float32
        assert len(x.audio) != len(speech)                      # another timing
        starts = [p.start / 25.0 for p in x.phones if p.label != "sil"]
        assert len(starts) == len(src)
        got = np.interp(starts, (np.arange(len(t)) + 0.5) / 25.0, t[:, 0])      # (starts on whole frames, warped)
        assert np.max(np.abs(got - src)) < 0.12 and np.median(np.abs(got - src)) < 0.025, (x.id, got - src)
    again = extend(recipe, "train", [u], [track], cache=Cache(tmp_path), log=lines.append)     # from the cache
    assert all(np.array_equal(a, b) for a, b in zip(again[1], y))
