"""Model folders: a trained system of the registry, as ``vsynth train`` writes it and ``vsynth evaluate`` and
``vsynth say`` read it (lip-sync runs them through :class:`reports.lipsync.system.LipSyncSystem`)::

    MODEL_DIR/
      system.json     system name, preset, corpus, frame rate, training time and what the model learnt
      model.npz       the fitted estimator of reports.systems.estimator(name) (common.persist)
      aam.npz         the AAM of the training corpus: the model's output space, and how to draw it

``-o`` must be a new or empty folder, or a model folder vsynth wrote (a valid ``system.json``): a folder
holding anything else is refused before training starts (:func:`common.files.claim_output_dir`). Only the
three files are replaced, each by one rename, ``system.json`` last; it records the checksums of the two
``.npz`` files, so a folder caught half-replaced is refused on loading, never used with mixed parts. The deep
mappers checkpoint into ``MODEL_DIR/checkpoints`` while they train; ``vsynth train --resume`` goes on from
one after a kill.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.files import atomic_write_text, claim_output_dir, replace_files, staging_dir

from .systems import describe, estimator, is_pred, spec, uses_audio

FORMAT = "vsynth-system"
FORMAT_VERSION = 2
FILES = ("model.npz", "aam.npz", "system.json")
SAY_DIR = Path(__file__).parent / "models" / "builtin-dnn-ph"
"""The shipped default of ``vsynth say`` (:func:`default_model`; built by :mod:`reports.speaker`)."""


def is_model_folder(path) -> bool:
    """Whether ``path`` holds a ``system.json`` of vsynth's (the marker of a model folder)."""
    try:
        info = json.loads((Path(path) / "system.json").read_text())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(info, dict) and info.get("format") == FORMAT


def _interrupted_training(path) -> bool:
    """Whether ``path`` holds only what a killed training of vsynth's leaves: a ``checkpoints`` folder of its
    checkpoint files (``checkpoint-KEY.pt``, perhaps a half-written temporary one), to resume from."""
    entries = list(Path(path).iterdir())
    if [e.name for e in entries] != ["checkpoints"] or not entries[0].is_dir():
        return False
    import re

    # checkpoint-KEY.pt, or the temporary file it is written through (common.files.atomic_path)
    ours = re.compile(r"(checkpoint-[0-9a-f]+\.pt|\.checkpoint-[0-9a-f]+\.pt\..+\.tmp\.pt)")
    return all(f.is_file() and ours.fullmatch(f.name) for f in entries[0].iterdir())


def claim(out) -> Path:
    """Refuse ``out`` before any training unless it can take a model folder (see the module docstring): new,
    empty, a model folder of vsynth's, or the checkpoints of an interrupted training of vsynth's."""
    return claim_output_dir(out, lambda p: is_model_folder(p) or _interrupted_training(p), "a model folder")


def train(system: str, corpus, preset: str = "fast", out=None, log=print, device: str | None = None,
          seed: int | None = None, memory=None, resume: bool = False, cache=None, extend=None,
          params: dict | None = None, **overrides) -> Path:
    """Fit ``estimator(system, preset)`` on ``corpus``'s training split, the deep mappers stopping early on its
    validation split (on a share of the training split if it has none) and training on ``device``, and
    write the model folder ``out``. ``seed`` sets every ``random_state`` of the estimator (mapper
    initialisation and data order, the DV inventory's k-means); ``memory`` (a ``joblib.Memory``) caches the
    DV labelling and features for other systems that share them; ``resume``: the deep mappers go on from a
    checkpoint of this very training in ``out/checkpoints`` (after a kill); ``cache``
    (:class:`common.files.Cache`) holds the corpus's AAM and tracks; ``extend(split, X, y) -> (X, y)`` adds
    training (and validation) data, e.g. :meth:`reports.lipsync.recipe.Recipe.extender`'s, its ``info``
    recorded in ``system.json`` as ``recipe``; ``params`` are set on the built estimator (``set_params``,
    e.g. ``{"features__normalise": "running"}``: the presets' overrides reach the mapper only)."""
    from common.corpus.cache import corpus_aam, corpus_data
    from common.validation import fit_validated

    spec(system)
    out = claim(out)
    t0 = time.perf_counter()
    aam, _ = corpus_aam(corpus, log, cache)
    audio = not is_pred(system) and uses_audio(spec(system))
    X, y = corpus_data(corpus, "train", aam, log, audio=audio, cache=cache)
    validation = corpus_data(corpus, "val", aam, log, audio=audio, cache=cache) if corpus.split("val") else None
    if extend is not None:
        X, y = extend("train", X, y)
        if validation is not None:
            validation = extend("val", *validation)
    est = estimator(system, preset, checkpoint_dir=str(out / "checkpoints"), device=device, memory=memory,
                    **overrides)
    if params:
        est.set_params(**params)
    if seed is not None:
        est.set_params(**{k: seed for k in est.get_params(deep=True) if k.endswith("random_state")})
    if resume:
        est.set_params(**{k: True for k in est.get_params(deep=True) if k.endswith("__resume")})
    from common.validation import takes_validation

    stops = validation is not None and any(takes_validation(v) for k, v in est.get_params(deep=True).items()
                                           if k.endswith("model"))
    log(f"training {system} (preset {preset}{'' if seed is None else f', seed {seed}'}) on {len(X)} utterances"
        f"{f', stopping early on {len(validation[0])} validation utterances' if stops else ''}: "
        f"{describe(system)} ...")
    fit_validated(est, X, y, validation)
    seconds = time.perf_counter() - t0
    # where it trained is recorded below, not kept in the model: a loaded model predicts where it is loaded
    # (a DNN with NumPy when torch is not imported)
    est.set_params(**{k: "auto" for k in est.get_params() if k.endswith("device")},
                   **{k: None for k in est.get_params() if k.endswith("memory")},
                   **{k: False for k in est.get_params() if k.endswith("__resume")})
    info = {"format": FORMAT, "format_version": FORMAT_VERSION, "system": system, "preset": preset,
            "corpus": corpus.info.name, "corpus_path": str(corpus.root), "fps": corpus.info.fps,
            "train_utterances": len(X), "train_seconds": round(seconds, 1), "overrides": overrides, "seed": seed,
            "validation_utterances": 0 if validation is None else len(validation[0]),
            "device": device or "auto",
            **({"recipe": extend.info} if getattr(extend, "info", None) else {}),
            **({"params": params} if params else {}),
            **learnt(est)}
    write_folder(out, est, aam, info)
    ck = out / "checkpoints"
    if ck.is_dir() and not any(ck.iterdir()):
        ck.rmdir()
    log(f"trained in {seconds:.1f} s ({summary(info)}); wrote {out}")
    return out


_NUMBERS = re.compile(r"\[(\s*-?\d[\d.eE+-]*(?:,\s*-?\d[\d.eE+-]*)*\s*)\]")


def system_json(info: dict) -> str:
    """``system.json``'s text: ``info`` indented one space a level, each list of numbers on one line (a
    closure detector's weights would take a line each).

    Examples
    --------
    >>> print(system_json({"a": [1, -2.5e-05], "b": [[1, 2], [3]], "c": "x"}), end="")
    {
     "a": [1,-2.5e-05],
     "b": [
      [1,2],
      [3]
     ],
     "c": "x"
    }
    """
    text = json.dumps(info, indent=1, default=str)
    return _NUMBERS.sub(lambda m: "[" + ",".join(v.strip() for v in m.group(1).split(",")) + "]", text) + "\n"


def write_folder(out, model, aam, info: dict, check=None) -> None:
    """Write the model folder ``out``: ``model.npz`` (``model``, :mod:`common.persist`), ``aam.npz`` and
    ``system.json`` (``info`` with the checksums of the two), staged beside it and moved in by one rename each,
    ``system.json`` last; ``check(staged_folder)``, if given, may refuse the staged files before any is moved."""
    from common.npzfile import stored_checksum
    from common.persist import save

    with staging_dir(out) as tmp:
        save(model, tmp / "model.npz")
        aam.save(tmp / "aam.npz")
        info["checksums"] = {n: stored_checksum(tmp / n) for n in ("model.npz", "aam.npz")}
        atomic_write_text(tmp / "system.json", system_json(info))
        if check is not None:
            check(tmp)
        replace_files(tmp, out, FILES, last="system.json")


def learnt(est) -> dict:
    """What a fitted system learnt, for ``system.json``: epochs of the deep mappers, tree sizes of the HSMM."""
    from common.visemes.labelling import PredictedDVs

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


INFO_TYPES = {"system": str, "preset": str, "corpus": str, "fps": (int, float), "train_seconds": (int, float)}


def read_info(meta: Path) -> dict:
    """``system.json`` of a model folder, checked: JSON of the right shape and types (a crafted or damaged
    file is one clear error, never a traceback)."""
    import math

    try:
        info = json.loads(meta.read_text(encoding="utf-8"))
    except (ValueError, RecursionError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{meta}: unreadable ({type(exc).__name__}: {str(exc)[:80]}); train the system "
                             f"again") from None
    if not isinstance(info, dict):
        raise ModelFileError(f"{meta}: not a model description (a JSON object was expected, got "
                             f"{type(info).__name__}); train the system again")
    if info.get("format") != FORMAT or info.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"{meta.parent}: not a model folder of this vsynth; train it again with "
                             f"'vsynth train {info.get('system', 'SYSTEM')!s:.40} -o {meta.parent}'")
    for key, kind in INFO_TYPES.items():
        v = info.get(key)
        if not isinstance(v, kind) or isinstance(v, bool) or (isinstance(v, float) and not math.isfinite(v)):
            raise ModelFileError(f"{meta}: field {key!r} is missing or not a {getattr(kind, '__name__', 'number')}; "
                                 f"train the system again")
    if not info["fps"] > 0:
        raise ModelFileError(f"{meta}: fps must be positive, got {info['fps']}; train the system again")
    spec(info["system"])
    return info


def _check_checksums(path: Path, info: dict) -> None:
    """The ``.npz`` files must be the ones ``system.json`` was written with (a folder caught while its files
    were being replaced is refused)."""
    from common.npzfile import stored_checksum

    want = info.get("checksums")
    if want is None:                      # folders written before checksums were recorded
        return
    if not isinstance(want, dict):
        raise ModelFileError(f"{path / 'system.json'}: field 'checksums' is not an object; train the system again")
    for name in ("model.npz", "aam.npz"):
        have = stored_checksum(path / name)
        if have is not None and want.get(name) != have:      # an unreadable file: its loading says what is wrong
            raise ModelFileError(f"{path}: {name} is not the file system.json was written with (a training was "
                                 f"interrupted while it replaced the folder's files?); train the system again")


def checked_folder(path: Path) -> dict:
    """A model folder's ``system.json``, once the folder is checked: the description, both ``.npz`` files, and
    their checksums (:func:`read_info`); what every loader of a folder checks first."""
    meta = path / "system.json"
    if not meta.is_file():
        raise ModelFileError(f"{path}: not a trained system (missing system.json); train one with "
                             f"'vsynth train SYSTEM -o {path}'")
    info = read_info(meta)
    for name in ("model.npz", "aam.npz"):
        if not (path / name).is_file():
            raise ModelFileError(f"{path}: not a trained system (missing {name}); train it again")
    _check_checksums(path, info)
    return info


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
        info = checked_folder(path)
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
        from common.visemes.labelling import DVLabeller

        steps = getattr(self.model, "steps", None)
        return bool(steps) and isinstance(steps[0][1], DVLabeller)

    @property
    def needs_audio(self) -> bool:
        """Whether the system maps each utterance's recording (``utt.with_audio``), not its phones."""
        from common.features.audio import AudioFeatures

        steps = getattr(self.model, "steps", None)
        return bool(steps) and isinstance(steps[0][1], AudioFeatures)

    @property
    def needs_phones(self) -> bool:
        """Whether the system reads each utterance's phones (all but those on the sound alone)."""
        steps = getattr(self.model, "steps", None)
        return not self.needs_audio or getattr(steps[0][1], "phones", None) is not None

    def predict(self, utterances) -> list[np.ndarray]:
        """AAM tracks of timed utterances (systems on reference DVs need utterances with reference tracks)."""
        return self.model.predict(list(utterances))

    def predict_corpus(self, utterances, reference_tracks) -> list[np.ndarray]:
        """Tracks of corpus utterances, each given its real video's track as its reference (read only by the
        systems on reference DVs, as the paper's are)."""
        return self.predict([u.with_reference(t) for u, t in zip(utterances, reference_tracks)])

    def evaluate(self, corpus, split: str = "test", log=print, cache=None) -> dict:
        """Corr / NRMSE / GV on ``split`` of ``corpus``, through this model's own AAM (its tracks kept in
        ``cache``)."""
        from common.corpus.cache import corpus_data
        from common.metrics import evaluate

        self.aam.check_corpus(corpus)
        X, y = corpus_data(corpus, split, self.aam, log, audio=self.needs_audio, cache=cache)
        return evaluate(y, self.predict(X), ids=[u.id for u in X])

    def say(self, text: str, out, scale: float | None = None, audio=None, utterance=None) -> dict:
        """Text (or a given timed utterance) -> rendered face mp4 (:func:`say`)."""
        return say(self, text, out, scale=scale, audio=audio, utterance=utterance)


def say(system, text: str, out, scale: float | None = None, audio=None, utterance=None) -> dict:
    """Text (or a given timed utterance) -> the face of ``system`` (a :class:`TrainedSystem`, or its runtime,
    :class:`reports.lipsync.runtime.RuntimeSystem` with its renderer) saying it, as an mp4 at ``out``; returns
    the timing figures, the track and the utterance."""
    from common.text.frontend import FrontEnd

    if system.needs_reference:
        raise VsynthError(f"{system.name} runs on dynamic-viseme labels read from video; to speak text, use a "
                          f"phoneme system or a _PRED system")
    t0 = time.perf_counter()
    utt = utterance if utterance is not None else FrontEnd(fps=system.fps)(text, id="say")
    if system.needs_audio:
        if audio is None:
            raise VsynthError(f"{system.name} maps speech sound to motion: give a recording (vsynth say --audio "
                              f"F), or text with espeak-ng installed to speak it")
        utt = utt.with_audio(np.asarray(audio[0], np.int16))
    track = system.predict([utt])[0]
    system.aam.write_video(track, out, system.fps, scale=scale, audio=audio)
    dt = time.perf_counter() - t0
    return {"frames": utt.n_frames, "seconds_of_speech": utt.duration, "seconds": dt,
            "real_time_factor": dt / utt.duration, "track": track, "utterance": utt}


def default_model() -> Path:
    """The default system of ``vsynth say``: the built-in speaker's DNN_PH, shipped in :data:`SAY_DIR`
    (:mod:`reports.speaker` builds it)."""
    if not (SAY_DIR / "system.json").is_file():
        raise VsynthError(f"{SAY_DIR}: the default model of vsynth say is not installed; rebuild it with "
                          f"'make default-model' (python -m reports.speaker), or give --model DIR")
    return SAY_DIR
