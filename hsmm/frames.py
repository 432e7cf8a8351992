"""The HSMM's own frame rate and its state durations at synthesis.

Video phones last 2-3 frames on average, too few for five states, so the HSMM works at a higher frame rate
(:class:`hsmm.estimator.HSMMRegressor`'s ``frame_rate``, 200 Hz): :func:`upsample` takes a track there (a cubic
spline through the video frame centres), :func:`downsample` samples a generated trajectory back at the video
frame centres, :func:`model_frames` counts the frames, and :func:`state_durations` shares a unit's frames
among its states as HTS does (``mu + rho sigma2``).
"""

from __future__ import annotations

import numpy as np


def upsample(track: np.ndarray, fps: float, rate: float) -> np.ndarray:
    """``track`` ``(n, D)`` at ``fps`` resampled at ``rate`` through a cubic spline of the frame centres.

    Parameters
    ----------
    track : array ``(n, D)``
        The video-rate track, at least one frame; a single frame is repeated.
    fps : float
        Its frame rate (Hz); frame ``i`` is centred at ``(i + 0.5) / fps``.
    rate : float
        The model frame rate (Hz).

    Returns
    -------
    float64 array ``(model_frames(n, fps, rate), D)``
        The natural cubic spline through the frame centres at the model frames' centres; before the first
        centre and after the last, the edge frames' values.

    Examples
    --------
    >>> upsample(np.arange(4.0)[:, None], 25, 100)[:4, 0].round(3).tolist()
    [0.0, 0.0, 0.125, 0.375]
    """
    from scipy.interpolate import CubicSpline

    n = len(track)
    m = model_frames(n, fps, rate)
    if n < 2:
        return np.repeat(np.asarray(track, dtype=np.float64), m, axis=0)
    tv = (np.arange(n) + 0.5) / fps
    tm = np.clip((np.arange(m) + 0.5) / rate, tv[0], tv[-1])
    return CubicSpline(tv, np.asarray(track, dtype=np.float64), axis=0, bc_type="natural")(tm)


def downsample(track: np.ndarray, n: int, fps: float, rate: float) -> np.ndarray:
    """A model-rate trajectory ``(T, D)`` at ``rate`` sampled at the ``n`` video frame centres of ``fps``.

    Parameters
    ----------
    track : array ``(T, D)``
        The model-rate trajectory, at least one frame; frame ``j`` is centred at ``(j + 0.5) / rate``.
    n : int
        How many video frames to return.
    fps, rate : float
        The video and model frame rates (Hz).

    Returns
    -------
    float64 array ``(n, D)``
        Linear interpolation at the video frame centres ``(i + 0.5) / fps``; outside the trajectory's first and
        last centres, its edge values.

    Examples
    --------
    >>> downsample(upsample(np.arange(4.0)[:, None], 25, 100), 4, 25, 100)[1:3, 0].round(3).tolist()
    [1.0, 2.0]
    """
    tm = (np.arange(len(track)) + 0.5) / rate
    tv = (np.arange(n) + 0.5) / fps
    return np.stack([np.interp(tv, tm, track[:, d]) for d in range(track.shape[1])], axis=1)


def model_frames(n: int, fps: float, rate: float) -> int:
    """The number of frames at ``rate`` (Hz) of ``n`` frames at ``fps``, rounded, at least 1.

    Parameters
    ----------
    n : int
        Frames at ``fps``.
    fps, rate : float
        The video and model frame rates (Hz).

    Returns
    -------
    int
        ``max(round(n * rate / fps), 1)``.

    Examples
    --------
    >>> model_frames(3, 30.0, 200.0)
    20
    """
    return max(int(round(n * rate / fps)), 1)


def state_durations(mean: np.ndarray, var: np.ndarray, T: int) -> np.ndarray:
    """Integer state durations summing to ``T``: ``mu + rho sigma2`` (HTS), at least one frame per state where
    ``T`` allows, the remainder shared by largest remainders.

    ``rho = (T - sum(mean)) / sum(var)``. Where ``T >= n_states`` every state first gets one frame and the other
    ``T - n_states`` are shared in proportion to ``max(mu + rho sigma2 - 1, 0)``; otherwise all ``T`` frames
    are shared in proportion to ``max(mu + rho sigma2, 0)`` and some states get none. If nothing is wanted,
    the frames are shared equally. Fractions are rounded down and the frames left over go to the largest
    fractional parts (ties to the earlier state).

    Parameters
    ----------
    mean, var : arrays ``(n_states,)``
        The states' duration means (frames) and variances (frames^2).
    T : int
        The unit's number of frames, >= 0.

    Returns
    -------
    int64 array ``(n_states,)``
        Durations summing to ``T``.

    Examples
    --------
    >>> state_durations(np.array([2.0, 4.0, 2.0]), np.ones(3), 11).tolist()
    [3, 5, 3]
    >>> state_durations(np.array([2.0, 4.0, 2.0]), np.ones(3), 2).tolist()     # fewer frames than states
    [0, 2, 0]
    """
    N = len(mean)
    rho = (T - mean.sum()) / max(var.sum(), 1e-12)
    d = np.maximum(mean + rho * var, 0.0)
    base = np.ones(N, dtype=np.int64) if T >= N else np.zeros(N, dtype=np.int64)
    rest = T - int(base.sum())
    want = np.maximum(d - base, 0.0)
    share = want / want.sum() * rest if want.sum() > 0 else np.full(N, rest / N)
    out = base + np.floor(share).astype(np.int64)
    left = T - int(out.sum())
    if left > 0:
        out[np.argsort(-(share - np.floor(share)), kind="stable")[:left]] += 1
    return out
