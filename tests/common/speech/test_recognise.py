"""Phone recognition without a transcript (common.speech.recognise)."""

import numpy as np
import pytest


def test_recognised_phones_time_an_utterance(grid_dir):
    from common.audio import read_audio
    from common.speech.recognise import recognise_phones, utterance_from_phones

    samples = read_audio(grid_dir / "video" / "bbaf2n.mp4")
    segs = recognise_phones(samples, "bbaf2n")
    assert segs[0][1] == 0 and segs[-1][2] == pytest.approx(len(samples) / 16000)
    assert sum(p != "sil" for p, _, _ in segs) >= 8
    utt = utterance_from_phones(segs, 25.0, id="bbaf2n")
    assert utt.n_frames == int(np.ceil(len(samples) / 16000 * 25)) and len(utt.words) >= 1


def test_recognised_runs_of_very_short_phones_still_get_a_frame_each():
    # 34 recognised segments of 10-30 ms in one second: more than its 25 frames; the shortest are merged
    from common.speech.recognise import utterance_from_phones

    segs = [("sil", 0.0, 0.03)] + [("aa" if i % 2 else "m", 0.03 * i, 0.03 * (i + 1)) for i in range(1, 33)]
    utt = utterance_from_phones(segs + [("sil", 0.99, 1.0)], 25.0)
    assert utt.n_frames == 25 and len(utt.phones) == 25 and all(p.n_frames == 1 for p in utt.phones)


def test_recognition_refuses_silence():
    from common.speech.recognise import RecognitionError, recognise_phones

    with pytest.raises(RecognitionError, match="no speech was recognised|too short"):
        recognise_phones(np.zeros(16000, np.int16), "quiet.wav")
