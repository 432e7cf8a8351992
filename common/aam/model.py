"""The active appearance model of the lower face (Cootes, Edwards and Taylor 2001), as the paper uses it, with
head pose taken out for real video.

Build (:meth:`AAM.fit`):

1. **Alignment.** Generalised Procrustes over the modelled (lip and jaw) points removes translation, scale
   and rotation in the image plane: the paper's normalisation. With ``head_pose="similarity"`` and a
   ``reference`` landmark group (GRID's nose and eye points), each frame's similarity onto the mean reference
   configuration is used instead (the lip and jaw points keep their size relative to the head).
2. **Out-of-plane pose** (``head_pose="regression"``, the default where there are reference points): turning
   and nodding still change the aligned shape and the warped appearance. Pose features read from the
   reference points, and a quadratic regression of shape and appearance on them fitted on the training
   frames, take that effect out before the PCAs (:mod:`common.aam.pose`); rendering can put it back.
3. **Template.** The mean aligned shape (``template_shape="open"``: the mean of the most open quarter of
   the frames), scaled to ``template_width`` pixels wide, is the template; a Delaunay triangulation of it
   defines the piecewise-affine warp. On a real face (reference points) the face region stops below the nose
   (``face_region``), which the paper leaves out because it "introduces noise into the model".
4. **Shape model.** PCA of the aligned, pose-free shapes (template pixels), keeping ``variance``.
5. **Appearance models.** Every training frame (luminance, BT.601 Y) is warped to the template and, for real
   video, smoothed by a Gaussian of ``appearance_sigma`` template pixels (2 by default: below that scale
   tracked video holds compression noise and the misregistration of jittering landmarks, which took 98% of
   the variance to hundreds of dimensions); the pixels of triangles inside the inner-lip contour form the
   inner-mouth region and the rest the jaw-and-lips region. For real video each frame is normalised for
   global lighting (``photometric``, :mod:`common.aam.light`: Cootes et al.'s gain and offset, measured on the
   skin outside the lips and applied to both regions). Each region, its pose effect removed, gets its own
   PCA (``variance`` kept).
6. **Combined model.** Per frame ``[r * b_s, b_mouth, b_jaw]``, with ``r^2`` the ratio of the total
   appearance variance to the total shape variance (so that shape and pixel units weigh alike), and a final
   PCA keeping ``variance``: the AAM vector, 30 numbers per frame in the paper.
7. **Appearance decoder.** What a frame looks like is rendered from its AAM vector (and pose) by a linear
   decoder fitted by least squares on a sample of training frames: the unsmoothed luminance (normalised for
   the light, which rendering puts back: the clip's own, the plate's or the neutral one) and, for colour
   video, the chroma (BT.601 Cb, Cr) of every template pixel. The PCA reconstruction of the smoothed
   appearance is one linear map of the same vector; the decoder is the best one for the full-resolution,
   colour image, so a predicted track renders sharp and in colour while the AAM vector stays the paper's.
8. **Plate.** One training frame, the one nearest the average pose and the average face, is kept whole: a
   rendered track is drawn onto it (:meth:`AAM.render_frames`), so ``vsynth say`` shows the speaker's face
   with the synthesised mouth.

Every PCA is computed from streamed sums (mean and scatter matrix, in float64) over all training frames,
so memory does not grow with the number of frames beyond the warped pixels, stored once as float16.

Inverse: AAM vector -> ``[r b_s, b_mouth, b_jaw]`` -> shape (template pixels) and appearance, plus the pose
effect of a chosen pose -> an image (:meth:`AAM.render` on the template canvas, :meth:`AAM.render_frames` in
the video's own frame). The model is saved as one ``.npz`` of arrays plus a JSON config (no pickle).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sklearn.base import BaseEstimator

from ..errors import AAMError, VsynthError
from ..npzfile import load_checked
from ..persist import Persistent, loaded
from . import pose as posemod
from . import procrustes as pr
from .building import Building, _clip
from .decoding import Decoding
from .light import Light
from .pose import Pose
from .render import Rendering, _gray

FORMAT_VERSION = 4       # 1: vsynth-aam files; 2: never released; 3: common.persist; 4: photometric normalisation


class AAM(Building, Decoding, Rendering, Persistent, BaseEstimator):
    """Active appearance model of the lower face (see the module docstring).

    Parameters
    ----------
    variance : float
        Fraction of variance kept by the shape, appearance and combined PCAs (the paper: 0.98).
    template_width : int
        Width of the template (mean shape) in pixels; sets the appearance resolution.
    head_pose : {"auto", "similarity", "regression"}
        How head pose is removed: ``similarity`` in the image plane only (the paper), ``regression``
        (:mod:`common.aam.pose`), needs a ``reference`` landmark group; ``auto`` picks ``regression`` where
        there is one.
    pose_components : int
        Out-of-plane pose features read from the reference points.
    pose_smoothing : float
        Gaussian smoothing of the pose features over time, seconds.
    template_shape : {"mean", "open"}
        The template: the mean aligned shape, or the mean of the most open quarter of the training frames
        (needs ``outer_lip`` and ``inner_lip`` groups), so that the inside of the mouth keeps its pixels.
    face_region : {"auto", "hull", "lower"}
        The appearance region: the hull of the landmarks, or (``lower``) only below the nose, from 60% of the
        way from the nose tip to the upper lip (needs ``reference`` and ``outer_lip``); ``auto`` picks
        ``lower`` where there are reference points.
    appearance_sigma : "auto" or float >= 0
        Gaussian smoothing of the warped appearance, template pixels; ``auto``: 2 where the pose regression
        is used (tracked video), 0 otherwise.
    photometric : {"auto", "cootes", "none"}
        Normalisation of each frame's global lighting (:mod:`common.aam.light`): ``cootes``, a gain and offset
        per frame measured on the skin; ``auto`` picks it for real video (where the pose regression is used)
        and none for rendered corpora whose light does not change (the built-in speaker).
    light_smoothing : float
        Gaussian smoothing of the measured light over time, seconds.

    Attributes
    ----------
    n_components_ : int
        Length of the AAM vector.
    dims_ : dict
        Components kept: ``shape``, ``mouth``, ``jaw``, ``combined``.
    explained_ : dict
        Share of each PCA's total variance that its kept components hold, and ``combined_first5``.
    head_pose_ : str
        The pose removal used (``similarity`` or ``regression``).
    photometric_ : str
        The light normalisation used (``cootes`` or ``none``).
    template_ : Template

    Examples
    --------
    >>> from common.examples import toy_clips
    >>> clips, groups = toy_clips(3)                   # three sentences of the virtual speaker
    >>> aam = AAM().fit(clips, landmark_groups=groups)
    >>> track = aam.transform(clips[:1])[0]           # one AAM vector per frame
    >>> track.shape == (len(clips[0][1]), aam.n_components_), aam.inverse_transform([track])[0].shape[1:]
    (True, (34, 2))
    """

    def __init__(self, variance: float = 0.98, template_width: int = 80, head_pose: str = "auto",
                 pose_components: int = 2, pose_smoothing: float = 0.1, template_shape: str = "mean",
                 face_region: str = "auto", appearance_sigma="auto", photometric: str = "auto",
                 light_smoothing: float = 1.0):
        self.variance = variance
        self.template_width = template_width
        self.head_pose = head_pose
        self.pose_components = pose_components
        self.pose_smoothing = pose_smoothing
        self.template_shape = template_shape
        self.face_region = face_region
        self.appearance_sigma = appearance_sigma
        self.photometric = photometric
        self.light_smoothing = light_smoothing

    # --- input checks -------------------------------------------------------------------------------------
    def _check_landmarks(self, lm, where) -> np.ndarray:
        lm = np.asarray(lm, dtype=np.float64)
        if lm.ndim != 3 or lm.shape[2] != 2:
            raise AAMError(f"{where}: landmarks must be (n_frames, n_points, 2), got {lm.shape}")
        bad = ~np.isfinite(lm).all(axis=(1, 2))
        if bad.any():
            raise AAMError(f"{where}: landmarks of frame {int(np.flatnonzero(bad)[0])} contain NaN or inf; "
                           f"interpolate or drop those frames")
        spread = lm.std(axis=1).sum(1)
        if np.any(spread < 1e-6):
            raise AAMError(f"{where}: frame {int(np.flatnonzero(spread < 1e-6)[0])} is a degenerate shape "
                           f"(all points equal)")
        if getattr(self, "head_pose_", None) == "regression":
            try:
                posemod.check_reference(lm[:, self.reference_], where)
            except VsynthError as exc:
                raise AAMError(str(exc)) from None
        return lm

    def _check_frames(self, frames, lm, where):
        if len(frames) != len(lm):
            raise AAMError(f"{where}: {len(frames)} frames but {len(lm)} landmark frames")
        size = tuple(frames.shape[1:3][::-1])
        if hasattr(self, "image_size_") and size != self.image_size_:
            raise AAMError(f"{where}: frames are {size[0]}x{size[1]}, the model was built on "
                           f"{self.image_size_[0]}x{self.image_size_[1]} frames")

    def _appearance_sigma(self) -> float:
        """``appearance_sigma``, with ``"auto"``: 2 template pixels for tracked real video (a corpus with reference
        points), none otherwise (see the module docstring)."""
        if self.appearance_sigma == "auto":
            return 2.0 if self.head_pose_ == "regression" else 0.0
        try:
            sigma = float(self.appearance_sigma)
        except (TypeError, ValueError):
            sigma = -1.0
        if sigma < 0:
            raise AAMError(f"appearance_sigma must be 'auto' or a number >= 0, got {self.appearance_sigma!r}")
        return sigma

    def _pose_method(self) -> str:
        if self.head_pose not in ("auto", "similarity", "regression"):
            raise AAMError(f"pose must be 'auto', 'similarity' or 'regression', got {self.head_pose!r}")
        if self.head_pose == "regression" and len(self.reference_) < 3:
            raise AAMError("head_pose='regression' needs a 'reference' landmark group of at least 3 points "
                           "(points that move with the head, not the mouth); use head_pose='similarity'")
        if self.head_pose == "auto":
            return "regression" if len(self.reference_) >= 3 else "similarity"
        return self.head_pose

    def _photometric_method(self) -> str:
        if self.photometric not in ("auto", "cootes", "none"):
            raise AAMError(f"photometric must be 'auto', 'cootes' or 'none', got {self.photometric!r}")
        try:
            ok = float(self.light_smoothing) >= 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise AAMError(f"light_smoothing must be a number of seconds >= 0, got {self.light_smoothing!r}")
        if self.photometric == "auto":
            return "cootes" if self.head_pose_ == "regression" else "none"
        return self.photometric

    def _similarity(self, lm: np.ndarray):
        """Per-frame similarity image -> template coordinates, and the reference residuals (or None).

        With the pose regression the lip and jaw points are aligned on themselves, as the paper normalises
        them, and the reference points, aligned on their own mean, give the out-of-plane pose; with plain
        similarity alignment the reference points (where there are some) place the face."""
        resid = None
        if self.head_pose_ == "regression":
            _, resid = posemod.residuals(lm[:, self.reference_], self.ref_mean_)
            s, R, t = pr.similarity_batch(lm[:, self.modelled_], self.align_mean_)
        elif self.reference_:
            s, R, t = pr.similarity_batch(lm[:, self.reference_], self.ref_mean_)
        else:
            s, R, t = pr.similarity_batch(lm[:, self.modelled_], self.align_mean_)
        return (s * self.t_scale_, R, t * self.t_scale_ + self.t_offset_), resid

    def _pose_of(self, lm: np.ndarray) -> tuple[Pose, np.ndarray]:
        """The pose of a clip's checked landmarks and its modelled points in template coordinates."""
        (s, R, t), resid = self._similarity(lm)
        feats = self.pose_model_.features(resid) if self.head_pose_ == "regression" else None
        return Pose(s, R, t, feats), pr.apply_batch(s, R, t, lm[:, self.modelled_])

    # --- fitting --------------------------------------------------------------------------------------------
    def _parts(self, tshape_flat: np.ndarray, app: np.ndarray) -> np.ndarray:
        """``[r b_s, b_mouth, b_jaw]`` per frame (pose-free shapes and appearances)."""
        bs = (tshape_flat - self.shape_mean_) @ self.shape_components_.T * self.shape_weight_
        out = [bs]
        for name, mask in (("mouth", self.template_.mouth), ("jaw", ~self.template_.mouth)):
            mean_a, comp, _ = self.app_[name]
            if len(mean_a):
                out.append((app[:, mask].astype(np.float64) - mean_a) @ comp.T)
        return np.concatenate(out, 1)

    # --- projection (frames with landmarks) -------------------------------------------------------------
    def _require_fitted(self):
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "n_components_", msg="this AAM is not built yet: call fit() or AAM.load()")

    def _sample(self, frames, lm, smooth: bool = True) -> np.ndarray:
        """Warped luminance ``(n, n_pix)`` of frames, smoothed by ``appearance_sigma`` unless ``smooth`` is off."""
        self._refuse_shape_only("fit frames")
        pts = lm[:, self.modelled_]
        app = np.stack([self.template_.sample(_gray(frames[i]), pts[i]) for i in range(len(frames))])
        return self.template_.smooth(app, self._appearance_sigma()) if smooth else app

    def _checked(self, frames, landmarks, where):
        lm = self._check_landmarks(landmarks, where)
        if lm.shape[1] != self.n_points_:
            raise AAMError(f"{where}: landmarks have {lm.shape[1]} points, the model has {self.n_points_}; was it "
                           f"built on another corpus?")
        frames = frames() if callable(frames) else np.asarray(frames)
        self._check_frames(frames, lm, where)
        return frames, lm

    def project(self, frames, landmarks, where: str = "clip") -> np.ndarray:
        """AAM vectors ``(n_frames, n_components)`` of a clip's frames with known landmarks."""
        self._require_fitted()
        frames, lm = self._checked(frames, landmarks, where)
        pose, tshapes = self._pose_of(lm)
        flat = tshapes.reshape(len(lm), -1)
        app = self._sample(frames, lm).astype(np.float64)
        if self.photometric_ == "cootes":
            app = self.light_model_.measure(app[:, self.skin_], where).normalise(app)
        D = self._design(pose, len(lm))
        if D is not None:
            flat = flat - D @ self.pose_shape_
            app = app - D @ self.pose_app_
        parts = self._parts(flat, app)
        return ((parts - self.comb_mean_) @ self.comb_components_.T).astype(np.float32)

    def transform(self, X) -> list[np.ndarray]:
        """AAM tracks of clips ``(frames, landmarks[, utterance id])``."""
        out = []
        for k, item in enumerate(X):
            frames, lm, where = _clip(item, k)
            out.append(self.project(frames, lm, where))
        return out

    def shape_params(self, landmarks) -> np.ndarray:
        """Shape-model parameters ``(n_frames, k_shape)`` of landmarks alone (no frames needed)."""
        self._require_fitted()
        lm = self._check_landmarks(landmarks, "clip")
        pose, ts = self._pose_of(lm)
        flat = ts.reshape(len(ts), -1)
        D = self._design(pose, len(lm))
        if D is not None:
            flat = flat - D @ self.pose_shape_
        return (flat - self.shape_mean_) @ self.shape_components_.T

    def pose(self, landmarks) -> Pose:
        """Each frame's pose (placement in the image and out-of-plane features) from its landmarks."""
        self._require_fitted()
        return self._pose_of(self._check_landmarks(landmarks, "clip"))[0]

    def light(self, frames, landmarks, where: str = "clip") -> Light:
        """Each frame's global light (:mod:`common.aam.light`; neutral for a model without normalisation), to
        render a track in a clip's own light."""
        self._require_fitted()
        frames, lm = self._checked(frames, landmarks, where)
        if self.photometric_ != "cootes":
            return Light.neutral(len(lm))
        return self.light_model_.measure(self._sample(frames, lm)[:, self.skin_], where)

    def appearance_params(self, frames, landmarks, where: str = "clip") -> dict[str, np.ndarray]:
        """The two appearance models' parameters of a clip, ``{"mouth": (n, k_mouth), "jaw": (n, k_jaw)}``
        (light and pose normalised as for :meth:`project`)."""
        v = self.project(frames, landmarks, where)
        _, bm, bj = self._decoded(v)
        return {"mouth": bm, "jaw": bj}

    # --- inverse ------------------------------------------------------------------------------------------
    def reconstruct_appearance(self, frames, landmarks, vectors=None, pose: Pose | None = None,
                               light: Light | None = None):
        """Warped luminance of frames and what the model renders of it from its AAM vector (with the frames' own
        pose and light), ``(n, n_pix)`` each; ``vectors``, ``pose`` and ``light``, when the caller has them
        (:meth:`project`, :meth:`pose`, :meth:`light` of the same frames), are not computed again."""
        frames, lm = self._checked(frames, landmarks, "clip")
        app = self._sample(frames, lm, smooth=False)
        rec = self._appearance(self.project(frames, lm) if vectors is None else vectors,
                               self._pose_of(lm)[0] if pose is None else pose,
                               self.light(frames, lm) if light is None else light)
        if rec.ndim == 3:
            rec = _gray(rec)
        return app, rec

    def shape_only(self) -> "AAM":
        """A copy with only what turns AAM vectors into shapes, which is all lip-sync needs: the shape model,
        the combined PCA, the template's geometry and the plate's pose, without the appearance models, the
        appearance decoder or the plate image (no face). :meth:`inverse_transform` and
        :meth:`shapes_in_image` give exactly what this model gives; rendering and fitting frames refuse it."""
        import copy

        self._require_fitted()
        m = copy.copy(self)
        m.app_ = {n: (np.zeros(0), np.zeros((0, 0)), np.asarray(v[2])) for n, v in self.app_.items()}
        m.decoder_, m.plate_ = None, None
        if self.head_pose_ == "regression":
            m.pose_app_ = np.zeros((self.pose_app_.shape[0], 0))
        m.shape_only_ = True
        return m

    # --- persistence (common.persist) ---------------------------------------------------------------------------
    def _get_state(self) -> dict:
        state = {"shape_mean": self.shape_mean_, "shape_components": self.shape_components_,
                 "shape_var": self.shape_var_, "align_mean": self.align_mean_,
                 "template_mean": self.template_.mean_shape, "template_size": list(self.template_.size),
                 "template_top": self.template_.top, "template_saved": self.template_.saved(),
                 "comb_mean": self.comb_mean_,
                 "comb_components": self.comb_components_, "comb_var": self.comb_var_,
                 "t_offset": np.asarray(self.t_offset_), "t_scale": self.t_scale_, "plate": self.plate_,
                 "plate_pose": [self.plate_pose_.s, self.plate_pose_.R, self.plate_pose_.t],
                 "head_pose": self.head_pose_, "n_points": self.n_points_, "landmark_groups": self.landmark_groups_,
                 "image_size": list(self.image_size_), "channels": self.channels_, "source_scale": self.source_scale_,
                 "shape_weight": self.shape_weight_, "dims": self.dims_, "explained": self.explained_,
                 "corpus": self.corpus_name_, "decoder": self.decoder_,
                 "ref_mean": self.ref_mean_ if self.reference_ else None,
                 "app": {name: list(v) for name, v in self.app_.items()}}
        if self.head_pose_ == "regression":
            state["pose_model"] = [self.pose_model_.config(), self.pose_model_.arrays()]
            state["pose_shape"], state["pose_app"] = self.pose_shape_, self.pose_app_
        state["photometric"] = self.photometric_
        state["shape_only"] = bool(getattr(self, "shape_only_", False))
        if self.photometric_ == "cootes":
            state["light_model"] = [self.light_model_.config(), self.light_model_.arrays()]
            state["skin"] = self.skin_
            state["plate_light"] = [self.plate_light_.gain, self.plate_light_.offset]
        return state

    @classmethod
    def load(cls, path) -> "AAM":
        """A saved model (:mod:`common.persist`). Files of the earlier format 1 (``vsynth-aam``, before pose
        regression, colour and the plate) still load and work as the gray, similarity-aligned models they are."""
        cfg, arrays = load_checked(path, "AAM", "build one with 'vsynth aam build'")
        if cfg.get("format") == "vsynth-aam":
            from .legacy import load_format1

            return load_format1(cls, path, cfg, arrays)
        return cls._as_own(loaded(cfg, arrays, Path(path)), path)       # read and checked once

    def check_corpus(self, corpus) -> None:
        """Raise :class:`AAMError` if ``corpus`` does not match what the model was built on."""
        info = corpus.info
        if info.n_points != self.n_points_ or tuple(info.image_size) != tuple(self.image_size_):
            raise AAMError(f"the AAM was built on corpus {self.corpus_name_!r} ({self.n_points_} landmarks, "
                           f"{self.image_size_[0]}x{self.image_size_[1]} frames) but corpus {info.name!r} has "
                           f"{info.n_points} landmarks and {info.image_size[0]}x{info.image_size[1]} frames; "
                           f"build an AAM on this corpus")
