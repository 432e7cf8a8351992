"""What a fitted AAM does with an AAM vector, with NumPy and SciPy alone: its shape (:meth:`Decoding._shapes`)
and, with :class:`~common.aam.render.Rendering`, its image. :class:`~common.aam.AAM` (the estimator, on
scikit-learn's base) inherits it; :class:`AAMRenderer` is the same code set from a saved model's state
without the estimator, so ``vsynth say`` renders a face without importing scikit-learn
(:mod:`reports.lipsync.runtime`)."""

from __future__ import annotations

import numpy as np

from ..errors import AAMError
from .light import Light, LightModel
from .pose import Pose, PoseRegression
from .render import Rendering
from .shapes import shape_points, to_image
from .warp import Template


class Decoding:
    """AAM vectors -> shapes and appearance parameters, and a saved state read back (mixed into
    :class:`~common.aam.AAM` and :class:`AAMRenderer`)."""

    def _groups(self, n_points, landmark_groups):
        groups = {k: list(v) for k, v in (landmark_groups or {"all": [0, n_points]}).items()}
        modelled = sorted({i for name, (a, b) in groups.items() if name != "reference" for i in range(a, b)})
        ref = list(range(*groups["reference"])) if "reference" in groups else []
        inner = list(range(*groups["inner_lip"])) if "inner_lip" in groups else []
        pos = {p: i for i, p in enumerate(modelled)}
        return groups, modelled, ref, [pos[i] for i in inner]

    def _design(self, pose: Pose | None, n: int) -> np.ndarray | None:
        if self.head_pose_ != "regression":
            return None
        return self.pose_model_.design(None if pose is None else pose.features, n)

    def _split(self, parts: np.ndarray):
        ks, km = len(self.shape_var_), len(self.app_["mouth"][2])
        return parts[:, :ks] / self.shape_weight_, parts[:, ks:ks + km], parts[:, ks + km:]

    def _pose_design(self, pose: Pose | None, n: int) -> np.ndarray | None:
        """The design matrix of ``pose``'s out-of-plane effect, None for the neutral pose (``pose`` None or
        without features) or a model without pose regression."""
        return None if pose is None or pose.features is None else self._design(pose, n)

    def _decoded(self, vectors: np.ndarray):
        """``(b_s, b_mouth, b_jaw)`` of AAM vectors (the inverse of :meth:`_parts` and the combined PCA)."""
        vectors = np.atleast_2d(np.asarray(vectors, dtype=np.float64))
        return self._split(vectors @ self.comb_components_ + self.comb_mean_)

    def _shapes(self, vectors: np.ndarray, pose: Pose | None = None) -> np.ndarray:
        """Shapes (template pixels) of AAM vectors, with ``pose``'s out-of-plane effect (None: neutral)."""
        bs, _, _ = self._decoded(vectors)
        D = self._pose_design(pose, len(bs))
        return shape_points(bs, self.shape_mean_, self.shape_components_, None if D is None else D @ self.pose_shape_)

    def _pca_appearance(self, vectors: np.ndarray, pose: Pose | None = None, light: Light | None = None) -> np.ndarray:
        """The appearance PCAs' reconstruction of AAM vectors, with ``pose``'s out-of-plane effect and under
        ``light`` (None: neutral)."""
        _, bm, bj = self._decoded(vectors)
        app = np.empty((len(bm), self.template_.n_pixels))
        for name, b, mask in (("mouth", bm, self.template_.mouth), ("jaw", bj, ~self.template_.mouth)):
            mean_a, comp, _ = self.app_[name]
            if len(mean_a):
                app[:, mask] = mean_a + b @ comp
        D = self._pose_design(pose, len(bm))
        app = app if D is None else app + D @ self.pose_app_
        return app if light is None else light.apply(app)

    def inverse_transform(self, Y) -> list[np.ndarray]:
        """Shapes ``(n_frames, n_modelled, 2)`` in template pixels, neutral pose, for each AAM track."""
        self._require_fitted()
        return [self._shapes(np.asarray(y)) for y in Y]

    def shapes_in_image(self, vectors, pose: Pose | None = None) -> np.ndarray:
        """Reconstructed modelled landmarks in image pixels, with each frame's pose (from :meth:`pose`; None:
        the neutral pose placed where the plate's face is)."""
        self._require_fitted()
        vectors = np.atleast_2d(vectors)
        if pose is None:
            pose = Pose.repeat(self.plate_pose_, len(vectors))
        if len(pose) != len(vectors):
            raise AAMError(f"{len(vectors)} AAM vectors but a pose of {len(pose)} frames")
        return to_image(self._shapes(vectors, pose), pose.s, pose.R, pose.t)

    def _refuse_shape_only(self, what: str) -> None:
        if getattr(self, "shape_only_", False):
            raise AAMError(f"this AAM of {self.corpus_name_!r} is its shape part only (a lip-sync model's): it cannot "
                           f"{what}; use the full AAM (vsynth aam build, or a model folder from vsynth train)")

    def _set_state(self, st: dict) -> None:
        self.head_pose_ = st["head_pose"]
        self.n_points_ = st["n_points"]
        self.landmark_groups_, self.modelled_, self.reference_, self.inner_lip_ = self._groups(
            self.n_points_, st["landmark_groups"])
        self.image_size_, self.channels_ = tuple(st["image_size"]), st["channels"]
        self.t_scale_, self.t_offset_, self.shape_weight_ = st["t_scale"], st["t_offset"], st["shape_weight"]
        self.source_scale_, self.dims_, self.explained_ = st["source_scale"], st["dims"], st["explained"]
        self.corpus_name_ = st["corpus"]
        self.shape_mean_, self.shape_components_, self.shape_var_ = (st["shape_mean"], st["shape_components"],
                                                                     st["shape_var"])
        self.align_mean_ = st["align_mean"]
        if self.reference_:
            self.ref_mean_ = st["ref_mean"]
        self.app_ = {n: tuple(v) for n, v in st["app"].items()}
        self.comb_mean_, self.comb_components_, self.comb_var_ = (st["comb_mean"], st["comb_components"],
                                                                  st["comb_var"])
        # models saved before the template kept its triangulation (template_saved) triangulate it again
        self.template_ = Template(st["template_mean"], tuple(st["template_size"]), self.inner_lip_, st["template_top"],
                                  saved=st.get("template_saved"))
        if self.head_pose_ == "regression":
            self.pose_model_ = PoseRegression.from_saved(*st["pose_model"])
            self.pose_shape_, self.pose_app_ = st["pose_shape"], st["pose_app"]
        self.decoder_, self.plate_ = st["decoder"], st["plate"]
        self.plate_pose_ = Pose(*st["plate_pose"], None)
        # models saved before photometric normalisation (format 3) have none, and work as they did
        self.photometric_ = st.get("photometric", "none")
        self.plate_light_ = Light.neutral(1)
        if self.photometric_ == "cootes":
            self.light_model_ = LightModel.from_saved(*st["light_model"])
            self.skin_ = np.asarray(st["skin"], dtype=bool)
            self.plate_light_ = Light(*(np.asarray(x, dtype=np.float64) for x in st["plate_light"]))
        self.shape_only_ = bool(st.get("shape_only", False))
        self.n_components_ = len(self.comb_var_)


class AAMRenderer(Decoding, Rendering):
    """A saved AAM's decoding and drawing (its shapes, :meth:`render`, :meth:`render_frames`,
    :meth:`write_video`), read from the model's fitted state without the estimator: the same methods as
    :class:`~common.aam.AAM`'s, so the same images."""

    @classmethod
    def from_state(cls, st: dict) -> "AAMRenderer":
        """From a saved AAM's fitted state (``common.persist``'s ``state`` of an :class:`common.aam.AAM`)."""
        r = cls()
        r._set_state(st)
        return r

    def _require_fitted(self):
        """Always fitted: it is made from a fitted model's state."""
