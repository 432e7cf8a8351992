"""The two readings of the paper's Eq. 10 on the same predictions: NRMSE normalised by each coefficient's range
over the whole test set (ours, the default) or over each utterance alone.

    python bench/nrmse_readings.py CORPUS_DIR MODEL_DIR [MODEL_DIR ...]

Each MODEL_DIR is a trained system of that corpus (``vsynth train SYSTEM --corpus CORPUS_DIR -o MODEL_DIR``,
or a model folder of the report's cache). It prints, per system, on the test split: NRMSE with each
utterance's own range (mean over utterances), with the set's range (mean over utterances, as the tables
print it) and Eq. 10 pooled over all frames with the set's range. Without arguments (``make bench``) it says
what it needs and returns.
"""

import sys


def main(corpus_dir=None, *model_dirs):
    if corpus_dir is None or not model_dirs:
        print("nrmse_readings: skipped; give CORPUS_DIR MODEL_DIR... (trained systems of that corpus, see the "
              "docstring)")
        return
    from common.corpus import load_corpus
    from common.corpus.cache import corpus_data
    from common.metrics import evaluate
    from reports.model_folder import TrainedSystem
    from common.files import Cache

    corpus = load_corpus(corpus_dir)
    print(f"{corpus.info.name}, test split: NRMSE (x 100, first 5 AAM coefficients)")
    print(f"{'system':<18} {'own range':>10} {'set range':>10} {'pooled':>8}")
    for d in model_dirs:
        system = TrainedSystem.load(d)
        X, y = corpus_data(corpus, "test", system.aam, log=lambda *a: None, cache=Cache.from_env())
        pred = system.predict(X)
        own = evaluate(y, pred, nrmse_range="utterance")
        st = evaluate(y, pred)
        print(f"{system.name:<18} {own['nrmse_mean']:>10.2f} {st['nrmse_mean']:>10.2f} {st['nrmse_pooled']:>8.2f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
