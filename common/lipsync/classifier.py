"""The mouth shape of each frame learnt from a real face: a classifier from a predicted track to the Rhubarb
shape its speaker's tracked lips make at that frame.

:func:`common.lipsync.shapes.frame_shapes` names a frame's shape from the predicted geometry with fixed thresholds
(:data:`common.lipsync.shapes.THRESHOLDS`). A mapper trained on squared error predicts the mean mouth of what the
sound allows, and where the tracked lips straddle a threshold (a speaker at rest sits near the line between
closed, A, and barely open, B) the shape of the mean mouth is not the most likely shape. ``LipShapes`` learns
the decision instead: a multinomial logistic regression (scikit-learn's) from each frame's predicted AAM
vector and its geometry (:func:`lip_features`) to the shape that :func:`~common.lipsync.shapes.frame_shapes` gives the
tracked lips of the same frame, fitted on a corpus's training recordings as the lip-sync system predicts them.
Its lip shapes replace the thresholds' A-G decision; rest (X) and /l/ (H) stay the rules'
(``frame_shapes(..., lips=...)``). One frame in, one shape out: no lookahead, so live lip-sync can use it.
The fitted state is a few hundred numbers, kept in a model folder's ``system.json`` (:meth:`LipShapes.to_dict`).
Learning it (scikit-learn) is :mod:`common.lipsync.learning`; running it (NumPy only) is here.
"""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError

GEOMETRY = ("opening", "width", "lower_thick")
"""The geometry (:func:`common.lipsync.geometry`) beside the AAM vector in :func:`lip_features`."""


def lip_features(track: np.ndarray, g: dict) -> np.ndarray:
    """Each frame's input to :class:`LipShapes`: the AAM vector and the :data:`GEOMETRY` of its shape.

    Parameters
    ----------
    track : array ``(n_frames, n_dims)``, a predicted AAM track (as the lip-sync outputs show it)
    g : dict, :func:`common.lipsync.geometry` of the track's shapes

    Returns
    -------
    array ``(n_frames, n_dims + 3)``, float64

    Examples
    --------
    >>> g = {"opening": [0.1, 0.2], "width": [1.0, 0.9], "lower_thick": [1.0, 1.0]}
    >>> lip_features(np.zeros((2, 2)), g).tolist()
    [[0.0, 0.0, 0.1, 1.0, 1.0], [0.0, 0.0, 0.2, 0.9, 1.0]]
    """
    track = np.asarray(track, np.float64)
    cols = [np.asarray(g[k], np.float64)[: len(track)] for k in GEOMETRY]
    short = [k for k, c in zip(GEOMETRY, cols) if len(c) < len(track)]
    if short:
        raise VsynthError(f"the geometry's {short[0]} covers {len(cols[GEOMETRY.index(short[0])])} frames, the "
                          f"track {len(track)}: give the geometry of the track's own shapes")
    return np.column_stack([track, *cols])


class LipShapeModel:
    """A fitted lip-shape classifier's decision with NumPy alone: standardised features, linear scores, the
    best class (:class:`common.lipsync.learning.LipShapes` learns it; this is what lip-sync runs). Read from a
    model folder's ``system.json`` by :meth:`from_dict`.

    Attributes
    ----------
    classes_ : array of str, the shapes seen in training
    mean_, scale_ : arrays ``(n_features,)``, the standardisation of the features
    coef_ : array ``(n_classes, n_features)``, intercept_ : array ``(n_classes,)``, the linear scores
    n_features_in_ : int
    train_agreement_ : float, the share of training frames whose shape it predicts

    Examples
    --------
    >>> d = {"classes": ["A", "C"], "mean": [0.1], "scale": [0.1], "coef": [[-1.0], [1.0]], "intercept": [0.0, 0.0]}
    >>> LipShapeModel.from_dict(d).predict([np.array([[0.02], [0.28]])])[0].tolist()
    ['A', 'C']
    """

    def _decide(self, Xa: np.ndarray) -> np.ndarray:
        scores = ((Xa - self.mean_) / self.scale_) @ self.coef_.T + self.intercept_
        return self.classes_[np.argmax(scores, axis=1)]

    def predict(self, X) -> list[np.ndarray]:
        """Each utterance's shapes: one array of shape letters per array of features in ``X``."""
        _require_fitted(self)
        out = []
        for i, a in enumerate(X):
            a = np.asarray(a, np.float64)
            if a.ndim != 2 or a.shape[1] != self.n_features_in_:
                raise VsynthError(f"utterance {i}: features of shape {a.shape}; expected (n_frames, "
                                  f"{self.n_features_in_})")
            out.append(self._decide(a))
        return out

    def to_dict(self) -> dict:
        """The fitted state as plain lists (for ``system.json``); :meth:`from_dict` reads it back."""
        _require_fitted(self)
        return {"classes": self.classes_.tolist(), "mean": self.mean_.tolist(), "scale": self.scale_.tolist(),
                "coef": self.coef_.tolist(), "intercept": self.intercept_.tolist(),
                "train_agreement": self.train_agreement_, "params": self.get_params()}

    @classmethod
    def from_dict(cls, d: dict) -> "LipShapeModel":
        """A fitted classifier from :meth:`to_dict`'s output; a malformed one raises :class:`VsynthError`."""
        try:
            clf = cls.__new__(cls)
            clf.__dict__.update(d.get("params", {}))
            clf.classes_ = np.asarray(d["classes"], str)
            clf.mean_, clf.scale_ = np.asarray(d["mean"], np.float64), np.asarray(d["scale"], np.float64)
            clf.coef_, clf.intercept_ = np.asarray(d["coef"], np.float64), np.asarray(d["intercept"], np.float64)
            clf.train_agreement_ = float(d.get("train_agreement", np.nan))
        except (KeyError, TypeError, ValueError) as exc:
            raise VsynthError(f"a lip-shape classifier's state is malformed ({exc})") from None
        n = len(clf.mean_)
        if clf.coef_.shape != (len(clf.classes_), n) or clf.scale_.shape != (n,) or \
                clf.intercept_.shape != (len(clf.classes_),):
            raise VsynthError(f"a lip-shape classifier's state is malformed: {len(clf.classes_)} classes, "
                              f"{n} features, coefficients of shape {clf.coef_.shape}")
        clf.n_features_in_ = n
        return clf


def _require_fitted(clf) -> None:
    if "coef_" not in clf.__dict__:
        from sklearn.exceptions import NotFittedError

        raise NotFittedError("this lip-shape classifier is not fitted: call fit() first")
