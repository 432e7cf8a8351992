"""Make ``speech-transformed.wav``: ``speech.wav`` with its pitch up a fifth (x 3/2) and its formants
shifted up 15%, by Praat's "Change gender" (PSOLA resynthesis; the formant shift by resampling), run once
and committed, so the suite needs no Praat::

    pip install praat-parselmouth==0.4.7        # Praat 6.1.38
    python tests/data/transform_voice.py

What ``tests/lipsync/test_voice_transform.py`` reads.
"""

from pathlib import Path

import numpy as np
import parselmouth
from parselmouth.praat import call

HERE = Path(__file__).resolve().parent
FLOOR, CEILING = 60.0, 600.0
FIFTH, FORMANTS = 1.5, 1.15


def main():
    sound = parselmouth.Sound(str(HERE / "speech.wav"))
    median = call(sound.to_pitch(pitch_floor=FLOOR, pitch_ceiling=CEILING), "Get quantile", 0, 0, 0.5, "Hertz")
    out = call(sound, "Change gender", FLOOR, CEILING, FORMANTS, median * FIFTH, 1.0, 1.0)
    out = call(out, "Resample", sound.sampling_frequency, 50)
    x = np.clip(out.values[0], -1, 1)
    peak = np.abs(x).max()
    x = x / peak * 0.9 if peak > 0.9 else x
    parselmouth.Sound(x, sampling_frequency=sound.sampling_frequency).save(
        str(HERE / "speech-transformed.wav"), "WAV")
    print(f"median pitch {median:.1f} Hz -> {median * FIFTH:.1f} Hz, formants x {FORMANTS}, "
          f"{len(x) / sound.sampling_frequency:.3f} s")


if __name__ == "__main__":
    main()
