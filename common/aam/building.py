"""Building an AAM from training clips: :meth:`Building.fit`, in its steps (the method is in
:mod:`common.aam.model`'s docstring): the point groups, the Procrustes alignment and the template, the pose
regression's effect on the shape, the shape PCA, every frame warped once, the light normalisation, the pose
effect on the appearance, each region's appearance PCA, the combined PCA, the decoder, the plate. A mixin of
:class:`common.aam.AAM`, which holds what a built model does."""

from __future__ import annotations

import numpy as np

from ..errors import AAMError
from . import pose as posemod
from . import procrustes as pr
from .light import Light, LightModel
from .pose import Pose, PoseRegression
from .render import _chroma
from .warp import Template, point_in_polygon

DECODER_FRAMES = 20000     # training frames (evenly spaced) from which the appearance decoder is fitted


def _pca(sum_x: np.ndarray, sum_xx: np.ndarray, n: int, variance: float):
    """Mean, components ``(k, d)``, variances ``(k,)`` keeping ``variance`` of the total, and the total."""
    mean = sum_x / n
    cov = sum_xx / n - np.outer(mean, mean)
    cov = (cov + cov.T) / 2
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    evals = np.maximum(evals[order], 0)
    evecs = evecs[:, order]
    total = evals.sum()
    if total <= 0:
        raise AAMError("the training data do not vary: every frame is the same")
    k = int(np.searchsorted(np.cumsum(evals) / total, variance) + 1)
    k = min(k, len(evals))
    # a sign convention so that repeated builds give identical components
    signs = np.sign(evecs[np.abs(evecs).argmax(0), np.arange(evecs.shape[1])])
    evecs = evecs * signs
    return mean, evecs[:, :k].T.copy(), evals[:k].copy(), float(total)


def _solve(gram: np.ndarray, rhs: np.ndarray, ridge: float = 1e-6) -> np.ndarray:
    """Least-squares coefficients from normal equations, with a ridge relative to the diagonal's mean."""
    lam = ridge * max(float(np.mean(np.diag(gram))), 1e-12)
    return np.linalg.solve(gram + lam * np.eye(len(gram)), rhs)


def _solve_decoder(gram: np.ndarray, rhs: np.ndarray, ridge: float = 1e-6) -> np.ndarray:
    """The decoder's least squares: each input's ridge relative to its own scale and none on the intercept
    (column 0), so that inputs of very different scales (AAM coefficients, light features) are each barely
    regularised and the mean appearance is reproduced exactly."""
    lam = ridge * np.maximum(np.diag(gram), 1e-12)
    lam[0] = 0.0
    return np.linalg.solve(gram + np.diag(lam), rhs)


def _clip(item, k):
    """``(frames, landmarks, where)`` of one training clip, ``where`` naming it in errors."""
    if len(item) == 3:
        return item[0], item[1], f"utterance {item[2]}"
    return item[0], item[1], f"clip {k}"



class _TrainingFrames:
    """The training frames as fit's later steps read them: the warped appearances (float16) with the pose
    effect taken out, and the pose-free shapes (flattened, template pixels)."""

    def __init__(self, app, flat, design, pose_app):
        self.app, self.flat, self.design, self.pose_app = app, flat, design, pose_app

    def __len__(self) -> int:
        return len(self.app)

    def rows(self, rows) -> np.ndarray:
        a = self.app[rows].astype(np.float64)
        return a if self.design is None else a - self.design[rows] @ self.pose_app

    def chunk(self, c0: int) -> np.ndarray:
        return self.rows(slice(c0, c0 + 4096))


class Building:
    """:meth:`fit` and its steps (see the module docstring).

    A mixin: its parameters and fitted attributes are those of :class:`common.aam.AAM`. It has no parameters
    of its own (hence no Parameters section): :meth:`fit` reads the host's ``variance``, ``template_width``,
    ``head_pose``, ``pose_components``, ``pose_smoothing``, ``template_shape``, ``face_region``,
    ``appearance_sigma``, ``photometric`` and ``light_smoothing``.

    Attributes
    ----------
    head_pose_, photometric_ : str
        The pose removal and the light normalisation used (``"auto"`` resolved).
    n_points_ : int
        Landmarks per frame.
    corpus_name_ : str
        As given to :meth:`fit`.
    landmark_groups_ : dict of str to list of int
        As given to :meth:`fit` (default: one group ``all`` of every point); the modelled points are those of
        every group but ``reference``.
    image_size_ : tuple ``(width, height)``
        Of the training frames; ``channels_`` (int) is 1 for gray frames, 3 for colour.
    align_mean_ : array ``(n_modelled, 2)``
        The Procrustes mean of the modelled points (centred, unit norm); ``ref_mean_`` that of the
        ``reference`` points, where there are any.
    template_ : Template
        The shape the frames are warped to, in template pixels.
    shape_mean_, shape_components_, shape_var_ : arrays ``(2 n_modelled,)``, ``(n_shape, 2 n_modelled)``, ``(n_shape,)``
        The shape PCA (x and y of each point in turn, template pixels).
    app_ : dict
        ``mouth`` and ``jaw``: each region's appearance PCA ``(mean, components, var)``.
    shape_weight_ : float
        ``r``, the weight of the shape parameters in the combined model.
    comb_mean_, comb_components_, comb_var_ : arrays
        The combined PCA; ``n_components_``, ``dims_`` and ``explained_`` as :class:`common.aam.AAM` has them.
    decoder_ : float32 array ``(n_inputs, n_pix * channels_)``
        The appearance decoder's coefficients: rows for 1, the AAM vector, the pose regression's terms and the
        light's two features (the last two where used), columns for the ``template_.n_pixels`` pixel values
        of each channel.
    plate_ : uint8 array ``(height, width)`` or ``(height, width, 3)``
        The training frame rendered tracks are drawn onto, with its ``plate_pose_`` and ``plate_light_``.
    pose_model_, pose_shape_, pose_app_
        The pose regression and its effect on the shape and on the appearance (``head_pose_ == "regression"``).
    light_model_, skin_
        The :class:`~common.aam.light.LightModel` and the template pixels it measures
        (``photometric_ == "cootes"``).

    Examples
    --------
    >>> import numpy as np
    >>> from common.aam import AAM
    >>> from common.examples import toy_face
    >>> frames, lm, groups = toy_face(12)                   # 12 frames of the virtual face
    >>> aam = AAM(template_width=40).fit([(frames, lm, "u0")], landmark_groups=groups)
    >>> track = aam.transform([(frames, lm)])[0]
    >>> aam.head_pose_, aam.photometric_, aam.dims_["combined"] == aam.n_components_, track.shape[0]
    ('similarity', 'none', True, 12)
    """

    def _skin_mask(self) -> np.ndarray:
        """Template pixels on which the light is measured: outside the outer lip contour (the jaw-and-lips
        region without the lips where there is an ``outer_lip`` group)."""
        tpl = self.template_
        skin = ~tpl.mouth
        if "outer_lip" in self.landmark_groups_:
            a, b = self.landmark_groups_["outer_lip"]
            poly = tpl.mean_shape[[self.modelled_.index(i) for i in range(a, b)]]
            skin &= ~point_in_polygon(poly, tpl.pixels)
        if skin.sum() < 16:
            raise AAMError("photometric normalisation needs skin outside the lips in the face region; the template "
                           "has almost none (use photometric='none')")
        return skin

    # --- pose normalisation -------------------------------------------------------------------------------
    def fit(self, X, y=None, landmark_groups=None, corpus_name: str = "", fps: float | None = None):
        """Build the model from training clips.

        Parameters
        ----------
        X : list of (frames, landmarks) or (frames, landmarks, utterance id)
            ``frames`` uint8 ``(n, h, w)`` or ``(n, h, w, 3)``, or a callable returning them (decoded on
            demand, so that clips need not all be in memory); ``landmarks`` ``(n, n_points, 2)`` pixels.
        y : None
            Not used (the scikit-learn signature).
        landmark_groups : dict, optional
            Point index ranges (``outer_lip``, ``inner_lip``, ``jaw``, ``reference``); by default all
            points are modelled and there is no inner-mouth region.
        corpus_name : str
            Stored with the model, for the message of :meth:`check_corpus`.
        fps : float, optional
            Frame rate of the clips; needed for the pose regression's and the light normalisation's smoothing
            (seconds).

        Returns
        -------
        self

        Raises
        ------
        AAMError
            If there are no clips, the clips' landmark counts or colour differ, a frame rate is needed and not
            given, a parameter is out of its range, the training data do not vary, or a frame's light cannot be
            measured.
        """
        clips, lms = self._fit_inputs(X, landmark_groups, corpus_name, fps)
        allpts = np.concatenate(lms)
        flat = self._fit_template(allpts)
        design, gram, flat = self._fit_pose_shape(lms, flat, fps)
        self.shape_mean_, self.shape_components_, self.shape_var_, shape_total = _pca(
            flat.sum(0), flat.T @ flat, len(flat), self.variance)
        app, raw, raw_rows = self._warp_training_frames(clips, lms, len(allpts))
        light = self._fit_light(app, clips, lms, fps)
        if light is not None:
            self._normalise_training_light(app, raw, raw_rows, light)
        if design is not None:     # the pose effect on the appearance, from streamed normal equations
            rhs = np.zeros((design.shape[1], self.template_.n_pixels))
            for c0 in range(0, len(app), 4096):      # the design is centred, so no mean is needed
                rhs += design[c0:c0 + 4096].T @ app[c0:c0 + 4096].astype(np.float64)
            self.pose_app_ = _solve(gram, rhs)
        data = _TrainingFrames(app, flat, design, self.pose_app_ if design is not None else None)
        self._fit_regions(data, shape_total)
        self._fit_combined(data)
        self._fit_decoder(data, raw, raw_rows, light)
        self._choose_plate(clips, lms, design, lambda rows: self._training_vectors(data, rows), light)
        return self

    # --- the steps of fit -----------------------------------------------------------------------------------
    def _fit_inputs(self, X, landmark_groups, corpus_name, fps):
        """The clips and their checked landmarks; the point groups, the pose and light methods (refused before
        any work where they need a frame rate that is not given)."""
        if not X:
            raise AAMError("no training clips")
        clips = [_clip(item, k) for k, item in enumerate(X)]
        first_lm = np.asarray(clips[0][1])
        n_points = first_lm.shape[1] if first_lm.ndim == 3 else 0
        self.landmark_groups_, self.modelled_, self.reference_, self.inner_lip_ = self._groups(n_points,
                                                                                              landmark_groups)
        method = self._pose_method()
        self.head_pose_ = method
        self.photometric_ = self._photometric_method()
        self._appearance_sigma()
        if method == "regression" and self.pose_smoothing and not fps:
            raise AAMError("the pose regression smooths over time: give the clips' frame rate (fit(..., fps=...))")
        if self.photometric_ == "cootes" and self.light_smoothing and not fps:
            raise AAMError("the light normalisation smooths over time: give the clips' frame rate (fit(..., fps=...))")
        lms = [self._check_landmarks(lm, where) for _, lm, where in clips]
        if any(lm.shape[1] != n_points for lm in lms):
            raise AAMError("clips have different numbers of landmarks")
        self.n_points_ = n_points
        self.corpus_name_ = corpus_name
        return clips, lms

    def _fit_template(self, allpts) -> np.ndarray:
        """Procrustes alignment of every frame's points, the template they are warped to; returns the aligned
        shapes in template pixels, one flattened row per frame."""
        if self.reference_:
            self.ref_mean_, _ = pr.generalised_procrustes(allpts[:, self.reference_])
        self.align_mean_, (s, R, t) = pr.generalised_procrustes(allpts[:, self.modelled_])
        if self.reference_ and self.head_pose_ == "similarity":
            s, R, t = pr.similarity_batch(allpts[:, self.reference_], self.ref_mean_)
        aligned = pr.apply_batch(s, R, t, allpts[:, self.modelled_])
        mean = aligned.mean(0)
        base = self._template_base(aligned, allpts)
        lo, hi = mean.min(0), mean.max(0)
        self.t_scale_ = (self.template_width - 4) / (hi[0] - lo[0])
        self.source_scale_ = float(np.median(1.0 / (s * self.t_scale_)))     # image pixels per template pixel
        blo, bhi = np.minimum(lo, base.min(0)), np.maximum(hi, base.max(0))
        self.t_offset_ = 2 - blo * self.t_scale_
        width = int(np.ceil((bhi[0] - blo[0]) * self.t_scale_ + 4))
        height = int(np.ceil((bhi[1] - blo[1]) * self.t_scale_ + 4))
        base_t = base * self.t_scale_ + self.t_offset_
        tip = None
        if self.reference_:     # the nose tip (first reference point), on average, in template pixels
            tip = pr.apply_batch(s, R, t, allpts[:, self.reference_[:1]]).mean((0, 1)) * self.t_scale_ + self.t_offset_
        self.template_ = Template(base_t, (width, height), self.inner_lip_, self._region_top(base_t, tip))
        tshapes = aligned * self.t_scale_ + self.t_offset_
        return tshapes.reshape(len(tshapes), -1)

    def _fit_pose_shape(self, lms, flat, fps):
        """With the pose regression: its features per clip and their effect on the shape, taken out of the
        shapes; returns ``(design, its Gram matrix, pose-free shapes)`` (None, None, shapes without it)."""
        if self.head_pose_ != "regression":
            return None, None, flat
        resid = [posemod.residuals(lm[:, self.reference_], self.ref_mean_)[1] for lm in lms]
        self.pose_model_ = PoseRegression(self.pose_components, self.pose_smoothing).fit(resid, fps)
        design = np.concatenate([self.pose_model_.design(self.pose_model_.features(r), len(r)) for r in resid])
        gram = design.T @ design
        self.pose_shape_ = _solve(gram, design.T @ flat)      # the design is centred
        return design, gram, flat - design @ self.pose_shape_

    def _warp_training_frames(self, clips, lms, n_frames):
        """Every frame warped once to the template, smoothed, as float16 ``(n_frames, n_pix)``; and the
        unsmoothed luminance (and chroma) of an even sample of frames for the decoder, with their rows."""
        tpl = self.template_
        every = max(1, int(np.ceil(n_frames / DECODER_FRAMES)))
        apps, raw, raw_rows, offset = [], [], [], 0
        for k, ((frames, _, where), lm) in enumerate(zip(clips, lms)):
            frames = frames() if callable(frames) else np.asarray(frames)
            if k == 0:
                self.image_size_ = tuple(int(v) for v in frames.shape[1:3][::-1])
                self.channels_ = 1 if frames.ndim == 3 else 3
            self._check_frames(frames, lm, where)
            if (frames.ndim == 4) != (self.channels_ == 3):
                raise AAMError(f"{where}: frames are {'colour' if frames.ndim == 4 else 'gray'}, earlier clips "
                               f"are not")
            unsmoothed = self._sample(frames, lm, smooth=False)
            apps.append(tpl.smooth(unsmoothed, self._appearance_sigma()).astype(np.float16))
            pts = lm[:, self.modelled_]
            for i in range(-offset % every, len(frames), every):
                val = unsmoothed[i][:, None]
                if self.channels_ == 3:
                    val = np.concatenate([val, tpl.sample(_chroma(frames[i]), pts[i])], 1)
                raw.append(val.T.ravel().astype(np.float16))
                raw_rows.append(offset + i)
            offset += len(frames)
        return np.concatenate(apps), raw, raw_rows

    def _normalise_training_light(self, app, raw, raw_rows, light) -> None:
        """Each warped frame (and each decoder sample's luminance) put in the neutral light, in place."""
        for c0 in range(0, len(app), 4096):
            sl = slice(c0, c0 + 4096)
            app[sl] = light[sl].normalise(app[sl].astype(np.float32)).astype(np.float16)
        n_pix = self.template_.n_pixels
        for j, row in enumerate(raw_rows):
            raw[j][:n_pix] = light[row].normalise(raw[j][None, :n_pix].astype(np.float32))[0]

    def _fit_regions(self, data, shape_total) -> None:
        """The appearance PCA of each region (mouth, jaw), on the pose-free appearances, and the weight that
        puts shape and appearance on one scale (Cootes: the square root of their variances' ratio)."""
        tpl = self.template_
        regions = {"mouth": tpl.mouth, "jaw": ~tpl.mouth}
        self.app_ = {}
        app_total = 0.0
        self.explained_ = {"shape": float(self.shape_var_.sum() / shape_total)}
        for name, mask in regions.items():
            if not mask.any():
                self.app_[name] = (np.zeros(0), np.zeros((0, 0)), np.zeros(0))
                continue
            sx = np.zeros(mask.sum())
            sxx = np.zeros((mask.sum(), mask.sum()))
            for c0 in range(0, len(data), 4096):
                part = data.chunk(c0)[:, mask]
                sx += part.sum(0)
                sxx += part.T @ part
            mean_a, comp, var, total = _pca(sx, sxx, len(data), self.variance)
            self.app_[name] = (mean_a, comp, var)
            self.explained_[name] = float(var.sum() / total)
            app_total += total
        self.shape_weight_ = float(np.sqrt(app_total / shape_total))

    def _fit_combined(self, data) -> None:
        """The combined PCA of ``[r b_s, b_mouth, b_jaw]``, streamed over chunks of frames."""
        sb, sbb = 0.0, 0.0
        for c0 in range(0, len(data), 4096):
            b = self._parts(data.flat[c0:c0 + 4096], data.chunk(c0))
            sb, sbb = sb + b.sum(0), sbb + b.T @ b
        self.comb_mean_, self.comb_components_, self.comb_var_, comb_total = _pca(sb, sbb, len(data), self.variance)
        self.n_components_ = len(self.comb_var_)
        self.explained_["combined"] = float(self.comb_var_.sum() / comb_total)
        self.explained_["combined_first5"] = float(self.comb_var_[:5].sum() / comb_total)
        self.dims_ = {"shape": len(self.shape_var_), "mouth": len(self.app_["mouth"][2]),
                      "jaw": len(self.app_["jaw"][2]), "combined": self.n_components_}

    def _training_vectors(self, data, rows) -> np.ndarray:
        """AAM vectors of training frames ``rows``."""
        rows = np.asarray(rows)
        parts = self._parts(data.flat[rows], data.rows(rows))
        return (parts - self.comb_mean_) @ self.comb_components_.T

    def _fit_decoder(self, data, raw, raw_rows, light) -> None:
        """The decoder: unsmoothed luminance (and chroma) as a linear function of [1, AAM vector, pose design]
        (and the light), least squares over the sampled frames."""
        rows = np.array(raw_rows)
        A = self._decoder_inputs(self._training_vectors(data, rows),
                                 data.design[rows] if data.design is not None else None,
                                 light[rows] if light is not None else None)
        rhs = np.zeros((A.shape[1], len(raw[0])))
        V = np.stack(raw)
        for c0 in range(0, len(V), 4096):
            rhs += A[c0:c0 + 4096].T @ V[c0:c0 + 4096].astype(np.float64)
        self.decoder_ = _solve_decoder(A.T @ A, rhs).astype(np.float32)

    def _fit_light(self, app, clips, lms, fps) -> Light | None:
        """The light model on the warped training frames, and each frame's light (None without normalisation)."""
        if self.photometric_ != "cootes":
            return None
        self.skin_ = self._skin_mask()
        bounds, start = [], 0
        for (_, _, where), lm in zip(clips, lms):
            bounds.append((start, start + len(lm), where))
            start += len(lm)
        skin = app[:, self.skin_]
        self.light_model_ = LightModel(self.light_smoothing).fit(skin, bounds, fps or 1.0)
        return self.light_model_.measure_all(skin, bounds)

    def _choose_plate(self, clips, lms, design, vectors, light) -> None:
        """Keep the training frame nearest the average pose, the average face and the average light (see the
        module docstring)."""
        rows = np.arange(0, sum(len(lm) for lm in lms), max(1, sum(len(lm) for lm in lms) // 2000))
        v = vectors(rows) / np.sqrt(self.comb_var_)
        score = (v ** 2).mean(1)
        if design is not None:
            f = np.concatenate([self.pose_model_.features(posemod.residuals(lm[:, self.reference_],
                                                                            self.ref_mean_)[1]) for lm in lms])
            score = score + (f[rows] ** 2).mean(1)
        if light is not None:
            lf = light[rows].features()
            score = score + ((lf / np.maximum(lf.std(0), 1e-9)) ** 2).mean(1)
        best = int(rows[np.argmin(score)])
        ends = np.cumsum([len(lm) for lm in lms])
        k = int(np.searchsorted(ends, best, side="right"))
        i = best - (ends[k - 1] if k else 0)
        frames = clips[k][0]() if callable(clips[k][0]) else np.asarray(clips[k][0])
        self.plate_ = np.ascontiguousarray(frames[i]).astype(np.uint8)
        pose, _ = self._pose_of(lms[k][i:i + 1])
        self.plate_pose_ = Pose(pose.s, pose.R, pose.t, None)
        self.plate_light_ = light[best] if light is not None else Light.neutral(1)

    def _template_base(self, aligned: np.ndarray, allpts: np.ndarray) -> np.ndarray:
        """The shape the frames are warped to: the mean shape, or (``template_shape="open"``) the mean of the
        most open quarter of the training frames, so that the inside of the mouth keeps its pixels."""
        if self.template_shape not in ("mean", "open"):
            raise AAMError(f"template_shape must be 'mean' or 'open', got {self.template_shape!r}")
        if self.template_shape == "mean":
            return aligned.mean(0)
        from common.lipsync.geometry import lip_aperture

        g = self.landmark_groups_
        if "outer_lip" not in g or "inner_lip" not in g:
            raise AAMError("template_shape='open' needs the outer_lip and inner_lip landmark groups")
        ap = lip_aperture(allpts, g)
        return aligned[ap >= np.quantile(ap, 0.75)].mean(0)

    def _region_top(self, base_t: np.ndarray, tip) -> float:
        """First template row of the face region: with reference points (a real face) the region stops below
        the nose, 60% of the way from the nose tip down to the top of the upper lip (the paper leaves the nose
        out: it "introduces noise into the model"); otherwise the whole hull of the landmarks."""
        region = self.face_region
        if region not in ("auto", "hull", "lower"):
            raise AAMError(f"face_region must be 'auto', 'hull' or 'lower', got {region!r}")
        if region == "auto":
            region = "lower" if len(self.reference_) >= 3 and "outer_lip" in self.landmark_groups_ else "hull"
        if region == "hull":
            return 0.0
        if tip is None or "outer_lip" not in self.landmark_groups_:
            raise AAMError("face_region='lower' needs a reference group (its first point the nose tip) and outer_lip")
        a, b = self.landmark_groups_["outer_lip"]
        lip_top = base_t[[self.modelled_.index(i) for i in range(a, b)], 1].min()
        return float(max(0.0, tip[1] + 0.6 * (lip_top - tip[1])))


def corpus_clips(corpus, ids):
    """``(frames callable, landmarks, utterance id)`` triples for :meth:`AAM.fit` / :meth:`AAM.transform`.

    Parameters
    ----------
    corpus : Corpus
    ids : list of str

    Returns
    -------
    list of tuple
        One per id; the frames are decoded when the callable is called.

    Examples
    --------
    >>> import types
    >>> import numpy as np
    >>> corpus = types.SimpleNamespace(frames=lambda uid: np.zeros((3, 4, 4), np.uint8),
    ...                                landmarks=lambda uid: np.zeros((3, 5, 2)))     # a stand-in for a Corpus
    >>> clips = corpus_clips(corpus, ["u0", "u1"])
    >>> len(clips), clips[1][0]().shape, clips[1][1].shape, clips[1][2]
    (2, (3, 4, 4), (3, 5, 2), 'u1')
    """
    return [((lambda u=u: corpus.frames(u)), corpus.landmarks(u), u) for u in ids]
