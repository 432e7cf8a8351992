"""The shipped default text model against what its command trains now: are they the same model?

    python bench/default_model.py [--tolerance 0.02]

Retrains ``vsynth say``'s default (``python -m reports.speaker -o TMP``: DNN_PH, fast preset, on the built-in
speaker, its corpus generated into the cache if it is not there) and predicts the built-in corpus's test
split with both folders, through the runtime ``say`` uses. Prints, over all test frames, the largest
difference of the two tracks and their RMS difference, each as a share of the shipped track's standard
deviation (per AAM component, then the largest), and the AAMs' mean-shape difference in template pixels;
exit status 1 when the RMS share exceeds ``--tolerance`` (default 2%). The same machine and libraries give
the same model to the last bit; another CPU or library version may round differently and stop at another
epoch, hence a tolerance.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tolerance", type=float, default=0.02)
    args = ap.parse_args(argv)

    from common.corpus import load_corpus
    from common.files import Cache
    from reports.lipsync.runtime import RuntimeSystem
    from reports.model_folder import SAY_DIR

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "retrained"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "reports.speaker", "-o", str(out)], cwd=ROOT, check=True)
        took = time.perf_counter() - t0
        shipped, again = RuntimeSystem.load(SAY_DIR, render=True), RuntimeSystem.load(out, render=True)
        corpus = load_corpus("builtin", Cache.from_env())
        utts = [corpus.utterance(u) for u in corpus.split("test")]
        a, b = np.concatenate(shipped.predict(utts)), np.concatenate(again.predict(utts))
        sd = np.maximum(a.std(0), 1e-9)
        worst = float((np.abs(a - b).max(0) / sd).max())
        rms = float((np.sqrt(((a - b) ** 2).mean(0)) / sd).max())
        shape = float(np.abs(shipped.aam.shape_mean_ - again.aam.shape_mean_).max())
        print(f"default model: retrained in {took:.0f} s; on the built-in test split ({len(utts)} utterances, "
              f"{len(a)} frames) the tracks differ by at most {100 * worst:.3g}% of the shipped track's sd "
              f"(RMS {100 * rms:.3g}%, tolerance {100 * args.tolerance:g}%); AAM mean shapes differ by "
              f"{shape:.3g} template pixels")
    return 0 if rms <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
