"""Forced alignment's input checks (the alignment itself is exercised through lip-sync, tests/test_lipsync.py)."""

import sys

import numpy as np
import pytest

from common.speech.align import RATE, AlignmentError, force_align

TONE = (3000 * np.sin(np.arange(RATE) * 2 * np.pi * 220 / RATE)).astype(np.int16)


@pytest.mark.parametrize("samples, words, says", [
    (TONE.astype(np.float32), [("bin", ["b", "ih", "n"])], "expected int16"),
    (TONE[:800], [("bin", ["b", "ih", "n"])], "too short"),
    (np.zeros(RATE, np.int16), [("bin", ["b", "ih", "n"])], "silent"),
    (TONE, [], "no words"),
    (TONE, [("bin", ["b", "ih", "n"]), ("uh", [])], "word 'uh' has no phones"),
])
def test_bad_input_is_refused_by_name_before_the_aligner_loads(monkeypatch, samples, words, says):
    monkeypatch.setitem(sys.modules, "pocketsphinx", None)      # importing it now raises ImportError
    with pytest.raises(AlignmentError, match=f"^clip7: .*{says}"):
        force_align(samples, words, where="clip7")
