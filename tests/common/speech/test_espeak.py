"""espeak-ng's speech with its own phone timing (common.speech.espeak), and the bundled library of the speech extra."""

import numpy as np
import pytest

from common.speech import espeak


@pytest.fixture(scope="module")
def has_espeak():
    if not espeak.available():
        pytest.skip("espeak-ng is not installed (apt-get install espeak-ng)")


SENTENCES = ["Steve collects rare and novel coins.", "The quick brown fox jumps over the lazy dog.",
             "She sells sea shells by the sea shore.", "Collects, projects, and objects.", "Hello world!",
             "Psychology and rhythm matter most.", "Nobody knew why seven strange birds flew over London.",
             "Please call Stella at 3:30 on the 21st of March.", "Zebras quietly vexed the jumping wizard.",
             "Thousands gathered in extraordinary numbers.", "Bob made maps for Pam.", "Five vivid violets.",
             "Wow, you owe me two.", "Is it easy to eat?", "Arthur and Ruth went north.", "Judge the church bell.",
             "Thirty-three thousand things.", "A yellow window.", "Measure the pleasure of leisure.",
             "Queue up, you two, at noon."]


def test_espeak_timing_for_twenty_sentences(has_espeak):
    """Every sentence is timed by espeak-ng's own events (no alignment, so no fallback): the speech phones
    start within one video frame of espeak's phoneme events."""
    fps = 29.97
    for text in SENTENCES:
        samples, rate, events = espeak.synthesise(text)
        utt, audio = espeak.from_events(text, samples, rate, events, fps)
        ph = [(t, name) for kind, t, name in events if kind == "phoneme"]
        # the phonemes espeak gives time to (some events come twice at one instant)
        heard = np.array([t for (t, name), (t2, _) in zip(ph, ph[1:] + [(np.inf, "")])
                          if t2 > t and espeak._arpabet(name) not in ("sp", "sil", None)])
        starts = np.array([p.start for p in utt.phones if p.label not in ("sil", "sp")]) / fps
        assert len(starts) == len(heard), text
        assert np.all(np.abs(starts - heard) <= 1 / fps), text
        assert abs(len(audio) / 16000 - utt.duration) < 1 / fps and len(utt.words) >= 1


def test_espeak_words_of_text_beyond_ascii(has_espeak):
    """espeak-ng counts text positions in characters: words after an accented letter keep their own text
    (slicing the UTF-8 bytes shifted every later word and could lose one)."""
    utt, _ = espeak.utterance("café naïve dog", 29.97)
    assert [w.label for w in utt.words] == ["café", "naïve", "dog"]


@pytest.mark.slow
def test_the_bundled_espeak_speaks():
    """The espeakng-loader wheel's libespeak-ng (vsynth[speech], what ``make demo`` installs) speaks with its
    own data, chosen where the system has no library (here forced by VSYNTH_ESPEAK_LIBRARY, in a fresh
    process: one process loads one libespeak-ng)."""
    import os
    import subprocess
    import sys

    loader = pytest.importorskip("espeakng_loader", reason="vsynth[speech] is not installed")
    code = ("from common.speech import espeak; u, a = espeak.utterance('Hello world.', 25.0); "
            "print(espeak.library_path, len(a), ' '.join(p.label for p in u.phones))")
    env = dict(os.environ, VSYNTH_ESPEAK_LIBRARY=loader.get_library_path())
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    lib, n, *phones = r.stdout.split()
    assert lib == loader.get_library_path() and int(n) > 8000
    assert "hh" in phones and "l" in phones and "w" in phones
    env["VSYNTH_ESPEAK_LIBRARY"] = "/nowhere/libespeak-ng.so"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr                       # falls back to the bundled one
    assert r.stdout.split()[0] == loader.get_library_path()
