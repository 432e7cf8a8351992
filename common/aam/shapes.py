"""The shape half of a fitted AAM with NumPy alone: AAM vectors -> lip and jaw points, in the template's frame
(neutral pose) or in the corpus's image where its plate has the face. It is what lip-sync needs of the
model (:meth:`common.aam.AAM.shape_only` keeps just it), and :class:`ShapeDecoder` reads it from a saved
AAM without importing the estimator, so the lip-sync runtime (:mod:`reports.lipsync.runtime`) imports no
scikit-learn. The AAM computes its shapes with these same functions."""

from __future__ import annotations

import numpy as np

from common.aam import procrustes as pr


def shape_params(vectors, comb_components: np.ndarray, comb_mean: np.ndarray, n_shape: int,
                 shape_weight: float) -> np.ndarray:
    """The shape parameters ``(n, n_shape)`` of AAM vectors: the combined PCA undone, its shape part unweighted."""
    vectors = np.atleast_2d(np.asarray(vectors, dtype=np.float64))
    parts = vectors @ comb_components + comb_mean
    return parts[:, :n_shape] / shape_weight


def shape_points(params: np.ndarray, shape_mean: np.ndarray, shape_components: np.ndarray,
                 pose_term: np.ndarray | None = None) -> np.ndarray:
    """Points ``(n, n_points, 2)`` of shape parameters (plus a pose's out-of-plane term, if any)."""
    flat = shape_mean + params @ shape_components
    if pose_term is not None:
        flat = flat + pose_term
    return flat.reshape(len(params), -1, 2)


def to_image(shapes: np.ndarray, s, R, t) -> np.ndarray:
    """Template-frame points ``(n, P, 2)`` in image pixels, through the inverse of per-frame similarities."""
    si, Ri, ti = pr.invert_batch(s, R, t)
    return pr.apply_batch(si, Ri, ti, shapes)


class ShapeDecoder:
    """The shape part of a saved AAM (see the module docstring).

    Attributes
    ----------
    shape_mean_ : array ``(2 n_modelled,)``, the mean shape (template pixels)
    n_components_ : int, the AAM vector's length
    modelled_ : list of int, the corpus's point indices the model holds
    landmark_groups_ : dict, the corpus's point groups
    image_size_ : tuple, the corpus's frame size
    corpus_name_ : str
    """

    @classmethod
    def from_state(cls, st: dict) -> "ShapeDecoder":
        """From a saved AAM's fitted state (``common.persist``'s ``state`` of an :class:`common.aam.AAM`)."""
        d = cls()
        d.shape_mean_, d.shape_components_ = np.asarray(st["shape_mean"]), np.asarray(st["shape_components"])
        d.n_shape_ = len(st["shape_var"])
        d.comb_mean_, d.comb_components_ = np.asarray(st["comb_mean"]), np.asarray(st["comb_components"])
        d.n_components_ = len(st["comb_var"])
        d.shape_weight_ = st["shape_weight"]
        d.plate_pose_ = tuple(np.asarray(x, dtype=np.float64) for x in st["plate_pose"])
        d.n_points_ = st["n_points"]
        groups = {k: list(v) for k, v in (st["landmark_groups"] or {"all": [0, d.n_points_]}).items()}
        d.landmark_groups_ = groups
        d.modelled_ = sorted({i for name, (a, b) in groups.items() if name != "reference" for i in range(a, b)})
        d.image_size_, d.corpus_name_ = tuple(st["image_size"]), st["corpus"]
        return d

    def inverse_transform(self, Y) -> list[np.ndarray]:
        """Shapes ``(n_frames, n_modelled, 2)`` in template pixels, neutral pose, for each AAM track."""
        return [shape_points(shape_params(y, self.comb_components_, self.comb_mean_, self.n_shape_,
                                          self.shape_weight_), self.shape_mean_, self.shape_components_) for y in Y]

    def shapes_in_image(self, vectors) -> np.ndarray:
        """The modelled landmarks in image pixels, the neutral pose placed where the plate's face is."""
        vectors = np.atleast_2d(vectors)
        shapes = self.inverse_transform([vectors])[0]
        s, R, t = (np.repeat(np.asarray(x)[:1], len(vectors), axis=0) for x in self.plate_pose_)
        return to_image(shapes, s, R, t)
