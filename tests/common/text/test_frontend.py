import numpy as np
import pytest

from common.errors import FrontendError
from common.text.frontend import FrontEnd


def test_demo_sentence_structure():
    utt = FrontEnd(fps=29.97)("Steve collects rare and novel coins.")
    labels = [p.label + ("" if p.stress is None else str(p.stress)) for p in utt.phones]
    assert labels == ("sil s t iy1 v k ah0 l eh1 k t s r eh1 r ah0 n d n aa1 v ah0 l k oy1 n z sil").split()
    assert [w.label for w in utt.words] == ["steve", "collects", "rare", "and", "novel", "coins"]
    assert len(utt.syllables) == 8 and [s.stress for s in utt.syllables] == [1, 0, 1, 1, 0, 1, 0, 1]
    assert len(utt.phrases) == 1 and utt.phrases[0].label == "major"
    assert utt.phones[0].start == 0 and all(p.n_frames >= 1 for p in utt.phones)


def test_frame_rate_changes_grid_not_timing():
    a = FrontEnd(fps=25)("Steve collects rare and novel coins.")
    b = FrontEnd(fps=100)("Steve collects rare and novel coins.")
    assert abs(a.duration - b.duration) < 0.05
    assert b.n_frames > 3.5 * a.n_frames


def test_phrase_breaks_give_pauses():
    utt = FrontEnd()("Hello, world. Goodbye")
    pauses = [p.label for p in utt.phones if p.label in ("sil", "sp")]
    assert pauses == ["sil", "sp", "sil", "sil"]
    assert [p.label for p in utt.phrases] == ["minor", "major", "major"]


def test_faster_speech_is_shorter():
    from common.text.durations import DurationModel
    slow = FrontEnd(durations=DurationModel(rate=0.8))("a considerable amount of speech")
    fast = FrontEnd(durations=DurationModel(rate=1.6))("a considerable amount of speech")
    assert fast.n_frames < 0.7 * slow.n_frames


def test_bad_text_is_a_clear_error():
    with pytest.raises(FrontendError, match="empty"):
        FrontEnd()("")


@pytest.mark.slow
def test_a_100k_character_text_becomes_one_timed_utterance():
    # (its speed is a benchmark, bench/frontend_speed.py, not a timed test)
    text = ("Seven strange birds flew over the bridge, and nobody knew why. " * 1600)[:100_000]
    utt = FrontEnd()(text)
    assert [w.label for w in utt.words] == [t.strip(",.").lower() for t in text.split()]     # 17,460 words
    assert np.all(np.diff([p.start for p in utt.phones]) > 0)
    assert utt.phones[-1].end == utt.n_frames
