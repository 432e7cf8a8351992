"""Windows of frames for the sequence models, and back: :func:`make_windows` cuts an utterance's frames into
overlapping windows of ``K`` input frames around each output window of ``L`` frames (the paper's context K and
output length L of the LSTMs, Figures 4 and 5), and :func:`overlap_average` puts the per-window outputs back on
the utterance's frames, averaging where output windows overlap."""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError


def make_windows(X: np.ndarray, K: int, L: int):
    """Input windows ``(n_windows, K, d)`` and the first output frame of each, for a sequence ``(n, d)``.

    Window ``w`` covers input frames ``s_w .. s_w + K - 1`` (clipped at the edges: frames before the first and
    after the last repeat them) and predicts the L frames starting at ``s_w + (K - L) // 2``; windows advance
    one frame and the first and last output windows reach ``L - 1`` frames beyond the sequence, so each frame
    is predicted by exactly L windows, and :func:`overlap_average` averages them.

    Parameters
    ----------
    X : array ``(n, d)``
        The input frames, at least one.
    K : int
        Input frames per window (the context).
    L : int
        Output frames per window, >= 1.

    Returns
    -------
    windows : array ``(n + L - 1, K, d)``
        ``X``'s rows, same dtype.
    out_first : int array ``(n + L - 1,)``
        Each window's first output frame, ``-(L - 1) .. n - 1``.

    Examples
    --------
    >>> W, first = make_windows(np.arange(5.0)[:, None], K=3, L=1)
    >>> W.shape, first.tolist(), W[0, :, 0].tolist()
    ((5, 3, 1), [0, 1, 2, 3, 4], [0.0, 0.0, 1.0])
    """
    n = len(X)
    out_first = np.arange(-(L - 1), n)
    starts = out_first - (K - L) // 2
    src = np.clip(starts[:, None] + np.arange(K)[None, :], 0, n - 1)
    return X[src], out_first


def overlap_average(outputs: np.ndarray, out_first: np.ndarray, n_frames: int) -> np.ndarray:
    """Average overlapping window outputs ``(n_windows, L, D)`` into one track ``(n_frames, D)``.

    Parameters
    ----------
    outputs : array ``(n_windows, L, D)``
        Each window's L output frames.
    out_first : int array ``(n_windows,)``
        Each window's first output frame, as :func:`make_windows` gives it; frames outside
        ``0 .. n_frames - 1`` are dropped.
    n_frames : int
        The length of the track.

    Returns
    -------
    array ``(n_frames, D)``
        Each frame's mean over the windows that predict it, in ``outputs``' dtype.

    Raises
    ------
    VsynthError
        If a frame is predicted by no window.

    Examples
    --------
    >>> W, first = make_windows(np.arange(5.0)[:, None], K=3, L=1)
    >>> overlap_average(W[:, 1:2], first, 5)[:, 0].tolist()        # each window's middle frame
    [0.0, 1.0, 2.0, 3.0, 4.0]
    """
    n_w, L, D = outputs.shape
    frames = out_first[:, None] + np.arange(L)[None, :]
    keep = (frames >= 0) & (frames < n_frames)
    acc = np.zeros((n_frames, D))
    cnt = np.zeros(n_frames)
    np.add.at(acc, frames[keep], outputs[keep])
    np.add.at(cnt, frames[keep], 1)
    if np.any(cnt == 0):
        raise VsynthError("some frames are covered by no window")
    return (acc / cnt[:, None]).astype(outputs.dtype)
