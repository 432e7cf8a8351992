"""Make the two clips ``bench/unseen_voices.py --clips`` reads in the suite (``tests/reports/lipsync/
test_unseen_voices.py``): flite's slt and awb, voices no shipped model trains on
(:data:`reports.lipsync.recipe.HELD_OUT`), each speaking a line of ours with the bench's 0.4 s of a quiet
room before and after it. Run once and committed (CI has no flite)::

    apt-get install flite && python tests/data/voices/make_clips.py
"""

import sys
import wave
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

LINES = {"slt": ("flite:slt", "Bring me the brown map from the boat."),
         "awb": ("flite:awb", "We walked past five old mills by the pond.")}


def main():
    from common.speech.perturb import padded
    from common.speech.voices import synthesise

    for stem, (voice, text) in LINES.items():
        rng = np.random.default_rng(zlib.crc32(f"{voice}/{stem}".encode()))
        x = padded(synthesise(voice, text)[0], 0.4, 0.4, rng)
        with wave.open(str(HERE / f"{stem}.wav"), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(16000)
            w.writeframes(np.asarray(x, "<i2").tobytes())
        (HERE / f"{stem}.txt").write_text(text + "\n", encoding="utf-8")
        print(f"{stem}.wav: {voice}, {len(x) / 16000:.2f} s")


if __name__ == "__main__":
    main()
