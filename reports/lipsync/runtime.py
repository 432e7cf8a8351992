"""Lip-sync's runtime: a model folder read straight into NumPy objects, so that ``rhubarb``, ``vsynth lipsync``
and ``--live`` import neither scikit-learn nor torch nor pandas (scikit-learn's import alone took longer than
a whole call of ``rhubarb`` may).

A model folder's ``model.npz`` describes its estimator as a tree of classes, parameters and fitted state
(:mod:`common.persist`); here each class of a lip-sync system is built as the NumPy half of that estimator,
the same code the estimator predicts with: :class:`common.features.mel.AudioColumns` for the sound's features,
:class:`common.features.columns.LinguisticColumns` for the phones', :class:`dnn.numpy_forward.NumpyDNN` for
the mapper; ``aam.npz`` as :class:`common.aam.shapes.ShapeDecoder`. A folder holding anything else (an LSTM,
the HSMM, dynamic visemes) is refused by name: load it with :meth:`reports.model_folder.TrainedSystem.load`.
The folder is checked as every loader checks it (:func:`reports.model_folder.checked_folder`).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from common.aam.shapes import ShapeDecoder
from common.errors import ModelFileError
from common.features.columns import LinguisticColumns
from common.features.mel import AudioColumns
from common.npzfile import load_checked
from common.persist import FORMAT, FORMAT_VERSION, current_name, own_packages
from dnn.numpy_forward import NumpyDNN
from reports.model_folder import checked_folder, say

RUNTIME = {"common.features.audio:AudioFeatures": AudioColumns,
           "common.features.linguistic:LinguisticFeatures": LinguisticColumns,
           "dnn.estimators:DNNRegressor": NumpyDNN}
"""The estimator classes of lip-sync systems -> their NumPy halves."""


class NoRuntime(ModelFileError):
    """A model folder whose estimator has no runtime here (an LSTM, the HSMM, dynamic visemes): it loads with
    :meth:`reports.model_folder.TrainedSystem.load`, which needs the training stack."""


class _Tree:
    """Reads a saved estimator's JSON tree into runtime objects (see the module docstring)."""

    def __init__(self, arrays: dict, where):
        self.arrays, self.where = arrays, where

    def value(self, v):
        if isinstance(v, list):
            return [self.value(x) for x in v]
        if not isinstance(v, dict):
            return v
        if "$array" in v:
            try:
                return self.arrays[v["$array"]]
            except KeyError:
                raise ModelFileError(f"{self.where}: array {v['$array']!r} is missing; the file is damaged") from None
        if "$tuple" in v:
            return tuple(self.value(x) for x in v["$tuple"])
        if "$pipeline" in v:
            return Pipeline([(name, self.value(step)) for name, step in v["$pipeline"]])
        if "$estimator" in v:
            return self.estimator(v["$estimator"])
        if "$object" in v:
            module, _, qual = current_name(v["$object"]).partition(":")
            if not module.startswith(own_packages()):
                raise ModelFileError(f"{self.where}: names class {v['$object']!r}, which is not one of vsynth's")
            return getattr(importlib.import_module(module), qual)._from_json(self.value(v["value"]))
        return {k: self.value(x) for k, x in v.items()}

    def estimator(self, d: dict):
        name = current_name(d.get("class", ""))
        cls = RUNTIME.get(name)
        if cls is None:
            raise NoRuntime(f"{self.where}: {name} has no lip-sync runtime (lip-sync runs systems on the sound "
                                 f"and phones with a feedforward mapper); load it with TrainedSystem.load")
        params, state = self.value(d.get("params", {})), d.get("state")
        try:
            if cls is NumpyDNN:
                return NumpyDNN.from_saved(params, self.value(state))
            obj = cls.__new__(cls)
            obj.__dict__.update(params)
            if state is not None:
                obj._set_state(self.value(state))
            return obj
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, ModelFileError):
                raise
            raise ModelFileError(f"{self.where}: the fitted state of {name} is incomplete ({exc!r}); train the model "
                                 f"again") from None


class Pipeline:
    """A saved Pipeline of runtime steps: the features' ``transform``, then the mapper's ``predict``."""

    def __init__(self, steps):
        self.steps = steps

    def predict(self, X) -> list:
        data = list(X)
        for _, step in self.steps[:-1]:
            data = step.transform(data)
        return self.steps[-1][1].predict(data)


def load_model(path):
    """The runtime of a saved lip-sync estimator (``model.npz``)."""
    cfg, arrays = load_checked(path, "model", "train or build it again")
    if cfg.get("format") != FORMAT or cfg.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"{path}: not a vsynth model file of format {FORMAT} v{FORMAT_VERSION}; train or build "
                             f"it again")
    return _Tree(arrays, path).value(cfg["estimator"])


def load_shapes(path, render: bool = False):
    """The shape part of a saved AAM (``aam.npz``), a :class:`~common.aam.shapes.ShapeDecoder`; with ``render``
    all of it that draws a face, a :class:`~common.aam.decoding.AAMRenderer`."""
    cfg, arrays = load_checked(path, "AAM", "build it again")
    try:
        saved = cfg["estimator"]["$estimator"]
        if current_name(saved["class"]) != "common.aam.model:AAM" or saved.get("state") is None:
            raise KeyError("a fitted common.aam.model:AAM")
        state = _Tree(arrays, path).value(saved["state"])
        if render:
            from common.aam.decoding import AAMRenderer

            return AAMRenderer.from_state(state)
        return ShapeDecoder.from_state(state)
    except (KeyError, TypeError) as exc:
        raise ModelFileError(f"{path}: not a fitted AAM ({exc!r}); build it again") from None


class RuntimeSystem:
    """A model folder as lip-sync runs it without the training stack: what :class:`reports.model_folder.
    TrainedSystem` offers lip-sync (``info``, ``model``, ``aam``, ``path``, ``predict``), from the runtime
    parts."""

    def __init__(self, info: dict, model, aam, path: Path | None = None):
        self.info, self.model, self.aam, self.path = info, model, aam, path

    @classmethod
    def load(cls, path, render: bool = False) -> "RuntimeSystem":
        """A model folder's runtime; ``render``: with all of its AAM that draws the face (for :meth:`say`), not
        only its shapes. :class:`NoRuntime` for a system with no runtime here."""
        path = Path(path)
        info = checked_folder(path)
        return cls(info, load_model(path / "model.npz"), load_shapes(path / "aam.npz", render=render), path)

    name = property(lambda self: self.info["system"])
    fps = property(lambda self: float(self.info["fps"]))
    needs_reference = False

    @property
    def needs_audio(self) -> bool:
        """Whether the system maps each utterance's recording."""
        steps = getattr(self.model, "steps", None)
        return bool(steps) and isinstance(steps[0][1], AudioColumns)

    @property
    def needs_phones(self) -> bool:
        """Whether the system reads each utterance's phones (all but those on the sound alone)."""
        steps = getattr(self.model, "steps", None)
        return not self.needs_audio or getattr(steps[0][1], "phones", None) is not None

    def predict(self, utterances) -> list:
        """AAM tracks of timed utterances."""
        return self.model.predict(list(utterances))

    def say(self, text: str, out, scale: float | None = None, audio=None, utterance=None) -> dict:
        """Text (or a given timed utterance) -> rendered face mp4 (:func:`reports.model_folder.say`; loaded with
        ``render``)."""
        return say(self, text, out, scale=scale, audio=audio, utterance=utterance)
