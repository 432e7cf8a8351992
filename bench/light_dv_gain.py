"""What the light normalisation of the AAM does to the reference-DV gain: DNN_PH against DNN_PH_DV, trained
on the tracks of two AAMs of the same corpus (one without, one with photometric normalisation), over seeds,
compared on the same test utterances.

    python bench/light_dv_gain.py CORPUS_DIR AAM_WITHOUT.npz AAM_WITH.npz [SEEDS]

The AAMs come from ``vsynth aam build CORPUS_DIR -o A.npz --photometric none|cootes``. Every system is the
registry's fast preset, stopping early on the corpus's validation split; SEEDS (default 3) training seeds each.
For each AAM it prints Corr and NRMSE (set range) of both systems (mean over seeds), the gain of reference
DVs (per-utterance differences averaged over seeds) with its 95% bootstrap interval and Wilcoxon p. Nothing of the test
set tunes anything. Without
arguments (``make bench``) it says what it needs and returns.
"""

import sys
import time


def main(corpus_dir=None, aam_without=None, aam_with=None, seeds="3"):
    if corpus_dir is None or aam_without is None or aam_with is None:
        print("light_dv_gain: skipped; give CORPUS_DIR AAM_WITHOUT.npz AAM_WITH.npz [SEEDS] (see the docstring)")
        return
    import numpy as np

    from common.aam import AAM
    from common.corpus import load_corpus
    from common.corpus.cache import corpus_data
    from common.metrics import evaluate
    from common.stats import directional
    from common.validation import fit_validated
    from reports.systems import estimator
    from common.files import Cache

    corpus = load_corpus(corpus_dir)
    log = lambda *a: None  # noqa: E731
    for label, path in (("without light normalisation", aam_without), ("with light normalisation", aam_with)):
        aam = AAM.load(path)
        X, y = corpus_data(corpus, "train", aam, log, cache=Cache.from_env())
        val = corpus_data(corpus, "val", aam, log, cache=Cache.from_env())
        Xt, yt = corpus_data(corpus, "test", aam, log, cache=Cache.from_env())
        per = {"DNN_PH": [], "DNN_PH_DV": []}
        t0 = time.perf_counter()
        for seed in range(int(seeds)):
            for name in per:
                est = estimator(name, "fast")
                est.set_params(**{k: seed for k in est.get_params(deep=True) if k.endswith("random_state")})
                fit_validated(est, X, y, val)
                per[name].append(evaluate(yt, est.predict(Xt)))
        print(f"{corpus.info.name}, AAM {label} ({aam.photometric_}, {aam.n_components_} dims), "
              f"{int(seeds)} seeds, {time.perf_counter() - t0:.0f} s:")
        avg = {n: {k: np.mean([r[k] for r in runs], 0) for k in ("corr", "nrmse")} for n, runs in per.items()}
        for n in per:
            print(f"  {n:<10} Corr {avg[n]['corr'].mean():.3f}  NRMSE {avg[n]['nrmse'].mean():.2f}")
        for k, higher in (("corr", True), ("nrmse", False)):
            r = directional(avg["DNN_PH_DV"][k], avg["DNN_PH"][k], higher_is_better=higher)
            print(f"  reference-DV gain in {k}: {r['effect']:+.4f} [{r['ci'][0]:+.4f}, {r['ci'][1]:+.4f}], "
                  f"Wilcoxon p {r['p']:.2g}")


if __name__ == "__main__":
    main(*sys.argv[1:])
