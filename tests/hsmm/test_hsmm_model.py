"""Data sampled from a known HSMM: EM recovers it, Viterbi recovers the segmentation."""

import numpy as np
import pytest

from hsmm.model import TiedHSMM

N_UNITS, STATES, D = 3, 5, 3


@pytest.fixture(scope="module")
def truth():
    rng = np.random.default_rng(0)
    S = N_UNITS * STATES
    means = rng.normal(0, 4, size=(S, D))
    sds = rng.uniform(0.3, 0.8, size=(S, D))
    dur_mean = rng.uniform(3, 8, size=S)
    dur_sd = np.full(S, 1.0)
    seqs, chains, segs = [], [], []
    for _ in range(150):
        units = rng.integers(0, N_UNITS, rng.integers(3, 7))
        chain = np.concatenate([u * STATES + np.arange(STATES) for u in units])
        ds = np.maximum(1, np.rint(rng.normal(dur_mean[chain], dur_sd[chain]))).astype(int)
        labels = np.repeat(chain, ds)
        seqs.append(rng.normal(means[labels], sds[labels]))
        chains.append(chain)
        segs.append(np.cumsum(ds) - 1)
    return dict(means=means, sds=sds, dur_mean=dur_mean, dur_sd=dur_sd, seqs=seqs, chains=chains, ends=segs)


@pytest.fixture(scope="module")
def trained(truth):
    # the variance floor (a fraction of the global variance) must lie below the smallest true variance
    m = TiedHSMM(N_UNITS * STATES, D, max_duration=20, var_floor=1e-3)
    m.init_uniform(truth["seqs"], truth["chains"])
    lls = [m.em_step(truth["seqs"], truth["chains"]) for _ in range(8)]
    return m, lls


def test_log_likelihood_never_decreases(trained):
    _, lls = trained
    assert all(b >= a - 1e-6 for a, b in zip(lls, lls[1:]))


def test_parameters_are_recovered(truth, trained):
    m, _ = trained
    assert np.abs(m.means - truth["means"]).max() < 0.15                      # output means
    assert np.abs(np.sqrt(m.vars) / truth["sds"] - 1).max() < 0.15            # output deviations, within 15%
    assert np.abs(m.dur_mean - truth["dur_mean"]).max() < 0.4                 # duration means, frames
    assert np.abs(np.sqrt(m.dur_var) - truth["dur_sd"]).max() < 0.35          # duration deviations


def test_viterbi_recovers_the_segmentation(truth, trained):
    m, _ = trained
    right = total = 0
    for obs, chain, ends in zip(truth["seqs"][:40], truth["chains"][:40], truth["ends"][:40]):
        est = m.segment(obs, chain)
        lab_true = np.repeat(np.arange(len(chain)), np.diff(np.concatenate([[-1], ends])))
        lab_est = np.repeat(np.arange(len(chain)), np.diff(np.concatenate([[-1], est])))
        right += int((lab_true == lab_est).sum())
        total += len(lab_true)
    assert right / total > 0.98


@pytest.mark.slow
def test_flat_start_within_given_boundaries_is_the_estimators_start(truth):
    # HSMMRegressor starts its monophones this way (each unit's frames split evenly over its states within
    # the unit's given boundaries), then runs em_step: the same path recovers the generating model
    m = TiedHSMM(N_UNITS * STATES, D, max_duration=20, var_floor=1e-3)
    m.set_floor(np.concatenate(truth["seqs"]).var(0))
    bounds = [np.concatenate([[0], ends[STATES - 1::STATES] + 1]) for ends in truth["ends"]]
    m.flat_start(truth["seqs"], truth["chains"], bounds)
    start_err = np.abs(m.means - truth["means"]).max()
    for _ in range(4):
        m.em_step(iter(truth["seqs"]), truth["chains"])       # sequences read once, as the estimator's slices
    assert np.abs(m.means - truth["means"]).max() < min(0.15, start_err)
    # one segment per sequence is init_uniform's flat start
    a = TiedHSMM(N_UNITS * STATES, D, max_duration=20, var_floor=1e-3)
    b = TiedHSMM(N_UNITS * STATES, D, max_duration=20, var_floor=1e-3)
    a.init_uniform(truth["seqs"], truth["chains"])
    b.set_floor(np.concatenate(truth["seqs"]).var(0))
    b.flat_start(truth["seqs"], truth["chains"], [np.array([0, len(s)]) for s in truth["seqs"]])
    assert np.array_equal(a.means, b.means) and np.array_equal(a.dur_mean, b.dur_mean)
