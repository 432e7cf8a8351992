"""Paired tests of two systems over the same utterances, equivalence, trends, and Holm's correction."""

import numpy as np
import pytest

from common.errors import VsynthError
from common.stats import bootstrap_ci, directional, equivalence, holm, holm_adjusted, trend


def _pair(shift, n=60, noise=0.01, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.normal(0.8, 0.05, n)                 # what varies between utterances, shared by both systems
    return base + shift + rng.normal(0, noise, n), base + rng.normal(0, noise, n)


def test_directional_holds_contradicts_or_is_inconclusive():
    a, b = _pair(0.01)
    r = directional(a, b)
    assert r["direction"] == 1 and r["p"] < 1e-6 and r["ci"][0] > 0 and np.isclose(r["effect"], (a - b).mean())
    r = directional(b, a)
    assert r["direction"] == -1 and r["p"] < 1e-6 and r["ci"][1] < 0
    a, b = _pair(0.0, seed=1)
    r = directional(a, b)
    assert r["p"] > 0.05 and r["ci"][0] < 0 < r["ci"][1]
    # lower is better (NRMSE): a lower error is a gain
    assert directional(b - 0.02, b, higher_is_better=False)["direction"] == 1
    # identical systems: no difference, p = 1, never an error
    assert directional(b, b)["p"] == 1.0


def test_minimum_effect():
    a, b = _pair(0.01, noise=0.002)
    assert directional(a, b, min_effect=0.005)["p"] < 1e-6
    r = directional(a, b, min_effect=0.02)         # a real gain, but smaller than the minimum asked for
    assert r["p_better"] > 0.5 and r["p"] > 0.05


def test_equivalence_within_and_outside_the_margin():
    a, b = _pair(0.002, noise=0.005)
    r = equivalence(a, b, margin=0.02)
    assert r["direction"] == 1 and r["p"] < 1e-6
    assert equivalence(b, b, margin=0.02)["p_equivalent"] < 1e-6          # identical systems are equivalent
    a, b = _pair(0.05, noise=0.005)
    r = equivalence(a, b, margin=0.02)
    assert r["direction"] == -1 and r["p"] < 1e-6                         # shifted past the margin
    with pytest.raises(VsynthError, match="margin must be > 0"):
        equivalence(a, b, margin=0)


def test_trend_per_utterance():
    rng = np.random.default_rng(2)
    x = [1, 3, 5, 7, 9]
    base = rng.normal(10, 1, (50, 1))
    falling = base - 0.2 * np.array(x) + rng.normal(0, 0.3, (50, 5))
    r = trend(falling, x, increasing=False)
    assert r["direction"] == 1 and r["p"] < 1e-6 and r["effect"] < -0.5
    r = trend(falling, x, increasing=True)
    assert r["direction"] == -1 and r["p"] < 1e-6
    flat = base + rng.normal(0, 0.3, (50, 5))
    assert trend(flat, x)["p"] > 0.01
    with pytest.raises(VsynthError, match="at least 3 settings"):
        trend(flat[:, :2], x[:2])


def test_holm():
    p = [0.001, 0.02, 0.04, 0.3]
    assert holm(p, 0.05) == [True, False, False, False]              # 0.02 >= 0.05 / 3
    assert holm([0.001, 0.012, 0.02], 0.05) == [True, True, True]   # 0.012 < 0.05/2, 0.02 < 0.05/1
    adj = holm_adjusted([0.001, 0.012, 0.02])
    assert np.allclose(adj, [0.003, 0.024, 0.024])
    # a borderline family: alone significant, with other tests not
    assert holm([0.03], 0.05) == [True] and holm([0.03, 0.5, 0.6], 0.05) == [False, False, False]


def test_bootstrap_and_bad_input():
    lo, hi = bootstrap_ci(np.arange(100.0))
    assert lo < 49.5 < hi and hi - lo < 20
    with pytest.raises(VsynthError, match="the same utterances"):
        directional([1, 2, 3], [1, 2])
    with pytest.raises(VsynthError, match="NaN"):
        directional([1, np.nan, 3], [1, 2, 3])
