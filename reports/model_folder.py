"""Model folders: a trained system of the registry, as ``vsynth train`` writes it and ``vsynth evaluate`` and
``vsynth say`` read it::

    MODEL_DIR/
      system.json     system name, preset, corpus, frame rate, training time and what the model learnt
      model.npz       the fitted estimator of reports.systems.estimator(name) (common.persist)
      aam.npz         the AAM of the training corpus: the model's output space, and how to draw it

The folder is written whole or not at all (:func:`common.files.atomic_dir`); the deep mappers checkpoint
into ``MODEL_DIR/checkpoints`` while they train, so a killed ``vsynth train`` resumes when run again.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.files import atomic_dir, atomic_write_text, cache_dir

from .systems import describe, estimator, spec

FORMAT = "vsynth-system"
FORMAT_VERSION = 2


def train(system: str, corpus, preset: str = "fast", out=None, log=print, device: str | None = None,
          seed: int | None = None, memory=None, **overrides) -> Path:
    """Fit ``estimator(system, preset)`` on ``corpus``'s training split, the deep mappers stopping early on its
    validation split (on a share of the training split if it has none) and training on ``device``, and
    write the model folder ``out``. ``seed`` sets every ``random_state`` of the estimator (mapper
    initialisation and data order, the DV inventory's k-means); ``memory`` (a ``joblib.Memory``) caches the
    DV labelling and features for other systems that share them."""
    from common.corpus.cache import corpus_aam, corpus_data
    from common.persist import save
    from common.validation import fit_validated

    spec(system)
    out = Path(out)
    t0 = time.perf_counter()
    aam, _ = corpus_aam(corpus, log)
    X, y = corpus_data(corpus, "train", aam, log)
    validation = corpus_data(corpus, "val", aam, log) if corpus.split("val") else None
    est = estimator(system, preset, checkpoint_dir=str(out / "checkpoints"), device=device, memory=memory,
                    **overrides)
    if seed is not None:
        est.set_params(**{k: seed for k in est.get_params(deep=True) if k.endswith("random_state")})
    log(f"training {system} (preset {preset}{'' if seed is None else f', seed {seed}'}) on {len(X)} utterances"
        f"{'' if validation is None else f', stopping on {len(validation[0])} validation utterances'}: "
        f"{describe(system)} ...")
    fit_validated(est, X, y, validation)
    seconds = time.perf_counter() - t0
    # where it trained is recorded below, not kept in the model: a loaded model predicts where it is loaded
    # (a DNN with NumPy when torch is not imported)
    est.set_params(**{k: "auto" for k in est.get_params() if k.endswith("device")},
                   **{k: None for k in est.get_params() if k.endswith("memory")})
    info = {"format": FORMAT, "format_version": FORMAT_VERSION, "system": system, "preset": preset,
            "corpus": corpus.info.name, "corpus_path": str(corpus.root), "fps": corpus.info.fps,
            "train_utterances": len(X), "train_seconds": round(seconds, 1), "overrides": overrides, "seed": seed,
            "validation_utterances": 0 if validation is None else len(validation[0]),
            "device": device or "auto",
            **learnt(est)}
    with atomic_dir(out) as tmp:
        save(est, tmp / "model.npz")
        aam.save(tmp / "aam.npz")
        atomic_write_text(tmp / "system.json", json.dumps(info, indent=1, default=str) + "\n")
    log(f"trained in {seconds:.1f} s ({summary(info)}); wrote {out}")
    return out


def learnt(est) -> dict:
    """What a fitted system learnt, for ``system.json``: epochs of the deep mappers, tree sizes of the HSMM."""
    from common.dvlabels import PredictedDVs

    if isinstance(est, PredictedDVs):
        return {"stages": [learnt(est.first_), learnt(est.second_)]}
    model = est.steps[-1][1] if hasattr(est, "steps") else est
    if hasattr(model, "n_epochs_"):
        return {"epochs": model.n_epochs_}
    if hasattr(model, "trees_"):
        return {"leaves": [t.n_leaves for t in model.trees_], "duration_leaves": model.duration_tree_.n_leaves,
                "log_likelihood": model.log_likelihood_}
    return {}


def summary(info: dict) -> str:
    if "stages" in info:
        return "; ".join(summary(s) for s in info["stages"])
    if "epochs" in info:
        return f"{info['epochs']} epochs"
    if "leaves" in info:
        return f"{sum(info['leaves'])} tied states, {info['duration_leaves']} duration leaves"
    return ""


class TrainedSystem:
    """A trained system: its estimator, its AAM and what ``system.json`` says (see the module docstring).
    :meth:`load` reads a model folder; the report also builds them from estimators it assembled."""

    def __init__(self, info: dict, model, aam, path: Path | None = None):
        self.info, self.model, self.aam, self.path = info, model, aam, path

    @classmethod
    def load(cls, path) -> "TrainedSystem":
        from common.aam import AAM
        from common.persist import load

        path = Path(path)
        meta = path / "system.json"
        if not meta.is_file():
            raise ModelFileError(f"{path}: not a trained system (missing system.json); train one with "
                                 f"'vsynth train SYSTEM -o {path}'")
        try:
            info = json.loads(meta.read_text())
        except ValueError as exc:
            raise ModelFileError(f"{meta}: unreadable ({exc}); train the system again") from None
        if info.get("format") != FORMAT or info.get("format_version") != FORMAT_VERSION:
            raise ModelFileError(f"{path}: a model folder of an older vsynth; train it again with "
                                 f"'vsynth train {info.get('system', 'SYSTEM')} -o {path}'")
        for name in ("model.npz", "aam.npz"):
            if not (path / name).is_file():
                raise ModelFileError(f"{path}: not a trained system (missing {name}); train it again")
        spec(info.get("system", "?"))
        return cls(info, load(path / "model.npz"), AAM.load(path / "aam.npz"), path)

    @property
    def name(self) -> str:
        return self.info["system"]

    @property
    def fps(self) -> float:
        return float(self.info["fps"])

    @property
    def needs_reference(self) -> bool:
        """Whether the system reads dynamic visemes from each utterance's reference (real video) track."""
        from common.dvlabels import DVLabeller

        steps = getattr(self.model, "steps", None)
        return bool(steps) and isinstance(steps[0][1], DVLabeller)

    def predict(self, utterances) -> list[np.ndarray]:
        """AAM tracks of timed utterances (systems on reference DVs need utterances with reference tracks)."""
        return self.model.predict(list(utterances))

    def predict_corpus(self, utterances, reference_tracks) -> list[np.ndarray]:
        """Tracks of corpus utterances, each given its real video's track as its reference (read only by the
        systems on reference DVs, as the paper's are)."""
        return self.predict([u.with_reference(t) for u, t in zip(utterances, reference_tracks)])

    def evaluate(self, corpus, split: str = "test", log=print) -> dict:
        """Corr / NRMSE / GV on ``split`` of ``corpus``, through this model's own AAM."""
        from common.corpus.cache import corpus_data
        from common.metrics import evaluate

        self.aam.check_corpus(corpus)
        X, y = corpus_data(corpus, split, self.aam, log)
        return evaluate(y, self.predict(X), ids=[u.id for u in X])

    def say(self, text: str, out, scale: float | None = None, audio=None, utterance=None) -> dict:
        """Text (or a given timed utterance) -> rendered face mp4; returns timing figures and the track."""
        from common.frontend import FrontEnd

        if self.needs_reference:
            raise VsynthError(f"{self.name} runs on dynamic-viseme labels read from video; to speak text, use a "
                              f"phoneme system or a _PRED system")
        t0 = time.perf_counter()
        utt = utterance if utterance is not None else FrontEnd(fps=self.fps)(text, id="say")
        track = self.predict([utt])[0]
        self.aam.write_video(track, out, self.fps, scale=scale, audio=audio)
        dt = time.perf_counter() - t0
        return {"frames": utt.n_frames, "seconds_of_speech": utt.duration, "seconds": dt,
                "real_time_factor": dt / utt.duration, "track": track, "utterance": utt}


def default_model_dir() -> Path:
    return cache_dir() / "models" / f"DNN_PH-fast-builtin-v{FORMAT_VERSION}"
