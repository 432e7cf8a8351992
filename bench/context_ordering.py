"""Table 3's first finding as an experiment, not a test: System B (M = 11 frames of phonetic context) beats
System A (M = 1) in Corr on held-out utterances of a small built-in corpus, over seeds.

    python bench/context_ordering.py [N_UTTERANCES] [SEEDS]

Generates (once, in the cache) a virtual-speaker corpus of N utterances (default 16, the tests' small
corpus), trains FEAT_A and FEAT_B (fast preset, 2 x 64, 15 epochs) on its training split with each seed
(default 0,1), and prints each held-out utterance's Corr difference B - A (val + test splits) per seed, and
their mean over seeds per utterance with the Wilcoxon signed-rank p over the utterances (the pairs of one
utterance under two seeds are not independent). It was a test in the suite (a mean margin of 0.02, 7 of 8
pairs); an ordering that training noise can flip is a measurement, so it lives here. With the 4 held-out
utterances of the 16-utterance corpus the smallest two-sided p an exact Wilcoxon can give is 0.125: at this
size the comparison is inconclusive whatever the margins; give a larger N for a verdict.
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
            diffs.append(np.asarray(c["FEAT_B"]) - np.asarray(c["FEAT_A"]))
    d = np.stack(diffs)                       # (seeds, held-out utterances)
    per_utt = d.mean(0)
    p = wilcoxon(per_utt).pvalue if len(per_utt) > 1 and np.any(per_utt) else float("nan")
    print(f"FEAT_B - FEAT_A Corr, {len(per_utt)} held-out utterances x {len(d)} seeds: per seed "
          f"{np.round(d, 3).tolist()}; per utterance (mean over seeds) {np.round(per_utt, 3).tolist()}, mean "
          f"{per_utt.mean():+.3f}, {int((per_utt > 0).sum())} of {len(per_utt)} positive, Wilcoxon p {p:.3g}")
    return d


if __name__ == "__main__":
    main(*sys.argv[1:])
