"""A frame-wise ridge regression under the sequence-estimator contract: the simplest mapper from
linguistic features to AAM tracks, for grid searches over feature settings and as a floor for the deep
models."""

from __future__ import annotations

import numpy as np
from sklearn.linear_model import Ridge

from .estimator import SequenceRegressor


def _dense(seq) -> np.ndarray:
    return seq.toarray() if hasattr(seq, "toarray") else np.asarray(seq, dtype=np.float32)


class FramewiseRidge(SequenceRegressor):
    """Ridge regression from each frame's feature vector to its AAM vector.

    Parameters
    ----------
    alpha : float
        L2 penalty.

    Attributes
    ----------
    model_ : sklearn.linear_model.Ridge
    n_dims_ : int

    ``fit(X, y)``: X a list of per-utterance feature sequences (:class:`~common.features.linguistic.FeatureSequence`
    or arrays ``(n_frames, n_features)``), y a list of ``(n_frames, n_dims)`` tracks. ``predict(X)`` returns
    a list of float32 tracks. ``score`` is :meth:`common.estimator.SequenceRegressor.score`.

    Examples
    --------
    >>> import numpy as np
    >>> X = [np.eye(5, 2, dtype=np.float32)]
    >>> model = FramewiseRidge(alpha=1e-6).fit(X, [X[0] @ np.full((2, 5), 2.0)])
    >>> np.round(model.predict(X)[0][0], 3)
    array([2., 2., 2., 2., 2.], dtype=float32)
    """

    _fitted_attr = "model_"

    def __init__(self, alpha: float = 1.0):
        self.alpha = alpha

    def fit(self, X, y):
        X, y = self._check_sequences(X, y, dtype=None)
        self.model_ = Ridge(alpha=self.alpha).fit(np.concatenate([_dense(a) for a in X]), np.concatenate(y))
        self.n_dims_ = y[0].shape[1]
        return self

    def predict(self, X):
        self._check_fitted()
        return [self.model_.predict(_dense(a)).astype(np.float32) for a in X]

    def _get_state(self) -> dict:
        return {"coef": self.model_.coef_, "intercept": self.model_.intercept_, "n_dims": self.n_dims_}

    def _set_state(self, state: dict) -> None:
        model = Ridge(alpha=self.alpha)
        model.coef_, model.intercept_ = np.asarray(state["coef"]), np.asarray(state["intercept"])
        model.n_features_in_ = model.coef_.shape[1]
        self.model_, self.n_dims_ = model, int(state["n_dims"])
