"""The shipped sound model hears a voice, not a voice's pitch or vocal tract: the committed recording with its
pitch up a fifth and its formants up 15% (``tests/data/speech-transformed.wav``, made by
``tests/data/transform_voice.py`` with Praat) moves the lips as the original does."""

import numpy as np
from conftest import DATA, SPEECH_WAV

from common.audio import read_audio
from common.lipsync.geometry import lip_aperture
from reports.lipsync.timing import time_sound


def _aperture(system, path):
    samples = read_audio(path)
    heard = time_sound(samples, system, None, path.stem, id=path.stem)
    return lip_aperture(system.points(system.animate(heard.utterance)), system.groups)


def test_pitch_and_formant_shift_keeps_the_aperture(shipped_sound):
    original = _aperture(shipped_sound, SPEECH_WAV)
    shifted = _aperture(shipped_sound, DATA / "speech-transformed.wav")
    assert len(original) == len(shifted)
    r = np.corrcoef(original, shifted)[0, 1]
    assert r >= 0.9, f"aperture r {r:.3f} between the recording and its transformed voice"


def test_the_check_can_fail(shipped_sound):
    """The same measure separates two different lines: the original against itself reversed in time."""
    original = _aperture(shipped_sound, SPEECH_WAV)
    assert np.corrcoef(original, original[::-1])[0, 1] < 0.9
