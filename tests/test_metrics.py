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
