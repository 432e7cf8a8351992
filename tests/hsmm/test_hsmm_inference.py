import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from common.errors import VsynthError
from hsmm.inference import forward_backward, viterbi


def brute(logB, logP):
    """Every segmentation enumerated: log likelihood, occupancies, duration posteriors, best path."""
    T, N = logB.shape
    Dmax = logP.shape[1]
    paths, scores = [], []
    for ds in itertools.product(range(1, Dmax + 1), repeat=N):
        if sum(ds) != T:
            continue
        s, t = 0.0, 0
        for j, d in enumerate(ds):
            s += logP[j, d - 1] + logB[t:t + d, j].sum()
            t += d
        paths.append(ds)
        scores.append(s)
    scores = np.array(scores)
    ll = logsumexp(scores)
    w = np.exp(scores - ll)
    gamma = np.zeros((T, N))
    dur = np.zeros((N, Dmax))
    for p, wi in zip(paths, w):
        t = 0
        for j, d in enumerate(p):
            gamma[t:t + d, j] += wi
            dur[j, d - 1] += wi
            t += d
    return ll, gamma, dur, paths[int(scores.argmax())], scores.max()


@pytest.mark.parametrize("T,N,Dmax", [(6, 2, 5), (7, 3, 4), (9, 3, 6), (5, 5, 3)])
def test_against_enumeration(T, N, Dmax):
    rng = np.random.default_rng(T * 10 + N)
    logB = rng.normal(size=(T, N))
    logP = np.log(rng.dirichlet(np.ones(Dmax), size=N))
    ll, gamma, dur = forward_backward(logB, logP)
    bll, bgamma, bdur, bpath, bscore = brute(logB, logP)
    assert np.isclose(ll, bll) and np.allclose(gamma, bgamma) and np.allclose(dur, bdur)
    score, ends = viterbi(logB, logP)
    assert np.isclose(score, bscore)
    assert list(np.diff(np.concatenate([[-1], ends]))) == list(bpath)


def test_impossible_chain_is_an_error():
    with pytest.raises(VsynthError, match="cannot"):
        forward_backward(np.zeros((3, 4)), np.zeros((4, 2)))
    with pytest.raises(VsynthError, match="no path"):
        forward_backward(np.zeros((10, 2)), np.log(np.full((2, 3), 1 / 3)))
