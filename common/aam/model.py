"""The active appearance model of the lower face (Cootes, Edwards and Taylor 2001), as the paper uses it.

Build (:meth:`AAM.fit`):

1. **Pose.** Where the landmarks include a ``reference`` group (GRID's nose and eye points), each frame's
   similarity transform onto the mean reference configuration (generalised Procrustes over the reference
   points) removes head pose and scale, and the lip and jaw points keep their movement relative to the head.
   Otherwise generalised Procrustes runs over the modelled (lip and jaw) points themselves.
2. **Template.** The mean aligned shape, scaled to ``template_width`` pixels wide, is the template; a
   Delaunay triangulation of it defines the piecewise-affine warp.
3. **Shape model.** PCA of the aligned shapes (template pixels), keeping ``variance`` of the variance.
4. **Appearance models.** Every training frame (grayscale) is warped to the template; the pixels of
   triangles inside the inner-lip contour form the inner-mouth region and the rest the jaw-and-lips region;
   each region gets its own PCA (``variance`` kept).
5. **Combined model.** Per frame ``[r * b_s, b_mouth, b_jaw]``, with ``r^2`` the ratio of the total
   appearance variance to the total shape variance (so that shape and pixel units weigh alike), and a final
   PCA keeping ``variance``: the AAM vector, about 30 numbers per frame in the paper.

Every PCA is computed from streamed sums (mean and scatter matrix, in float64) over all training frames,
so memory does not grow with the number of frames beyond the warped pixels, stored once as float16.

Inverse: AAM vector -> ``[r b_s, b_mouth, b_jaw]`` -> shape (template pixels) and appearance -> an image of
any size (:meth:`AAM.render`). The model is saved as one ``.npz`` of arrays plus a JSON config (no pickle).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sklearn.base import BaseEstimator

from ..errors import ModelFileError, VsynthError
from ..npzfile import load_checked, save_checked
from . import procrustes as pr
from .warp import Template, warp_template_to_shape

FORMAT_VERSION = 1


class AAMError(VsynthError):
    """Input the AAM cannot use (bad landmarks, frames of the wrong size, a model of another corpus)."""


def _pca(sum_x: np.ndarray, sum_xx: np.ndarray, n: int, variance: float):
    """Mean, components ``(k, d)`` and variances ``(k,)`` keeping ``variance`` of the total, from sums."""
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


def _gray(frame: np.ndarray) -> np.ndarray:
    if frame.ndim == 3:
        return frame[..., 0] * 0.299 + frame[..., 1] * 0.587 + frame[..., 2] * 0.114
    return frame


class AAM(BaseEstimator):
    """Active appearance model of the lower face (see the module docstring).

    Parameters
    ----------
    variance : float
        Fraction of variance kept by the shape, appearance and combined PCAs (the paper: 0.98).
    template_width : int
        Width of the template (mean shape) in pixels; sets the appearance resolution.

    Attributes
    ----------
    n_components_ : int
        Length of the AAM vector.
    dims_ : dict
        Components kept: ``shape``, ``mouth``, ``jaw``, ``combined``.
    template_ : Template
    """

    def __init__(self, variance: float = 0.98, template_width: int = 80):
        self.variance = variance
        self.template_width = template_width

    # --- input checks -------------------------------------------------------------------------------------
    def _check_landmarks(self, lm, k) -> np.ndarray:
        lm = np.asarray(lm, dtype=np.float64)
        if lm.ndim != 3 or lm.shape[2] != 2:
            raise AAMError(f"clip {k}: landmarks must be (n_frames, n_points, 2), got {lm.shape}")
        bad = ~np.isfinite(lm).all(axis=(1, 2))
        if bad.any():
            raise AAMError(f"clip {k}: landmarks of frame {int(np.flatnonzero(bad)[0])} contain NaN or inf; "
                           f"interpolate or drop those frames")
        spread = lm.std(axis=1).sum(1)
        if np.any(spread < 1e-6):
            raise AAMError(f"clip {k}: frame {int(np.flatnonzero(spread < 1e-6)[0])} is a degenerate shape "
                           f"(all points equal)")
        return lm

    def _check_frames(self, frames, lm, k):
        if len(frames) != len(lm):
            raise AAMError(f"clip {k}: {len(frames)} frames but {len(lm)} landmark frames")
        size = tuple(frames.shape[1:3][::-1])
        if hasattr(self, "image_size_") and size != self.image_size_:
            raise AAMError(f"clip {k}: frames are {size[0]}x{size[1]}, the model was built on "
                           f"{self.image_size_[0]}x{self.image_size_[1]} frames")

    def _groups(self, n_points, landmark_groups):
        groups = {k: list(v) for k, v in (landmark_groups or {"all": [0, n_points]}).items()}
        modelled = sorted({i for name, (a, b) in groups.items() if name != "reference" for i in range(a, b)})
        ref = list(range(*groups["reference"])) if "reference" in groups else []
        inner = list(range(*groups["inner_lip"])) if "inner_lip" in groups else []
        pos = {p: i for i, p in enumerate(modelled)}
        return groups, modelled, ref, [pos[i] for i in inner]

    # --- pose normalisation -------------------------------------------------------------------------------
    def _normalise(self, lm: np.ndarray):
        """Per-frame similarity image -> template coordinates, and the modelled points in template coords."""
        pts = lm[:, self.modelled_]
        if self.reference_:
            s, R, t = pr.similarity_batch(lm[:, self.reference_], self.ref_mean_)
        else:
            s, R, t = pr.similarity_batch(pts, self.align_mean_)
        s = s * self.t_scale_
        t = t * self.t_scale_ + self.t_offset_
        return (s, R, t), pr.apply_batch(s, R, t, pts)

    # --- fitting --------------------------------------------------------------------------------------------
    def fit(self, X, y=None, landmark_groups=None, corpus_name: str = ""):
        """Build the model from training clips.

        Parameters
        ----------
        X : list of (frames, landmarks)
            ``frames`` uint8 ``(n, h, w)`` or ``(n, h, w, 3)``, or a callable returning them (decoded on
            demand, so that clips need not all be in memory); ``landmarks`` ``(n, n_points, 2)`` pixels.
        landmark_groups : dict, optional
            Point index ranges (``outer_lip``, ``inner_lip``, ``jaw``, ``reference``); by default all
            points are modelled and there is no inner-mouth region.
        """
        if not X:
            raise AAMError("no training clips")
        lms = [self._check_landmarks(lm, k) for k, (_, lm) in enumerate(X)]
        n_points = lms[0].shape[1]
        if any(lm.shape[1] != n_points for lm in lms):
            raise AAMError("clips have different numbers of landmarks")
        self.landmark_groups_, self.modelled_, self.reference_, self.inner_lip_ = self._groups(n_points,
                                                                                              landmark_groups)
        self.n_points_ = n_points
        self.corpus_name_ = corpus_name
        allpts = np.concatenate(lms)
        if self.reference_:
            self.ref_mean_, _ = pr.generalised_procrustes(allpts[:, self.reference_])
        self.align_mean_, (s, R, t) = pr.generalised_procrustes(allpts[:, self.modelled_])
        if self.reference_:
            s, R, t = pr.similarity_batch(allpts[:, self.reference_], self.ref_mean_)
        aligned = pr.apply_batch(s, R, t, allpts[:, self.modelled_])
        mean = aligned.mean(0)
        lo, hi = mean.min(0), mean.max(0)
        self.t_scale_ = (self.template_width - 4) / (hi[0] - lo[0])
        self.t_offset_ = 2 - lo * self.t_scale_
        width = int(np.ceil((hi[0] - lo[0]) * self.t_scale_ + 4))
        height = int(np.ceil((hi[1] - lo[1]) * self.t_scale_ + 4))
        self.template_ = Template(mean * self.t_scale_ + self.t_offset_, (width, height), self.inner_lip_)
        tshapes = aligned * self.t_scale_ + self.t_offset_
        # shape model
        flat = tshapes.reshape(len(tshapes), -1)
        self.shape_mean_, self.shape_components_, self.shape_var_, shape_total = _pca(
            flat.sum(0), flat.T @ flat, len(flat), self.variance)
        # appearance: warp every frame once, keep as float16
        tpl = self.template_
        apps, first = [], True
        for k, ((frames, _), lm) in enumerate(zip(X, lms)):
            frames = frames() if callable(frames) else np.asarray(frames)
            if first:
                self.image_size_ = tuple(int(v) for v in frames.shape[1:3][::-1])
                self.channels_ = 1 if frames.ndim == 3 else 3
                first = False
            self._check_frames(frames, lm, k)
            pts = lm[:, self.modelled_]
            a = np.empty((len(frames), tpl.n_pixels), dtype=np.float16)
            for i in range(len(frames)):
                a[i] = tpl.sample(_gray(frames[i]), pts[i])
            apps.append(a)
        app = np.concatenate(apps)
        del apps
        regions = {"mouth": tpl.mouth, "jaw": ~tpl.mouth}
        self.app_ = {}
        app_total = 0.0
        for name, mask in regions.items():
            if not mask.any():
                self.app_[name] = (np.zeros(0), np.zeros((0, 0)), np.zeros(0))
                continue
            sx = np.zeros(mask.sum())
            sxx = np.zeros((mask.sum(), mask.sum()))
            for c0 in range(0, len(app), 4096):
                chunk = app[c0:c0 + 4096][:, mask].astype(np.float64)
                sx += chunk.sum(0)
                sxx += chunk.T @ chunk
            mean_a, comp, var, total = _pca(sx, sxx, len(app), self.variance)
            self.app_[name] = (mean_a, comp, var)
            app_total += total
        self.shape_weight_ = float(np.sqrt(app_total / shape_total))
        # combined model, streamed over chunks of frames
        sb, sbb = 0.0, 0.0
        for c0 in range(0, len(app), 4096):
            b = self._parts(flat[c0:c0 + 4096], app[c0:c0 + 4096])
            sb, sbb = sb + b.sum(0), sbb + b.T @ b
        self.comb_mean_, self.comb_components_, self.comb_var_, _ = _pca(sb, sbb, len(app), self.variance)
        self.n_components_ = len(self.comb_var_)
        self.dims_ = {"shape": len(self.shape_var_), "mouth": len(self.app_["mouth"][2]),
                      "jaw": len(self.app_["jaw"][2]), "combined": self.n_components_}
        return self

    def _parts(self, tshape_flat: np.ndarray, app: np.ndarray) -> np.ndarray:
        """``[r b_s, b_mouth, b_jaw]`` per frame."""
        bs = (tshape_flat - self.shape_mean_) @ self.shape_components_.T * self.shape_weight_
        out = [bs]
        for name, mask in (("mouth", self.template_.mouth), ("jaw", ~self.template_.mouth)):
            mean_a, comp, _ = self.app_[name]
            if len(mean_a):
                out.append((app[:, mask].astype(np.float64) - mean_a) @ comp.T)
        return np.concatenate(out, 1)

    def _split(self, parts: np.ndarray):
        ks, km = len(self.shape_var_), len(self.app_["mouth"][2])
        return parts[:, :ks] / self.shape_weight_, parts[:, ks:ks + km], parts[:, ks + km:]

    # --- projection (frames with landmarks) -------------------------------------------------------------
    def _require_fitted(self):
        if not hasattr(self, "n_components_"):
            from sklearn.exceptions import NotFittedError

            raise NotFittedError("this AAM is not built yet: call fit() or AAM.load()")

    def project(self, frames, landmarks) -> np.ndarray:
        """AAM vectors ``(n_frames, n_components)`` of frames with known landmarks."""
        self._require_fitted()
        lm = self._check_landmarks(landmarks, 0)
        if lm.shape[1] != self.n_points_:
            raise AAMError(f"landmarks have {lm.shape[1]} points, the model has {self.n_points_}; was it built "
                           f"on another corpus?")
        frames = frames() if callable(frames) else np.asarray(frames)
        self._check_frames(frames, lm, 0)
        _, tshapes = self._normalise(lm)
        pts = lm[:, self.modelled_]
        app = np.stack([self.template_.sample(_gray(frames[i]), pts[i]) for i in range(len(frames))])
        parts = self._parts(tshapes.reshape(len(lm), -1), app)
        return ((parts - self.comb_mean_) @ self.comb_components_.T).astype(np.float32)

    def transform(self, X) -> list[np.ndarray]:
        """AAM tracks of clips ``(frames, landmarks)``."""
        return [self.project(f, lm) for f, lm in X]

    def shape_params(self, landmarks) -> np.ndarray:
        """Shape-model parameters ``(n_frames, k_shape)`` of landmarks alone (no frames needed)."""
        self._require_fitted()
        _, ts = self._normalise(self._check_landmarks(landmarks, 0))
        return (ts.reshape(len(ts), -1) - self.shape_mean_) @ self.shape_components_.T

    # --- inverse ------------------------------------------------------------------------------------------
    def _unpack(self, vectors: np.ndarray):
        parts = np.atleast_2d(vectors) @ self.comb_components_ + self.comb_mean_
        bs, bm, bj = self._split(parts)
        shapes = (self.shape_mean_ + bs @ self.shape_components_).reshape(len(bs), -1, 2)
        app = np.empty((len(bs), self.template_.n_pixels))
        for name, b, mask in (("mouth", bm, self.template_.mouth), ("jaw", bj, ~self.template_.mouth)):
            mean_a, comp, _ = self.app_[name]
            if len(mean_a):
                app[:, mask] = mean_a + b @ comp
        return shapes, app

    def inverse_transform(self, Y) -> list[np.ndarray]:
        """Shapes ``(n_frames, n_modelled, 2)`` in template pixels for each AAM track."""
        self._require_fitted()
        return [self._unpack(np.asarray(y))[0] for y in Y]

    def shapes_in_image(self, vectors, transforms) -> np.ndarray:
        """Reconstructed modelled landmarks in image pixels, given each frame's pose (from :meth:`pose`)."""
        shapes, _ = self._unpack(np.asarray(vectors))
        s, R, t = pr.invert_batch(*transforms)
        return pr.apply_batch(s, R, t, shapes)

    def pose(self, landmarks):
        """Per-frame similarity image -> template coordinates (``s, R, t`` arrays)."""
        self._require_fitted()
        return self._normalise(self._check_landmarks(landmarks, 0))[0]

    def render(self, vectors, scale: float = 1.0) -> np.ndarray:
        """Images ``(n_frames, h, w)`` uint8 of AAM vectors, on the template canvas scaled by ``scale``."""
        self._require_fitted()
        shapes, app = self._unpack(np.asarray(vectors))
        tw, th = self.template_.size
        size = (int(round(tw * scale / 2)) * 2, int(round(th * scale / 2)) * 2)
        bg = float(np.median(self.app_["jaw"][0])) if len(self.app_["jaw"][0]) else 128.0
        out = np.empty((len(shapes), size[1], size[0]), dtype=np.uint8)
        for i in range(len(shapes)):
            img = warp_template_to_shape(self.template_, app[i], shapes[i] * scale, size, bg)
            out[i] = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        return out

    def write_video(self, vectors, path, fps: float, scale: float = 2.0, audio=None):
        """Render an AAM track ``(n_frames, n_components)`` to an mp4 (with optional audio, as
        :func:`common.video.write_video` takes it)."""
        from ..video import write_video

        return write_video(path, self.render(vectors, scale=scale), fps, audio=audio)

    def reconstruct_appearance(self, frames, landmarks):
        """Warped appearance of frames and its reconstruction from the AAM vector, ``(n, n_pix)`` each."""
        lm = self._check_landmarks(landmarks, 0)
        frames = frames() if callable(frames) else np.asarray(frames)
        pts = lm[:, self.modelled_]
        app = np.stack([self.template_.sample(_gray(frames[i]), pts[i]) for i in range(len(frames))])
        _, rec = self._unpack(self.project(frames, lm))
        return app, rec

    # --- persistence -----------------------------------------------------------------------------------------
    def _arrays(self) -> dict:
        a = {"shape_mean": self.shape_mean_, "shape_components": self.shape_components_,
             "shape_var": self.shape_var_, "align_mean": self.align_mean_,
             "template_mean": self.template_.mean_shape, "comb_mean": self.comb_mean_,
             "comb_components": self.comb_components_, "comb_var": self.comb_var_,
             "t_offset": np.asarray(self.t_offset_)}
        if self.reference_:
            a["ref_mean"] = self.ref_mean_
        for name, (m, c, v) in self.app_.items():
            a[f"{name}_mean"], a[f"{name}_components"], a[f"{name}_var"] = m, c, v
        return a

    def config(self) -> dict:
        return {"format": "vsynth-aam", "format_version": FORMAT_VERSION, "variance": self.variance,
                "template_width": self.template_width, "template_size": list(self.template_.size),
                "n_points": self.n_points_, "landmark_groups": self.landmark_groups_,
                "image_size": list(self.image_size_), "channels": self.channels_,
                "t_scale": self.t_scale_, "shape_weight": self.shape_weight_, "dims": self.dims_,
                "corpus": self.corpus_name_}

    def save(self, path) -> None:
        """One ``.npz``: arrays plus ``config`` (JSON) and a checksum of both."""
        self._require_fitted()
        save_checked(path, self.config(), self._arrays())

    @classmethod
    def load(cls, path) -> "AAM":
        path = Path(path)
        cfg, arrays = load_checked(path, "AAM", "build one with 'vsynth aam build'")
        if cfg.get("format") != "vsynth-aam" or cfg.get("format_version") != FORMAT_VERSION:
            raise ModelFileError(f"{path}: AAM format {cfg.get('format')} v{cfg.get('format_version')}, this vsynth "
                                 f"reads vsynth-aam v{FORMAT_VERSION}")
        m = cls(variance=cfg["variance"], template_width=cfg["template_width"])
        m.n_points_ = cfg["n_points"]
        m.landmark_groups_, m.modelled_, m.reference_, m.inner_lip_ = m._groups(m.n_points_, cfg["landmark_groups"])
        m.image_size_ = tuple(cfg["image_size"])
        m.channels_ = cfg["channels"]
        m.t_scale_ = cfg["t_scale"]
        m.shape_weight_ = cfg["shape_weight"]
        m.dims_ = cfg["dims"]
        m.corpus_name_ = cfg["corpus"]
        m.t_offset_ = arrays["t_offset"]
        m.shape_mean_, m.shape_components_, m.shape_var_ = (arrays["shape_mean"], arrays["shape_components"],
                                                            arrays["shape_var"])
        m.align_mean_ = arrays["align_mean"]
        if m.reference_:
            m.ref_mean_ = arrays["ref_mean"]
        m.app_ = {n: (arrays[f"{n}_mean"], arrays[f"{n}_components"], arrays[f"{n}_var"]) for n in ("mouth", "jaw")}
        m.comb_mean_, m.comb_components_, m.comb_var_ = (arrays["comb_mean"], arrays["comb_components"],
                                                         arrays["comb_var"])
        m.template_ = Template(arrays["template_mean"], tuple(cfg["template_size"]), m.inner_lip_)
        m.n_components_ = len(m.comb_var_)
        return m

    def check_corpus(self, corpus) -> None:
        """Raise :class:`AAMError` if ``corpus`` does not match what the model was built on."""
        info = corpus.info
        if info.n_points != self.n_points_ or tuple(info.image_size) != tuple(self.image_size_):
            raise AAMError(f"the AAM was built on corpus {self.corpus_name_!r} ({self.n_points_} landmarks, "
                           f"{self.image_size_[0]}x{self.image_size_[1]} frames) but corpus {info.name!r} has "
                           f"{info.n_points} landmarks and {info.image_size[0]}x{info.image_size[1]} frames; "
                           f"build an AAM on this corpus")


def corpus_clips(corpus, ids):
    """``(frames callable, landmarks)`` pairs for :meth:`AAM.fit` / :meth:`AAM.transform`."""
    return [((lambda u=u: corpus.frames(u)), corpus.landmarks(u)) for u in ids]
