"""A trained system as lip-sync runs it: :class:`LipSyncSystem`, the one object that owns a system's
calibration for the outputs animators read.

A model folder predicts AAM tracks: read as the NumPy runtime (:class:`reports.lipsync.runtime.RuntimeSystem`,
what :meth:`LipSyncSystem.load` gives: no scikit-learn, torch or pandas) or with its estimators
(:class:`reports.model_folder.TrainedSystem`, for calibrating and measuring). Lip-sync shows them through
what its folder's ``system.json`` adds (fitted by :mod:`reports.lipsync.calibration` when the shipped models
are built): the motion scale (each AAM coefficient's deviation from the speaker's mean widened to the real
face's spread, a mapper's output being smoother than a face), the lip-shape classifier (the Rhubarb shape
of each frame learnt from the speaker's tracked lips), and the rest pose (what the system predicts in a
second of silence, computed once: blendshapes weigh 0 there). The lip and jaw groups of the AAM's points
and the track -> points -> geometry chain are here once, for the batch outputs, ``rhubarb`` and live alike.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from common.audio import RATE
from common.errors import ModelFileError, VsynthError
from common.lipsync.classifier import LipShapeModel, lip_features
from common.lipsync.closures import ClosureDetector
from common.lipsync.geometry import geometry
from common.speech.recognise import utterance_from_phones
from reports.lipsync.runtime import RuntimeSystem
from reports.model_folder import TrainedSystem


def modelled_groups(aam) -> dict:
    """The lip and jaw groups of the AAM's modelled points (indices into its shapes).

    Parameters
    ----------
    aam : common.aam.AAM, fitted

    Returns
    -------
    dict ``{"outer_lip" | "inner_lip" | "jaw": [start, end]}``
    """
    pos = {p: i for i, p in enumerate(aam.modelled_)}
    return {k: [pos[a], pos[b - 1] + 1] for k, (a, b) in aam.landmark_groups_.items()
            if k in ("outer_lip", "inner_lip", "jaw") and a in pos}


class LipSyncSystem:
    """A trained system with its lip-sync calibration (see the module docstring).

    Parameters
    ----------
    trained : reports.lipsync.runtime.RuntimeSystem or reports.model_folder.TrainedSystem

    Attributes
    ----------
    aam : common.aam.AAM, the output space
    info : dict, ``system.json``
    groups : dict, the lip and jaw groups of the AAM's points (:func:`modelled_groups`)
    """

    def __init__(self, trained: TrainedSystem):
        self.trained = trained
        self.aam, self.info = trained.aam, trained.info
        self.groups = modelled_groups(self.aam)
        self._rest = None
        self._classifier = None          # (info's lip_shapes, its classifier), read when first used
        self._closures = None            # (info's closures, its detector), likewise

    @classmethod
    def load(cls, path, runtime: bool = True) -> "LipSyncSystem":
        """The system of a model folder: its NumPy runtime (:meth:`reports.lipsync.runtime.RuntimeSystem.load`),
        or with ``runtime=False`` its estimators and full AAM (:meth:`reports.model_folder.TrainedSystem.load`)."""
        return cls(RuntimeSystem.load(path) if runtime else TrainedSystem.load(path))

    name = property(lambda self: self.trained.name, doc="The system's name (``system.json``'s ``system``).")
    fps = property(lambda self: self.trained.fps, doc="Its frame rate.")
    path = property(lambda self: self.trained.path, doc="Its folder (None if not loaded from one).")
    needs_audio = property(lambda self: self.trained.needs_audio, doc="Whether it maps the recording.")
    needs_phones = property(lambda self: self.trained.needs_phones, doc="Whether it reads the phones.")
    model = property(lambda self: self.trained.model, doc="The fitted estimator.")

    def predict(self, utterances) -> list[np.ndarray]:
        """AAM tracks of timed utterances, as the model predicts them (no motion scale)."""
        return self.trained.predict(utterances)

    def for_animation(self, track: np.ndarray) -> np.ndarray:
        """A predicted track as the lip-sync outputs show it: with the folder's motion scale
        (``system.json``'s ``motion_scale``, :func:`reports.lipsync.calibration.motion_scale`) where it has one;
        the track itself otherwise."""
        ms = self.info.get("motion_scale")
        if not ms:
            return track
        mean, ratio = np.asarray(ms["mean"], np.float32), np.asarray(ms["ratio"], np.float32)
        return (mean + (np.asarray(track, np.float32) - mean) * ratio).astype(np.float32)

    def animate(self, utt) -> np.ndarray:
        """The track the lip-sync outputs show for one timed utterance: :meth:`predict`, then
        :meth:`for_animation`."""
        return self.for_animation(self.predict([utt])[0])

    def points(self, track: np.ndarray) -> np.ndarray:
        """The AAM's shape points of each frame of a track, ``(n_frames, n_points, 2)``."""
        return self.aam.inverse_transform([track])[0]

    def geometry(self, points: np.ndarray, rest: np.ndarray | None = None) -> dict:
        """:func:`common.lipsync.geometry.geometry` of points ``(n_frames, n_points, 2)`` in the AAM's lip
        and jaw groups, against ``rest`` (default the AAM's mean shape, what the classifier was fitted on)."""
        return geometry(points, self.groups, self.aam.shape_mean_.reshape(-1, 2) if rest is None else rest)

    def lip_shapes(self, track: np.ndarray, g: dict):
        """Each frame's lip shape (A-G) from the folder's classifier (``system.json``'s ``lip_shapes``,
        :mod:`common.lipsync.classifier`, fitted by :func:`reports.lipsync.calibration.fit_lip_shapes`) for a
        track as :meth:`for_animation` shows it and its geometry ``g`` against the AAM's mean; None where the
        folder has none (the thresholds of :func:`common.lipsync.shapes.shape_of` decide)."""
        state = self.info.get("lip_shapes")
        if not state:
            return None
        if self._classifier is None or self._classifier[0] is not state:   # read again if info was given another
            try:
                self._classifier = (state, LipShapeModel.from_dict(state))
            except VsynthError as exc:
                raise ModelFileError(f"{self.path or self.name}/system.json: its lip_shapes: {exc}; rebuild the "
                                     f"folder (python -m reports.lipsync.build --from-model)") from None
        return self._classifier[1].predict([lip_features(track, g)])[0]

    def closures(self, samples, rate: float, n: int, speech=None):
        """Each of ``n`` frames at ``rate``: whether the folder's closure detector (``system.json``'s
        ``closures``, :mod:`common.lipsync.closures`) hears the lips shut for an m, b or p there (``speech``: the
        frames that are not pauses, whose share it may close is bounded); None where the folder has none."""
        state = self.info.get("closures")
        if not state:
            return None
        if self._closures is None or self._closures[0] is not state:
            try:
                self._closures = (state, ClosureDetector(**state))
            except VsynthError as exc:
                raise ModelFileError(f"{self.path or self.name}/system.json: its closures: {exc}; rebuild the "
                                     f"folder (python -m reports.lipsync.build)") from None
        return self._closures[1].frames(samples, rate, n, speech)

    @property
    def rest_pose(self) -> np.ndarray:
        """The rest pose ``(n_points, 2)`` in the AAM's shape frame: what the system predicts in the middle of
        a second of silence (a pause for the systems on phones, a quiet room for those on sound), computed
        once. Blendshape weights are measured from it, so a pause weighs 0."""
        if self._rest is None:
            utt = utterance_from_phones([("sil", 0.0, 1.0)], self.fps, id="rest")
            if self.needs_audio:          # a quiet room (RMS 100 of 32767), not digital zeros, which no corpus has
                noise = np.random.default_rng(0).normal(0.0, 100.0, RATE)
                utt = utt.with_audio(np.round(noise).astype(np.int16))
            track = self.animate(utt)
            self._rest = self.points(track[len(track) // 2][None])[0].reshape(-1, 2)
        return self._rest

    def __repr__(self) -> str:
        return f"LipSyncSystem({self.name!r}, {str(self.path) if self.path else 'not saved'})"


def load(path) -> LipSyncSystem:
    """The lip-sync system of a model folder, refused with a clear message if there is none there."""
    if not (Path(path) / "system.json").is_file():
        raise VsynthError(f"{path}: no trained system there; train one (vsynth train DNN_PH --corpus CORPUS -o DIR)")
    return LipSyncSystem.load(path)
