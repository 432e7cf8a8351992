import numpy as np
import pytest

from common.errors import VsynthError
from hsmm.paramgen import deltas, gv_objective, mlpg, mlpg_gv, window_matrix


def test_deltas_match_the_window_matrix():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(12, 2))
    W = window_matrix(12)
    d = deltas(x)
    for j in range(2):
        o = (W @ x[:, j]).reshape(12, 3)
        assert np.allclose(d[:, [j, 2 + j, 4 + j]], o)


def test_mlpg_equals_a_dense_least_squares_solve():
    rng = np.random.default_rng(1)
    for T in (1, 2, 5, 40):
        mu = rng.normal(size=(T, 6))
        var = rng.uniform(0.1, 2.0, size=(T, 6))
        c = mlpg(mu, var)
        W = window_matrix(T)
        for d in range(2):
            cols = [d, 2 + d, 4 + d]
            P = np.diag((1 / var[:, cols]).ravel())
            dense = np.linalg.solve(W.T @ P @ W, W.T @ P @ mu[:, cols].ravel())
            assert np.allclose(c[:, d], dense, atol=1e-8)


def test_mlpg_recovers_a_smooth_track_from_its_own_features():
    t = np.linspace(0, 2 * np.pi, 50)
    x = np.stack([np.sin(t), np.cos(2 * t)], 1)
    assert np.allclose(mlpg(deltas(x), np.ones((50, 6))), x, atol=1e-8)


def test_gv_generation_raises_variance_and_the_objective():
    rng = np.random.default_rng(2)
    T = 60
    x = np.cumsum(rng.normal(size=(T, 2)), 0)
    mu = deltas(x) * 0.5  # over-smoothed statistics, as averaged models give
    var = np.ones((T, 6))
    plain = mlpg(mu, var)
    target = x.var(0)
    gv = mlpg_gv(mu, var, target, np.full(2, 0.01), omega=10.0)
    assert np.all(np.abs(gv.var(0) - target) < np.abs(plain.var(0) - target))
    assert gv_objective(gv, mu, var, target, np.full(2, 0.01), 10.0) > \
        gv_objective(plain, mu, var, target, np.full(2, 0.01), 10.0)


def test_bad_input():
    with pytest.raises(VsynthError, match="must both be"):
        mlpg(np.zeros((5, 4)), np.ones((5, 4)))
    with pytest.raises(VsynthError, match="positive"):
        mlpg(np.zeros((5, 3)), np.zeros((5, 3)))
