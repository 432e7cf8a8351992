"""Before/after identity of what the estimators learn and predict, for refactors that must change nothing.

Trains one system of every estimator class (HSMM, DNN, both LSTMs, the frame-wise ridge, the DV labeller
inside the reference-DV systems, the two-stage predicted-DV system, the sound system where the corpus has
sound) on the first utterances of a corpus's training split, shortened (few epochs, few EM iterations) so
the whole run takes minutes, and prints a sha256 of each one's predictions on the first test utterances, its
``score`` and its saved file (less its wall-clock training time)::

    python bench/identity.py CORPUS [--train 60] [--test 12] > hashes.txt

Run it on the code before and after a change (``git worktree add /tmp/before REF`` and
``PYTHONPATH=/tmp/before python /tmp/before/bench/identity.py CORPUS``) and ``diff`` the two outputs.
Training is seeded and single-threaded, so equal code gives equal bits. A saved file names its classes by
their modules; the hash of the saved file reads each name as :data:`common.persist.MOVED` maps it (the table
of the moves of session 12 is copied below for a checkout from before it), so a class that moved hashes the
same before and after.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

import numpy as np

SHORT = {"DNNRegressor": {"max_epochs": 3}, "LSTMRegressor": {"max_epochs": 2},
         "HSMMRegressor": {"n_mono_iter": 1, "n_tied_iter": 1}}
SYSTEMS = ["HMM_PH", "DNN_PH", "LSTM_PH", "WIN_LSTM_M2O", "DNN_PH_DV", "DNN_PH_DV_PRED", "HMM_DV"]


def digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


MOVED = {"common.features": "common.features.linguistic", "common.audio_features": "common.features.audio",
         "common.visemes": "common.visemes.dynamic", "common.dvlabels": "common.visemes.labelling"}


def _current(name: str) -> str:
    try:
        from common.persist import current_name
    except ImportError:                      # a checkout from before the alias table
        module, sep, qual = name.partition(":")
        return f"{MOVED.get(module, module)}{sep}{qual}"
    return current_name(name)


def _untimed(v):
    if isinstance(v, dict):
        return {k: (_current(x) if k in ("class", "$object") else _untimed(x)) for k, x in v.items()
                if k != "fit_seconds"}
    return [_untimed(x) for x in v] if isinstance(v, list) else v


def saved_digest(path) -> str:
    """sha256 of a saved estimator's JSON (sorted keys, ``fit_seconds`` left out: a wall time) and arrays."""
    import json

    from common.npzfile import load_checked

    cfg, arrays = load_checked(path, "model", "")
    h = hashlib.sha256(json.dumps(_untimed(cfg), sort_keys=True).encode())
    h.update(digest(arrays[k] for k in sorted(arrays)).encode())
    return h.hexdigest()[:16]


def short(est):
    """The estimator with its model steps' training shortened (:data:`SHORT`)."""
    from common.visemes.labelling import PredictedDVs

    if isinstance(est, PredictedDVs):
        return est.set_params(first=short(est.first), second=short(est.second))
    model = est.steps[-1][1]
    model.set_params(**SHORT.get(type(model).__name__, {}))
    return est


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print("identity: skipped; give CORPUS (a refactor's before/after check, see the docstring)")
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus")
    ap.add_argument("--train", type=int, default=60)
    ap.add_argument("--test", type=int, default=12)
    ap.add_argument("--aam", type=int, default=0, metavar="N",
                    help="instead: fit an AAM on the first N training clips and hash it and its test tracks")
    a = ap.parse_args(argv)
    if a.aam:
        return aam_identity(a.corpus, a.aam, a.test)

    import torch
    from sklearn.pipeline import Pipeline
    from threadpoolctl import threadpool_limits

    from common import persist
    from common.corpus import load_corpus
    from common.corpus.cache import corpus_data
    from common.errors import VsynthError
    from common.features.linguistic import LinguisticFeatures
    from common.files import Cache
    from common.framewise import FramewiseRidge
    from reports.systems import estimator

    torch.set_num_threads(1)
    corpus = load_corpus(a.corpus)
    quiet = lambda *_: None   # noqa: E731
    audio = corpus.info.audio != "none"
    cache = Cache.from_env()        # as the command line's: $VSYNTH_CACHE where set
    X, y = corpus_data(corpus, "train", log=quiet, audio=audio, cache=cache)
    Xt, yt = corpus_data(corpus, "test", log=quiet, audio=audio, cache=cache)
    X, y, Xt, yt = X[: a.train], y[: a.train], Xt[: a.test], yt[: a.test]
    systems = {name: short(estimator(name, device="cpu")) for name in SYSTEMS}
    systems["RIDGE_PH"] = Pipeline([("features", LinguisticFeatures()), ("model", FramewiseRidge())])
    if audio:
        systems["AUDIO_DNN"] = short(estimator("AUDIO_DNN", device="cpu"))
    print(f"corpus {corpus.info.name}: {len(X)} training and {len(Xt)} test utterances")
    with threadpool_limits(1), tempfile.TemporaryDirectory() as tmp:
        for name, est in systems.items():
            est.fit(X, y)
            pred = est.predict(Xt)
            path = Path(tmp) / f"{name}.npz"
            try:
                persist.save(est, path)
            except VsynthError:   # an estimator that cannot be saved (the ridge before it could)
                saved = again = "n/a"
            else:
                saved, again = saved_digest(path), digest(persist.load(path).predict(Xt))
            print(f"{name:16s} predict {digest(pred)}  score {est.score(Xt, yt):.10f}  saved {saved}  "
                  f"reloaded {again}", flush=True)
    return 0


def aam_identity(corpus_path, n: int, n_test: int) -> int:
    """What ``AAM.fit`` learns from ``n`` training clips (its saved file) and its projection of test clips."""
    from common.aam import AAM, corpus_clips
    from common.corpus import load_corpus

    corpus = load_corpus(corpus_path)
    ids, test = corpus.split("train")[:n], corpus.split("test")[:n_test]
    aam = AAM().fit(corpus_clips(corpus, ids), landmark_groups=corpus.info.landmark_groups,
                    corpus_name=corpus.info.name, fps=corpus.info.fps)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "aam.npz"
        aam.save(path)
        saved = saved_digest(path)
    tracks = [aam.project(corpus.frames(u), corpus.landmarks(u), where=u) for u in test]
    print(f"AAM of {corpus.info.name} ({n} clips)  saved {saved}  tracks {digest(tracks)}  dims {aam.dims_}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
