"""Table 3's first finding as an experiment, not a test: System B (M = 11 frames of phonetic context) beats
System A (M = 1) in Corr on held-out utterances of a small built-in corpus, over seeds.

    python bench/context_ordering.py [N_UTTERANCES] [SEEDS]

Generates (once, in the cache) a virtual-speaker corpus of N utterances (default 16, the tests' small
corpus), trains FEAT_A and FEAT_B (fast preset, 2 x 64, 15 epochs) on its training split with each seed
(default 0,1), and prints each held-out utterance's Corr difference B - A (val + test splits), their mean
and how many are positive, with the Wilcoxon signed-rank p over them. It was a test in the suite (a mean
margin of 0.02, 7 of 8 pairs); an ordering that training noise can flip is a measurement, so it lives here.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np


def main(n=16, seeds="0,1"):
    from scipy.stats import wilcoxon

    from common.corpus.builtin import generate
    from common.corpus.cache import corpus_data
    from common.metrics import evaluate
    from reports.systems import estimator

    with tempfile.TemporaryDirectory() as tmp:
        corpus = generate(Path(tmp) / "c", n=int(n), seed=5, jobs=2)
        quiet = lambda *a: None   # noqa: E731
        X, y = corpus_data(corpus, "train", log=quiet, cache=Path(tmp) / "cache")
        held = [corpus_data(corpus, s, log=quiet, cache=Path(tmp) / "cache") for s in ("val", "test")]
        Xh, yh = held[0][0] + held[1][0], held[0][1] + held[1][1]
        diffs = []
        for seed in (int(s) for s in str(seeds).split(",")):
            c = {name: evaluate(yh, estimator(name, "fast", hidden=64, n_layers=2, max_epochs=15, subsample=1,
                                              random_state=seed).fit(X, y).predict(Xh))["corr"]
                 for name in ("FEAT_A", "FEAT_B")}
            diffs += list(np.asarray(c["FEAT_B"]) - np.asarray(c["FEAT_A"]))
    d = np.asarray(diffs)
    p = wilcoxon(d).pvalue if len(d) > 1 and np.any(d) else float("nan")
    print(f"FEAT_B - FEAT_A Corr over {len(d)} (held-out utterance, seed) pairs: mean {d.mean():+.3f}, "
          f"{int((d > 0).sum())} positive; Wilcoxon p {p:.3g}; each: {np.round(d, 3).tolist()}")
    return d


if __name__ == "__main__":
    main(*sys.argv[1:])
