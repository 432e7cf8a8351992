"""The sequence-estimator base (common.estimator) and scikit-learn's own estimator checks."""

from unittest import SkipTest

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from common.errors import VsynthError
from common.estimator import SCORE_DIMS, SequenceRegressor
from common.features.audio import AudioFeatures
from common.features.linguistic import LinguisticFeatures
from common.framewise import FramewiseRidge
from common.metrics import evaluate
from common.visemes.dynamic import DynamicVisemes
from common.visemes.labelling import DVLabeller, PredictedDVs
from dnn import DNNRegressor, LSTMRegressor
from hsmm import ContextLabels, HSMMRegressor

REGRESSORS = [DNNRegressor(), LSTMRegressor(), HSMMRegressor(), FramewiseRidge(), PredictedDVs()]
TRANSFORMERS = [DVLabeller(), LinguisticFeatures(), AudioFeatures(), ContextLabels(), DynamicVisemes()]

# scikit-learn's checks feed 2-D arrays of samples (and 1-D targets). vsynth's estimators take lists of
# per-utterance sequences (FeatureSequence, UnitSequence, Utterance) and lists of tracks, so every check that
# fits, transforms or predicts on such arrays fails, and is expected to, with this reason. What runs is the
# API contract: cloning, get/set_params, repr, tags, nothing set in __init__, default construction, the
# mixin order, NotFittedError before fit, a clear error when y is None (regressors) or X is 1-D.
SEQUENCES = "feeds 2-D sample arrays; vsynth's estimators take lists of per-utterance sequences and tracks"
ARRAY_CHECKS = [
    "check_complex_data", "check_dict_unchanged", "check_dont_overwrite_parameters", "check_dtype_object",
    "check_estimator_sparse_array", "check_estimator_sparse_matrix", "check_estimator_sparse_tag",
    "check_estimators_dtypes", "check_estimators_empty_data_messages", "check_estimators_fit_returns_self",
    "check_estimators_nan_inf", "check_estimators_overwrite_params", "check_estimators_pickle",
    "check_f_contiguous_array_estimator", "check_fit1d", "check_fit2d_1feature", "check_fit2d_1sample",
    "check_fit2d_predict1d", "check_fit_check_is_fitted", "check_fit_idempotent", "check_fit_score_takes_y",
    "check_methods_sample_order_invariance", "check_methods_subset_invariance", "check_n_features_in",
    "check_n_features_in_after_fitting", "check_pipeline_consistency", "check_positive_only_tag_during_fit",
    "check_readonly_memmap_input", "check_regressor_data_not_an_array", "check_regressor_multioutput",
    "check_regressors_int", "check_regressors_no_decision_function", "check_regressors_train",
    "check_transformer_data_not_an_array", "check_transformer_general", "check_transformer_preserve_dtypes"]
# ContextLabels' fit learns nothing from X (the question set is fixed), so the checks that only fit it pass
CONTEXT_LABELS_PASS = {
    "check_dont_overwrite_parameters", "check_estimator_sparse_array", "check_estimator_sparse_matrix",
    "check_estimators_fit_returns_self", "check_estimators_overwrite_params", "check_fit2d_1feature",
    "check_fit2d_1sample", "check_fit_check_is_fitted", "check_positive_only_tag_during_fit",
    "check_readonly_memmap_input"}


def expected_failures(est) -> dict:
    passing = {"check_fit1d"} if isinstance(est, SequenceRegressor) else set()
    if isinstance(est, ContextLabels):
        passing = CONTEXT_LABELS_PASS
    return {name: SEQUENCES for name in ARRAY_CHECKS if name not in passing}


@parametrize_with_checks(REGRESSORS + TRANSFORMERS, expected_failed_checks=expected_failures, xfail_strict=True)
def test_sklearn_checks(estimator, check):
    try:
        check(estimator)
    except SkipTest:
        raise
    except Exception as exc:   # re-raised short: pytest formats the deep tracebacks of 300 xfails slowly
        raise AssertionError(f"{type(exc).__name__}: {exc}") from None


def test_every_regressor_has_the_base():
    assert all(isinstance(est, SequenceRegressor) for est in REGRESSORS)
    for est in REGRESSORS:
        with pytest.raises(NotFittedError, match=f"this {type(est).__name__} is not fitted"):
            est.predict([])
        assert est.__sklearn_tags__().target_tags.required


def test_input_checks_name_the_utterance():
    X = [np.zeros((4, 2), np.float32), np.zeros((3, 2), np.float32)]
    y = [np.zeros((4, 5)), np.zeros((3, 5))]
    m = FramewiseRidge()
    with pytest.raises(VsynthError, match="need one track per utterance: 2 inputs, 1 tracks"):
        m.fit(X, y[:1])
    with pytest.raises(VsynthError, match="utterance 1: its input covers 3 frames but its track has 2"):
        m.fit(X, [y[0], y[1][:2]])
    bad = y[1].copy()
    bad[2, 4] = np.inf
    with pytest.raises(VsynthError, match="utterance 1: track frame 2 is not finite"):
        m.fit(X, [y[0], bad])
    with pytest.raises(VsynthError, match="utterance 0: its track must be"):
        m.fit(X, [np.zeros(4), y[1]])
    with pytest.raises(VsynthError, match="one n_dims"):
        m.fit(X, [y[0], np.zeros((3, 4))])
    with pytest.raises(VsynthError, match="requires y to be passed"):
        m.fit(X, None)


def test_score_is_the_papers_corr_averaged_over_utterances():
    rng = np.random.default_rng(0)
    X = [rng.normal(size=(n, 3)).astype(np.float32) for n in (30, 20, 25)]
    W = rng.normal(size=(3, 7))
    y = [x @ W + rng.normal(0, 0.5, (len(x), 7)) for x in X]
    m = FramewiseRidge().fit(X, y)
    corr = evaluate(y, m.predict(X), dims=SCORE_DIMS)["corr"]
    assert m.score(X, y) == pytest.approx(float(np.mean(corr)))
    w = np.array([1.0, 0.0, 3.0])
    assert m.score(X, y, sample_weight=w) == pytest.approx(float((corr * w).sum() / w.sum()))
    assert m.score(X, y, sample_weight=w) != pytest.approx(m.score(X, y))
    with pytest.raises(VsynthError, match="one non-negative weight per utterance"):
        m.score(X, y, sample_weight=[1.0, 2.0])
    with pytest.raises(VsynthError, match="not all zero"):
        m.score(X, y, sample_weight=[0.0, 0.0, 0.0])
    with pytest.raises(VsynthError, match="score needs tracks"):
        m.score(X, [t[:, 0] for t in y])
    # fewer than SCORE_DIMS coefficients: all of them
    few = FramewiseRidge().fit(X, [t[:, :2] for t in y])
    assert few.score(X, [t[:, :2] for t in y]) == pytest.approx(
        float(evaluate([t[:, :2] for t in y], few.predict(X), dims=2)["corr"].mean()))


class _Echo(SequenceRegressor):
    """Predicts a fixed function of the truth it was given: known answers for score."""

    _fitted_attr = "how_"

    def __init__(self, how="same"):
        self.how = how

    def fit(self, X, y):
        X, y = self._check_sequences(X, y)
        self.how_, self.n_dims_ = self.how, y[0].shape[1]
        return self

    def predict(self, X):
        self._check_fitted()
        return [{"same": t, "negated": -t, "scaled": 3 * t + 1}[self.how_] for t in X]


def test_score_known_answers():
    rng = np.random.default_rng(2)
    y = [rng.normal(size=(40, 6)) for _ in range(3)]
    for how, want in (("same", 1.0), ("negated", -1.0), ("scaled", 1.0)):
        assert _Echo(how).fit(y, y).score(y, y) == pytest.approx(want), how       # X is the truth here


def test_framewise_ridge_round_trips(tmp_path):
    rng = np.random.default_rng(1)
    X = [rng.normal(size=(12, 4)).astype(np.float32) for _ in range(3)]
    y = [x @ rng.normal(size=(4, 5)) for x in X]
    m = FramewiseRidge(alpha=0.5).fit(X, y)
    m.save(tmp_path / "r.npz")
    again = FramewiseRidge.load(tmp_path / "r.npz")
    assert all(np.array_equal(a, b) for a, b in zip(again.predict(X), m.predict(X)))
