import numpy as np
import pytest

from common.errors import VsynthError
from common.metrics import corr, corr_scorer, evaluate, format_row, gv, nrmse, nrmse_scorer


def direct(a, b, D=5):
    """Eqs. 9-11 written out literally, one dimension at a time."""
    cs, ns = [], []
    for j in range(D):
        x, y = a[:, j], b[:, j]
        cs.append(np.sum((x - x.mean()) * (y - y.mean())) / np.sqrt(np.sum((x - x.mean()) ** 2) * np.sum((y - y.mean()) ** 2)))
        ns.append(np.sqrt(np.mean(((x - y) / (x.max() - x.min())) ** 2)))
    g = np.mean([(b[t, j] - b[:, j].mean()) ** 2 for t in range(len(b)) for j in range(D)])
    return np.mean(cs), 100 * np.mean(ns), g


def test_against_direct_evaluation():
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.normal(size=(60, 8))
        b = a + rng.normal(scale=0.7, size=a.shape)
        c, n, g = direct(a, b)
        assert np.isclose(corr(a, b), c) and np.isclose(nrmse(a, b), n) and np.isclose(gv(b), g)


def test_limits():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 5))
    assert np.isclose(corr(a, a), 1.0) and nrmse(a, a) == 0.0
    const = np.tile(a.mean(0), (40, 1))
    assert gv(const) < 1e-20 and corr(a, const) == 0.0
    assert np.isclose(corr(a, -a), -1.0)


def test_set_summary_and_scorers():
    rng = np.random.default_rng(2)
    refs = [rng.normal(size=(30, 6)) for _ in range(4)]
    preds = [r + rng.normal(scale=0.5, size=r.shape) for r in refs]
    res = evaluate(refs, preds, ids=list("abcd"))
    assert np.isclose(res["corr_mean"], np.mean([corr(r, p) for r, p in zip(refs, preds)]))
    assert np.isclose(res["corr_sd"], np.std([corr(r, p) for r, p in zip(refs, preds)], ddof=1))
    assert format_row(res).startswith("Corr 0.")

    class Fixed:
        def predict(self, X):
            return preds
    assert np.isclose(corr_scorer()(Fixed(), None, refs), res["corr_mean"])
    assert np.isclose(nrmse_scorer()(Fixed(), None, refs), -res["nrmse_mean"])


def test_bad_shapes():
    with pytest.raises(VsynthError, match="utterance u: reference .* must both be"):
        corr(np.zeros((10, 5)), np.zeros((9, 5)), where="utterance u")
    with pytest.raises(VsynthError, match="need 5 dimensions"):
        nrmse(np.zeros((10, 3)), np.zeros((10, 3)))


def test_nrmse_uses_the_range_of_the_set_under_test():
    """Eq. 10 by hand on two utterances of different ranges: each coefficient's error over its range across
    both utterances; the per-utterance-range reading gives another number."""
    u1 = np.array([[0.0] * 5, [1.0] * 5, [2.0] * 5])                    # range 2 in every coefficient
    u2 = np.array([[10.0] * 5, [10.5] * 5, [11.0] * 5, [10.0] * 5])     # range 1; the set's range is 11
    p1, p2 = u1 + 0.5, u2 - 0.25
    res = evaluate([u1, u2], [p1, p2])
    assert np.allclose(res["nrmse_range"], [11.0] * 5)
    by_hand_1 = 100 * np.sqrt(np.mean((0.5 / 11) ** 2))
    by_hand_2 = 100 * np.sqrt(np.mean((0.25 / 11) ** 2))
    assert np.allclose(res["nrmse"], [by_hand_1, by_hand_2])
    assert np.isclose(res["nrmse_mean"], (by_hand_1 + by_hand_2) / 2)
    pooled = 100 * np.sqrt((3 * 0.5 ** 2 + 4 * 0.25 ** 2) / 7) / 11                  # Eq. 10 over all 7 frames
    assert np.isclose(res["nrmse_pooled"], pooled)
    own = evaluate([u1, u2], [p1, p2], nrmse_range="utterance")
    assert np.allclose(own["nrmse"], [100 * 0.5 / 2, 100 * 0.25 / 1]) and own["nrmse_range"] == "utterance"
    assert not np.isclose(own["nrmse_mean"], res["nrmse_mean"])
    # a given range (a larger set's) is used as it is; a wrong length is refused
    assert np.allclose(evaluate([u1], [p1], nrmse_range=[22.0] * 5)["nrmse"], [by_hand_1 / 2])
    with pytest.raises(VsynthError, match="value_range must have 5 values"):
        nrmse(u1, p1, value_range=[1.0, 2.0])
    with pytest.raises(VsynthError, match="nrmse_range must be one of set, utterance"):
        evaluate([u1], [p1], nrmse_range="global")


def test_scorers_use_the_set_range():
    rng = np.random.default_rng(3)
    refs = [rng.normal(size=(30, 6)) * (k + 1) for k in range(4)]
    preds = [r + rng.normal(scale=0.5, size=r.shape) for r in refs]

    class Fixed:
        def predict(self, X):
            return preds
    set_range = evaluate(refs, preds)["nrmse_mean"]
    assert np.isclose(nrmse_scorer()(Fixed(), None, refs), -set_range)
    assert not np.isclose(set_range, evaluate(refs, preds, nrmse_range="utterance")["nrmse_mean"])
