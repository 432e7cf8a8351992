"""Explicit-duration HSMM inference over a left-to-right chain of states, in log space.

An utterance is a chain of ``N`` states visited once each, in order (five per unit in vsynth's models),
over ``T`` frames. With ``logB[t, j]`` the log output density of frame ``t`` in chain state ``j`` and
``logP[j, d - 1]`` the log probability that state ``j`` lasts ``d`` frames (``d = 1 .. D_max``), the forward
variable over "state ``j`` ends at frame ``t``" is

    alpha[t, j] = logsumexp_d alpha[t - d, j - 1] + logP[j, d - 1] + sum_{s = t - d + 1 .. t} logB[s, j]

with the sum taken from cumulative sums of ``logB``, so each ``(t, j)`` costs O(D_max). The recursion runs
state by state, vectorised over all frames and durations; backward is symmetric, and the posterior of
"state ``j`` spans frames ``t - d + 1 .. t``" gives the frame occupancies and the duration counts.
"""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError

NEG = -np.inf


def logsumexp(x: np.ndarray, axis: int) -> np.ndarray:
    """``log(sum(exp(x)))`` along ``axis``; all ``-inf`` gives ``-inf`` (a lean version of scipy's, which costs
    more per call than these small arrays do).

    Parameters
    ----------
    x : float array
    axis : int
        The axis summed over, removed from the result.

    Returns
    -------
    float array
        ``x``'s shape without ``axis``; computed around the maximum, so large values do not overflow.

    Examples
    --------
    >>> import numpy as np
    >>> logsumexp(np.log(np.array([[1.0, 3.0], [0.5, 0.5]])), axis=1).round(3).tolist()
    [1.386, 0.0]
    >>> logsumexp(np.full((2, 3), -np.inf), axis=0).tolist(), float(logsumexp(np.array([1000.0, 1000.0]), 0))
    ([-inf, -inf, -inf], 1000.6931471805599)
    """
    m = x.max(axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.exp(x - m).sum(axis=axis)) + np.squeeze(m, axis=axis)


def _segments(logB: np.ndarray, Dmax: int):
    """Segment scores of every state at once: ``S[t, d-1, j] = sum_{s=t-d+1..t} logB[s, j]`` (``-inf`` where
    the segment would start before frame 0), the start frames and their validity."""
    T = len(logB)
    cumB = np.vstack([np.zeros((1, logB.shape[1])), np.cumsum(logB, axis=0)])   # cumB[k] = sum of first k
    t = np.arange(T)[:, None]
    start = t - np.arange(1, Dmax + 1)[None, :] + 1                            # (T, Dmax)
    valid = start >= 0
    S = cumB[t + 1] - cumB[np.maximum(start, 0)]                               # (T, Dmax, N)
    S[~valid] = NEG
    return S, start, valid


def forward_backward(logB: np.ndarray, logP: np.ndarray):
    """Posterior occupancies of a left-to-right HSMM chain.

    Parameters
    ----------
    logB : (T, N) log output densities
    logP : (N, D_max) log duration probabilities

    Returns
    -------
    loglik : float
    gamma : (T, N) frame occupancies (each row sums to 1)
    dur : (N, D_max) posterior duration probabilities of each state

    Raises
    ------
    VsynthError
        If there are more states than frames, or no segmentation with durations up to ``D_max`` covers the frames.

    Examples
    --------
    >>> import numpy as np
    >>> logB = np.log(np.array([[0.9, 0.1]] * 3 + [[0.1, 0.9]] * 3))     # 6 frames: 3 of state 0, 3 of state 1
    >>> logP = np.log(np.full((2, 5), 0.2))                              # durations 1..5 equally likely
    >>> loglik, gamma, dur = forward_backward(logB, logP)
    >>> round(loglik, 3), gamma[:, 0].round(2).tolist(), (dur.argmax(1) + 1).tolist()
    (-3.63, [1.0, 0.99, 0.9, 0.1, 0.01, 0.0], [3, 3])
    """
    T, N = logB.shape
    Dmax = logP.shape[1]
    if N > T:
        raise VsynthError(f"{N} states cannot each take a frame of a {T}-frame utterance")
    S, start, valid = _segments(logB, Dmax)
    SP = S + logP.T[None]                                   # segment score plus duration, (T, Dmax, N)
    prev_idx = np.maximum(start - 1, 0)
    first = np.where(start == 0, 0.0, NEG)
    has_prev = start >= 1
    alpha = np.full((T, N), NEG)
    tot = np.empty((N, T, Dmax))
    for j in range(N):
        prev = first if j == 0 else np.where(has_prev, alpha[prev_idx, j - 1], NEG)
        tot[j] = prev + SP[:, :, j]
        alpha[:, j] = logsumexp(tot[j], axis=1)
    loglik = float(alpha[T - 1, N - 1])
    if not np.isfinite(loglik):
        raise VsynthError(f"no path: {N} states with durations up to {Dmax} frames cannot cover {T} frames")
    # backward: beta[t, j] = logsumexp_d SP[t + d, d-1, j+1] + beta[t + d, j + 1]
    beta = np.full((T, N), NEG)
    beta[T - 1, N - 1] = 0.0
    d_idx = np.arange(1, Dmax + 1)
    nxt = np.arange(T)[:, None] + d_idx[None, :]            # the end frame of the next segment, (T, Dmax)
    ok = nxt < T
    nxt_c = np.minimum(nxt, T - 1)
    for j in range(N - 2, -1, -1):
        term = np.where(ok, SP[nxt_c, d_idx[None, :] - 1, j + 1] + beta[nxt_c, j + 1], NEG)
        beta[:, j] = logsumexp(term, axis=1)
    post = np.exp(tot + beta.T[:, :, None] - loglik)       # (N, T end, Dmax)
    dur = post.sum(1)
    diff = np.zeros((T + 1, N))
    for d in range(1, Dmax + 1):
        w = post[:, d - 1:, d - 1].T                       # segments of duration d ending at t = d-1 .. T-1
        diff[: T - d + 1] += w
        diff[d: T + 1] -= w
    gamma = np.cumsum(diff[:-1], axis=0)
    return loglik, np.clip(gamma, 0, None), dur


def viterbi(logB: np.ndarray, logP: np.ndarray):
    """Best segmentation: ``(log score, ends)`` with ``ends[j]`` the last frame of chain state ``j``.

    Parameters
    ----------
    logB : (T, N) log output densities
    logP : (N, D_max) log duration probabilities

    Returns
    -------
    score : float
        The best segmentation's log output densities plus log duration probabilities.
    ends : int64 array ``(N,)``
        Its last frame of each state; ``ends[-1] == T - 1``.

    Raises
    ------
    VsynthError
        If there are more states than frames, or no segmentation with durations up to ``D_max`` covers the frames.

    Examples
    --------
    >>> import numpy as np
    >>> logB = np.log(np.array([[0.9, 0.1]] * 3 + [[0.1, 0.9]] * 3))
    >>> score, ends = viterbi(logB, np.log(np.full((2, 5), 0.2)))
    >>> round(score, 3), ends.tolist()
    (-3.851, [2, 5])
    """
    T, N = logB.shape
    Dmax = logP.shape[1]
    if N > T:
        raise VsynthError(f"{N} states cannot each take a frame of a {T}-frame utterance")
    S, start, valid = _segments(logB, Dmax)
    SP = S + logP.T[None]
    prev_idx = np.maximum(start - 1, 0)
    first = np.where(start == 0, 0.0, NEG)
    has_prev = start >= 1
    delta = np.full((T, N), NEG)
    back = np.zeros((T, N), dtype=np.int64)
    for j in range(N):
        prev = first if j == 0 else np.where(has_prev, delta[prev_idx, j - 1], NEG)
        tot = prev + SP[:, :, j]
        back[:, j] = tot.argmax(1) + 1
        delta[:, j] = tot.max(1)
    score = float(delta[T - 1, N - 1])
    if not np.isfinite(score):
        raise VsynthError(f"no path: {N} states with durations up to {Dmax} frames cannot cover {T} frames")
    ends = np.zeros(N, dtype=np.int64)
    t = T - 1
    for j in range(N - 1, -1, -1):
        ends[j] = t
        t -= back[t, j]
    return score, ends
