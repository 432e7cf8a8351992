"""The lip-shape classifier (common.lipsync.classifier): a decision learnt from tracked lips in place of the
thresholds', its state through system.json, and the cues that use it."""

import json

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from common.errors import VsynthError
from common.lipsync.classifier import lip_features
from common.lipsync.learning import LipShapes
from common.lipsync.shapes import frame_shapes, shape_of


def _opening_data(seed=0, n=400, line=0.05):
    """Frames whose only feature is the opening; the 'tracked' shape is A below ``line`` and B above (the
    thresholds put the line at THRESHOLDS['closed'], 0.035), D above 0.13."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 0.2, size=n)
    y = np.where(x < line, "A", np.where(x < 0.13, "B", "D"))
    return [x[: n // 2, None], x[n // 2:, None]], [y[: n // 2], y[n // 2:]]


def test_it_learns_a_line_the_thresholds_do_not_draw():
    X, y = _opening_data()
    clf = LipShapes().fit(X, y)
    assert clf.classes_.tolist() == ["A", "B", "D"] and clf.n_features_in_ == 1
    probe = np.array([[0.01], [0.04], [0.045], [0.08], [0.18]])
    assert clf.predict([probe])[0].tolist() == ["A", "A", "A", "B", "D"]
    assert [shape_of(o, 1.0, 1.0) for o in probe[:, 0]] == ["A", "B", "B", "C", "D"]   # the thresholds
    assert clf.train_agreement_ > 0.97
    held_X, held_y = _opening_data(seed=1)
    assert np.mean(np.concatenate(clf.predict(held_X)) == np.concatenate(held_y)) > 0.97


def test_its_state_goes_through_json_and_predicts_the_same():
    X, y = _opening_data()
    clf = LipShapes(C=0.5).fit(X, y)
    back = LipShapes.from_dict(json.loads(json.dumps(clf.to_dict())))
    probe = [np.linspace(0, 0.2, 101)[:, None]]
    assert back.C == 0.5 and np.array_equal(back.predict(probe)[0], clf.predict(probe)[0])
    two = LipShapes().fit([np.array([[0.0], [0.01], [0.1], [0.12]])], [np.array(["A", "A", "C", "C"])])
    assert two.coef_.shape == (2, 1)                     # two classes keep a row each
    assert LipShapes.from_dict(two.to_dict()).predict([np.array([[0.005], [0.11]])])[0].tolist() == ["A", "C"]


def test_bad_input_and_state_are_refused_by_name():
    with pytest.raises(NotFittedError):
        LipShapes().predict([np.zeros((2, 1))])
    with pytest.raises(VsynthError, match="one array of shapes per utterance: 2 inputs, 1 shape arrays"):
        LipShapes().fit([np.zeros((2, 1)), np.zeros((2, 1))], [np.array(["A", "B"])])
    with pytest.raises(VsynthError, match="utterance 1: features of shape \\(3, 1\\) for 2 shapes"):
        LipShapes().fit([np.zeros((2, 1)), np.zeros((3, 1))], [np.array(["A", "B"]), np.array(["A", "B"])])
    with pytest.raises(VsynthError, match="one shape only \\(B\\)"):
        LipShapes().fit([np.zeros((2, 1))], [np.array(["B", "B"])])
    with pytest.raises(VsynthError, match="utterance 0, frame 1: the features hold NaN or infinite values"):
        LipShapes().fit([np.array([[0.0], [np.nan]])], [np.array(["A", "B"])])
    for bad in ({"C": 0}, {"C": "1"}, {"max_iter": 0}, {"max_iter": 2.5}):
        with pytest.raises(VsynthError, match=f"LipShapes: {next(iter(bad))} must be a positive"):
            LipShapes(**bad).fit(*_opening_data())
    with pytest.raises(VsynthError, match="the geometry's opening covers 1 frames, the track 2"):
        lip_features(np.zeros((2, 2)), {"opening": [0.1], "width": [1.0, 1.0], "lower_thick": [1.0, 1.0]})
    clf = LipShapes().fit(*_opening_data())
    with pytest.raises(VsynthError, match="utterance 0: features of shape \\(2, 3\\); expected \\(n_frames, 1\\)"):
        clf.predict([np.zeros((2, 3))])
    state = clf.to_dict()
    with pytest.raises(VsynthError, match="malformed: 3 classes, 1 features, coefficients of shape \\(2, 1\\)"):
        LipShapes.from_dict({**state, "coef": state["coef"][:2]})
    with pytest.raises(VsynthError, match="malformed \\('intercept'\\)"):
        LipShapes.from_dict({k: v for k, v in state.items() if k != "intercept"})


def test_features_are_the_track_and_its_geometry():
    track = np.arange(6, dtype=np.float32).reshape(3, 2)
    g = {"opening": [0.1, 0.2, 0.3, 0.4], "width": [1.0, 0.9, 0.8, 0.7], "lower_thick": [1.0] * 4, "jaw": [0] * 4}
    f = lip_features(track, g)
    assert f.shape == (3, 5) and f.dtype == np.float64
    assert np.array_equal(f[:, :2], track) and f[:, 2].tolist() == [0.1, 0.2, 0.3]


def test_rest_and_l_stay_the_rules_when_the_lips_are_learnt():
    g = {"opening": [0.01, 0.01, 0.1, 0.1, 0.1, 0.01], "width": [1.0] * 6, "lower_thick": [1.0] * 6}
    phones = ["sil", "sil", "sil", "l", "l", "aa"]
    lips = ["E", "E", "C", "B", "E", "F"]
    assert frame_shapes(g, lips=lips) == lips
    # a pause with the lips together is X, a long one X whatever; an /l/ of 2+ frames is H for B and C only
    assert frame_shapes(g, phones, lips=lips) == ["X", "X", "C", "H", "E", "F"]
    assert frame_shapes(g, phones, fps=25, lips=lips) == ["X", "X", "X", "H", "E", "F"]
    assert frame_shapes(g, phones) == ["X", "X", "C", "H", "H", "A"]          # the thresholds


def test_a_failed_refit_leaves_the_fitted_state_whole_and_score_counts_frames():
    from sklearn.base import clone
    from sklearn.utils.estimator_checks import check_no_attributes_set_in_init

    check_no_attributes_set_in_init("LipShapes", LipShapes())
    X, y = _opening_data()
    clf = LipShapes(C=2.0).fit(X, y)
    assert clone(clf).get_params() == {"C": 2.0, "max_iter": 3000} and not hasattr(clone(clf), "coef_")
    before = {k: getattr(clf, k).copy() for k in ("mean_", "scale_", "coef_", "intercept_")}
    with pytest.raises(VsynthError, match="one shape only"):
        clf.fit([np.full((3, 1), 5.0)], [np.array(["B"] * 3)])
    assert all(np.array_equal(getattr(clf, k), v) for k, v in before.items())
    held_X, held_y = _opening_data(seed=1)
    share = np.mean(np.concatenate(clf.predict(held_X)) == np.concatenate(held_y))
    assert clf.score(held_X, held_y) == pytest.approx(share) and share > 0.97
    w = np.concatenate([np.ones(len(b)) for b in held_y])
    assert clf.score(held_X, held_y, sample_weight=w) == pytest.approx(share)
