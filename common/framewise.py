"""A frame-wise ridge regression under the sequence-estimator contract: the simplest mapper from
linguistic features to AAM tracks, for grid searches over feature settings and as a floor for the deep
models."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import Ridge

from .errors import VsynthError


def _dense(seq) -> np.ndarray:
    return seq.toarray() if hasattr(seq, "toarray") else np.asarray(seq, dtype=np.float32)


class FramewiseRidge(RegressorMixin, BaseEstimator):
    """Ridge regression from each frame's feature vector to its AAM vector.

    Parameters
    ----------
    alpha : float
        L2 penalty.

    ``fit(X, y)``: X a list of per-utterance feature sequences (:class:`~common.features.FeatureSequence`
    or arrays ``(n_frames, n_features)``), y a list of ``(n_frames, n_dims)`` tracks. ``predict(X)`` returns
    a list of tracks. ``score`` is the mean Corr of the paper on the first 5 dimensions.
    """

    def __init__(self, alpha: float = 1.0):
        self.alpha = alpha

    def fit(self, X, y):
        X, y = list(X), list(y)
        if len(X) != len(y) or not X:
            raise VsynthError(f"need one track per utterance: {len(X)} feature sequences, {len(y)} tracks")
        for k, (a, b) in enumerate(zip(X, y)):
            if len(a) != len(b):
                raise VsynthError(f"utterance {k}: {len(a)} feature frames but the track has {len(b)} frames")
        self.model_ = Ridge(alpha=self.alpha).fit(np.concatenate([_dense(a) for a in X]),
                                                  np.concatenate([np.asarray(b) for b in y]))
        self.n_outputs_ = np.asarray(y[0]).shape[1]
        return self

    def predict(self, X):
        if not hasattr(self, "model_"):
            from sklearn.exceptions import NotFittedError

            raise NotFittedError("FramewiseRidge is not fitted")
        return [self.model_.predict(_dense(a)).astype(np.float32) for a in X]

    def score(self, X, y, sample_weight=None):
        from .metrics import evaluate

        return evaluate(list(y), self.predict(X))["corr_mean"]
