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


class OverlapStream:
    """The streaming twin of :func:`overlap_average` for outputs of ``L`` frames centred on each input frame
    (the DNN's: row ``i`` predicts frames ``i - L // 2`` to ``i + L // 2``): rows in as they are computed, each
    frame's average out once every row that predicts it is in, the same numbers as offline (float64 sums
    in row order, then the rows' dtype).

    Parameters
    ----------
    L : int, output frames per row (odd)

    Examples
    --------
    >>> rows = np.arange(15, dtype=np.float32).reshape(5, 3, 1)        # 5 rows of 3 frames, 1 dimension
    >>> s = OverlapStream(3)
    >>> for i, r in enumerate(rows[:3]):
    ...     s.add(i, r)
    >>> first = s.frames()
    >>> [k for k, _ in first]                                           # frame 2 needs row 3 too
    [0, 1]
    >>> for i, r in enumerate(rows[3:], 3):
    ...     s.add(i, r)
    >>> got = [f for _, f in first + s.frames() + s.frames(n_frames=5)]
    >>> bool(np.array_equal(np.stack(got), overlap_average(rows, np.arange(5) - 1, 5)))
    True
    """

    def __init__(self, L: int):
        self.L, self.half = int(L), int(L) // 2
        self._rows: dict[int, np.ndarray] = {}
        self.n_rows = 0
        self.n_out = 0

    def add(self, i: int, out: np.ndarray) -> None:
        """Row ``i``'s outputs ``(L, D)``; rows come in order."""
        self._rows[i] = out
        self.n_rows = i + 1

    def frames(self, n_frames: int | None = None) -> list[tuple[int, np.ndarray]]:
        """The frames ``(k, (D,))`` whose rows are all in, in order (``n_frames`` given: the stream has ended
        there, and every frame up to it comes out)."""
        out = []
        while True:
            k = self.n_out
            if (n_frames is None and k + self.half >= self.n_rows) or (n_frames is not None and k >= n_frames):
                break
            rows = [(i, self._rows[i]) for i in range(max(k - self.half, 0), k + self.half + 1)
                    if n_frames is None or i < n_frames]
            acc = np.zeros(rows[0][1].shape[1])
            for i, r in rows:
                acc += r[k - i + self.half]
            out.append((k, (acc / len(rows)).astype(rows[0][1].dtype)))
            self.n_out = k + 1
            self._rows.pop(k - self.half, None)        # what no later frame reads (keys are every frame in turn)
        return out
