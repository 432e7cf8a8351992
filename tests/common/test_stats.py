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


def test_crossed_mean_by_hand():
    from common.stats import crossed_mean

    # seeds 2 apart, utterances 1 apart, no interaction: MS_S = 3 (1 + 1) = 6, MS_U = 2 (1 + 0 + 1) / 2 = 2,
    # MS_E = 0, so var = (6 + 2 - 0) / (2 x 3) and df = 8^2 / (6^2 / 1 + 2^2 / 2)
    m, se, df = crossed_mean(np.array([[1.0, 2.0, 3.0], [3.0, 4.0, 5.0]]))
    assert m == 3.0 and np.isclose(se, np.sqrt(8 / 6)) and np.isclose(df, 64 / 38)
    # the same seeds: no seed variance, and the test is the paired t over the utterances
    d = np.tile([0.1, 0.3, 0.2, 0.6], (3, 1))
    m, se, df = crossed_mean(d)
    assert np.isclose(se, d[0].std(ddof=1) / 2) and np.isclose(df, 3)


def _seeded(shift, seed_sd, n_seeds=3, n=60, seed=0):
    """Two systems on the same ``n`` utterances over ``n_seeds`` training runs, whose difference moves by
    ``seed_sd`` from one run to the next (utterance effects shared, as on a real test set)."""
    rng = np.random.default_rng(seed)
    base = rng.normal(0.8, 0.05, n)
    run = rng.normal(0, seed_sd, (n_seeds, 1))
    return base + shift + run + rng.normal(0, 0.01, (n_seeds, n)), base + rng.normal(0, 0.01, (n_seeds, n))


def test_seeds_are_counted_and_the_test_keeps_its_level():
    """When the training run moves the effect, a test over seed-averaged values rejects a true null far more
    often than its level; the crossed test keeps it (and its interval covers the truth), and with no spread over
    seeds it still finds a clear shift."""
    false_avg = false_crossed = covered = 0
    sims = 300
    for k in range(sims):
        a, b = _seeded(0.0, 0.01, seed=k)
        false_avg += directional(a.mean(0), b.mean(0), n_boot=10)["p"] < 0.05
        r = directional(a, b)
        assert r["test"] == "crossed-t" and r["n_seeds"] == 3
        false_crossed += r["p"] < 0.05
        covered += r["ci"][0] < 0 < r["ci"][1]
    assert false_avg / sims > 0.3                      # the seed spread is not in its p
    assert 0.01 <= false_crossed / sims <= 0.09        # about its 5%
    assert 0.90 <= covered / sims <= 0.99
    a, b = _seeded(0.01, 0.0)
    r = directional(a, b)
    assert r["direction"] == 1 and r["p"] < 1e-6 and r["ci"][0] > 0
    assert directional(b, a)["direction"] == -1
    assert directional(b, b)["p"] == 1.0               # identical systems, as without seeds
    # one seed in the 2-D shape is the utterance-level test
    assert directional(a[:1], b[:1])["test"] == "wilcoxon"
    assert directional(a[:1], b[:1])["p"] == directional(a[0], b[0])["p"]
    with pytest.raises(VsynthError, match="same utterances"):
        directional(a, b[:2])


def test_equivalence_and_trend_with_seeds():
    a, b = _seeded(0.002, 0.0)
    assert equivalence(a, b, margin=0.02)["direction"] == 1 and equivalence(a, b, margin=0.02)["p"] < 1e-6
    a, b = _seeded(0.05, 0.0)
    assert equivalence(a, b, margin=0.02)["direction"] == -1
    # equivalence cannot be shown when the seeds spread wider than the margin
    a, b = _seeded(0.0, 0.03, seed=3)
    assert equivalence(a, b, margin=0.02)["p"] > 0.05
    rng = np.random.default_rng(2)
    x = [1, 3, 5, 7, 9]
    base = rng.normal(10, 1, (1, 50, 1))
    falling = base - 0.2 * np.array(x) + rng.normal(0, 0.3, (3, 50, 5))
    r = trend(falling, x, increasing=False)
    assert r["test"] == "crossed-t" and r["rho"].shape == (3, 50) and r["direction"] == 1 and r["p"] < 1e-6
    # a slope whose sign is the training run's: rising on one seed, falling on the others
    slopes = np.array([0.3, -0.2, -0.25])[:, None, None]
    mixed = base + slopes * np.array(x) + rng.normal(0, 0.3, (3, 50, 5))
    assert trend(mixed, x, increasing=False)["p"] > 0.05
    assert trend(mixed.mean(0), x, increasing=False)["p"] < 1e-3       # averaged, the spread is invisible


def test_crossed_mean_when_neither_seeds_nor_utterances_vary_beyond_the_residual():
    from common.stats import crossed_mean

    # a checkerboard: seed and utterance means all equal, so MS_S = MS_U = 0 < MS_E: only the residual is left
    d = np.array([[1.0, -1.0, 1.0, -1.0], [-1.0, 1.0, -1.0, 1.0]]) + 0.5
    m, se, df = crossed_mean(d)
    ms_e = (d - 0.5).__pow__(2).sum() / 3          # (S - 1)(U - 1) = 3 df
    assert m == 0.5 and np.isclose(se, np.sqrt(ms_e / 8)) and np.isclose(df, 3)


def test_the_crossed_test_keeps_its_level_when_the_utterances_dominate():
    rng = np.random.default_rng(11)
    false = 0
    for _ in range(300):
        d = rng.normal(0, 1.0, (1, 60)) + rng.normal(0, 0.3, (3, 60))      # no seed effect, no true difference
        false += directional(d, np.zeros_like(d))["p"] < 0.05
    assert 0.02 <= false / 300 <= 0.09
