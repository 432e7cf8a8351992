"""The numbers behind the audio features (:class:`common.features.audio.AudioFeatures`), with NumPy only:
log-mel energies of 16 kHz samples (:func:`log_mel`, a 25 ms Hann window every 10 ms on HTK's mel scale,
:func:`mel_filterbank`), their means per video frame (:func:`to_video_frames`), windows of neighbouring frames
(:func:`windows`), and the streaming twin of the whole transform (:class:`MelStream`), which gives the same
rows, bit for bit, as the samples arrive in chunks of any size."""

from __future__ import annotations

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.features.columns import FeatureSequence

HOP, WIN = 160, 400
"""The log-mel analysis in samples: a 25 ms window every 10 ms (the defaults of :func:`log_mel`)."""


def mel_filterbank(n_mels: int, n_fft: int, rate: int = RATE, fmin: float = 60.0, fmax: float = 7600.0) -> np.ndarray:
    """Triangular mel filters ``(n_mels, n_fft // 2 + 1)`` on HTK's mel scale.

    Parameters
    ----------
    n_mels : int
        Bands, their edges equally spaced in mel from ``fmin`` to ``fmax``.
    n_fft : int
        FFT length; the filters cover its ``n_fft // 2 + 1`` bins from 0 to ``rate / 2``.
    rate : int
        Sampling rate, Hz.
    fmin, fmax : float
        The lower edge of the first band and the upper edge of the last, Hz.

    Returns
    -------
    float64 array ``(n_mels, n_fft // 2 + 1)``
        Each band's weights, peaking near 1 at its centre bin.

    Examples
    --------
    >>> fb = mel_filterbank(4, 512)
    >>> fb.shape, [int(k) for k in fb.argmax(1)], bool((fb >= 0).all() and fb.max() <= 1)
    ((4, 257), [17, 41, 80, 142], True)
    """
    def mel(f):
        return 2595.0 * np.log10(1.0 + f / 700.0)

    def hz(m):
        return 700.0 * (10 ** (m / 2595.0) - 1.0)
    edges = hz(np.linspace(mel(fmin), mel(fmax), n_mels + 2))
    freqs = np.linspace(0, rate / 2, n_fft // 2 + 1)
    fb = np.zeros((n_mels, len(freqs)))
    for k in range(n_mels):
        lo, mid, hi = edges[k], edges[k + 1], edges[k + 2]
        up = (freqs - lo) / max(mid - lo, 1e-9)
        down = (hi - freqs) / max(hi - mid, 1e-9)
        fb[k] = np.clip(np.minimum(up, down), 0, None)
    return fb


BLOCK_FRAMES = 2048
"""Analysis frames :func:`log_mel` computes at a time (20 s of sound: a few megabytes, whatever the length)."""


def log_mel(samples: np.ndarray, n_mels: int = 40, fmin: float = 60.0, fmax: float = 7600.0,
            win_ms: float = 25.0, hop_ms: float = 10.0,
            filters: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(log-mel frames (n, n_mels), their centre times in seconds (n,))`` of 16 kHz samples; ``filters``
    the transposed float32 filterbank (:func:`mel_filterbank`), when the caller keeps one.

    Parameters
    ----------
    samples : array ``(n_samples,)``
        Mono samples at 16 kHz on int16's scale (divided by 32768); fewer than one window are zero-padded to one.
    n_mels : int
    fmin, fmax : float
        The bands' range, Hz (unused when ``filters`` is given).
    win_ms, hop_ms : float
        Hann window length and step, ms; the FFT length is the window's rounded up to a power of two.
    filters : float32 array ``(n_fft // 2 + 1, n_mels)``, optional
        ``mel_filterbank(...).T``; made from ``n_mels``, ``fmin`` and ``fmax`` when None.

    Returns
    -------
    frames : float32 array ``(n, n_mels)``
        ``log(energy + 1e-6)`` per band, ``n = 1 + (n_samples - window) // hop``.
    times : float64 array ``(n,)``
        Each window's centre, s.

    Examples
    --------
    >>> import numpy as np
    >>> tone = (3000 * np.sin(2 * np.pi * 1000 * np.arange(16000) / 16000)).astype(np.int16)   # 1 s at 1 kHz
    >>> mel, times = log_mel(tone, n_mels=8)
    >>> mel.shape, mel.dtype.name, [round(float(t), 4) for t in times[:2]], int(mel.mean(0).argmax())
    ((98, 8), 'float32', [0.0125, 0.0225], 2)
    """
    x = np.asarray(samples)                     # scaled a block at a time (a float copy of an hour is 230 MB)
    win, hop = int(round(RATE * win_ms / 1000)), int(round(RATE * hop_ms / 1000))
    n_fft = 1 << (win - 1).bit_length()
    if len(x) < win:
        x = np.pad(x.astype(np.float32), (0, win - len(x)))
    n = 1 + (len(x) - win) // hop
    if filters is None:
        filters = mel_filterbank(n_mels, n_fft, RATE, fmin, fmax).T.astype(np.float32)
    window = np.hanning(win).astype(np.float32)
    out = np.empty((n, filters.shape[1]), np.float32)
    for a in range(0, n, BLOCK_FRAMES):          # in blocks: memory flat in the recording's length
        b = min(a + BLOCK_FRAMES, n)
        seg = x[a * hop:(b - 1) * hop + win].astype(np.float32) / 32768.0
        idx = np.arange(win)[None, :] + hop * np.arange(b - a)[:, None]
        power = np.abs(np.fft.rfft(seg[idx] * window, n_fft, axis=1)) ** 2
        out[a:b] = np.log(power @ filters + 1e-6)
    return out, (np.arange(n) * hop + win / 2) / RATE


def to_video_frames(values: np.ndarray, times: np.ndarray, n_frames: int, fps: float) -> np.ndarray:
    """Per-video-frame means ``(n_frames, d)`` of ``values`` sampled at ``times`` (see the module docstring).

    Parameters
    ----------
    values : array ``(n, d)``
    times : array ``(n,)``
        Their times, s, ascending; those past the last video frame count towards the last.
    n_frames : int
    fps : float
        Video frame ``k`` spans ``[k / fps, (k + 1) / fps)``.

    Returns
    -------
    float32 array ``(n_frames, d)``
        The mean of the values in each frame; a frame with none takes the first value at or after its centre
        (the last value past the end).

    Examples
    --------
    >>> import numpy as np
    >>> times = np.array([0.01, 0.03, 0.05, 0.07, 0.09, 0.11])                 # 6 values, 4 frames of 40 ms
    >>> to_video_frames(np.arange(6.0)[:, None], times, 4, 25.0).ravel().tolist()
    [0.5, 2.5, 4.5, 5.0]
    """
    k = np.clip(np.floor(times * fps).astype(int), 0, n_frames - 1)
    sums = np.zeros((n_frames, values.shape[1]), dtype=np.float64)
    np.add.at(sums, k, values)
    counts = np.bincount(k, minlength=n_frames)
    out = np.empty_like(sums)
    have = counts > 0
    out[have] = sums[have] / counts[have, None]
    if not have.all():
        centres = (np.arange(n_frames) + 0.5) / fps
        nearest = np.clip(np.searchsorted(times, centres), 0, len(times) - 1)
        out[~have] = values[nearest[~have]]
    return out.astype(np.float32)


def windows(frames: np.ndarray, left: int, right: int) -> np.ndarray:
    """Each frame's neighbours from ``left`` before to ``right`` after, edges repeated, flattened:
    ``(n, (left + 1 + right) * d)``.

    Parameters
    ----------
    frames : array ``(n, d)``
    left, right : int
        Frames before and after.

    Returns
    -------
    array ``(n, (left + 1 + right) * d)``
        Row ``t``: frames ``t - left .. t + right`` (clipped to ``0 .. n - 1``), one after the other.

    Examples
    --------
    >>> import numpy as np
    >>> windows(np.arange(4.0)[:, None], 1, 1).tolist()
    [[0.0, 0.0, 1.0], [0.0, 1.0, 2.0], [1.0, 2.0, 3.0], [2.0, 3.0, 3.0]]
    >>> windows(np.zeros((5, 3)), 2, 1).shape
    (5, 12)
    """
    n = len(frames)
    idx = np.clip(np.arange(n)[:, None] + np.arange(-left, right + 1)[None, :], 0, n - 1)
    return frames[idx].reshape(n, -1)


PRIOR_SECONDS, FORGET_SECONDS = 1.0, 10.0
"""The running mean of ``normalise="running"``: the training recordings' mean counts as this many seconds of
the recording's own frames at its start, and the mean forgets over this many seconds."""


class RunningMean:
    """The causal per-band mean of a recording's log-mel frames (``normalise="running"``): frame ``j``'s mean
    is ``m_j = m_{j-1} + (f_j - m_{j-1}) / min(j + 1 + w0, tau)``, from ``m_{-1}`` the training recordings'
    mean, with ``w0`` :data:`PRIOR_SECONDS` and ``tau`` :data:`FORGET_SECONDS` of frames at ``fps``; a frame's
    feature is ``f_j - m_j``. Causal, so a stream (:class:`MelStream`) and the whole recording
    (:meth:`AudioColumns.transform`) give the same numbers: it removes the microphone's, the room's and the
    voice's average spectrum as it learns it.

    Examples
    --------
    >>> rm = RunningMean(np.zeros(2, np.float32), fps=25.0)
    >>> [rm.step(np.array([1.0, 2.0], np.float32)).astype(float).round(3).tolist() for _ in range(2)]
    [[0.962, 1.923], [0.926, 1.852]]
    """

    def __init__(self, prior, fps: float):
        self.mean = np.asarray(prior, np.float64).copy()
        self.w0, self.tau = PRIOR_SECONDS * fps, max(FORGET_SECONDS * fps, 1.0)
        self.j = 0

    def step(self, frame: np.ndarray) -> np.ndarray:
        """The next frame less the running mean (including it), float32."""
        self.mean += (frame.astype(np.float64) - self.mean) / min(self.j + 1 + self.w0, self.tau)
        self.j += 1
        return (frame.astype(np.float64) - self.mean).astype(np.float32)

    def apply(self, frames: np.ndarray) -> np.ndarray:
        """Every frame of a recording in turn (:meth:`step`)."""
        out = np.empty(np.shape(frames), np.float32)
        for j, f in enumerate(frames):
            out[j] = self.step(f)
        return out


class MelStream:
    """The streaming twin of :meth:`AudioFeatures.transform <common.features.audio.AudioFeatures.transform>`
    (without phones): samples in, each video frame's standardised window of log-mel features out as soon as
    it is final.

    Video frame ``j`` (at ``fps``) has its features once the last 10 ms mel window centred inside it has been
    computed (its 25 ms of samples arrived): the mean of the windows centred in it, as
    :func:`to_video_frames` (a frame no window is centred in takes the next window's). Row ``i``, the
    mapper's input for frame ``i``, reads frames ``i - left`` to ``i + right`` (edges repeated), so it is
    final once frame ``i + right`` is; at the end of the stream (:meth:`finish`) the last frames repeat, as
    offline. Every step works on a fixed-size piece, so the same samples give the same numbers however
    they are chunked.

    Parameters
    ----------
    n_mels : int
    fmin, fmax : float, Hz
    mean, std : float32 arrays ``(n_mels,)``, the fitted standardisation
    left, right : int, frames of context before and after
    fps : float, the video frame rate
    prior : float32 array ``(n_mels,)``, optional, with it each frame first less its :class:`RunningMean`
    """

    def __init__(self, n_mels: int, fmin: float, fmax: float, mean, std, left: int, right: int, fps: float,
                 prior=None):
        self.n_mels, self.fmin, self.fmax, self.fps = n_mels, fmin, fmax, fps
        self.mean, self.std = np.asarray(mean, np.float32), np.asarray(std, np.float32)
        self._running = None if prior is None else RunningMean(prior, fps)
        self.left, self.right = int(left), int(right)
        self._filters = mel_filterbank(n_mels, 512, RATE, fmin, fmax).T.astype(np.float32)
        self._buf = np.zeros(0, np.int16)     # samples from absolute index self._base on
        self._base = 0
        self._n = 0                           # samples received
        self._mel_next = 0                    # next 25 ms window
        self._acc = None                      # [video frame, sum, count] being filled
        self._last_mel = None
        self._feat: dict[int, np.ndarray] = {}  # standardised features of complete video frames
        self._feat_at: dict[int, int] = {}    # ... and the sample count each needed
        self.n_feat = 0
        self.n_rows = 0

    def push(self, samples: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Take the next int16 samples; returns the rows ``(i, float32 (left + 1 + right) * n_mels)`` that
        became final, in order."""
        self._buf = np.concatenate([self._buf, samples])
        self._n += len(samples)
        self._windows(None)
        return self._rows(None)

    def finish(self, n_frames: int) -> list[tuple[int, np.ndarray]]:
        """End the stream, which has ``n_frames`` video frames: the remaining rows."""
        if self._mel_next == 0 and self._n < WIN:       # offline pads a recording shorter than one window
            self._buf = np.concatenate([self._buf, np.zeros(WIN - self._n, np.int16)])
        self._windows(n_frames)
        return self._rows(n_frames)

    def ready_at(self, j: int) -> int:
        """The sample count frame ``j``'s features needed (the stream's length if not yet final)."""
        return self._feat_at.get(j, self._n)

    def forget(self, j: int) -> None:
        """What frame ``j`` needed is no longer asked for."""
        self._feat_at.pop(j, None)

    def _complete(self, j: int, value: np.ndarray, at: int):
        value = value.astype(np.float32)
        if self._running is not None:               # frames complete in order: the running mean is causal
            value = self._running.step(value)
        self._feat[j] = ((value - self.mean) / self.std).astype(np.float32)
        self._feat_at[j] = at
        self.n_feat = j + 1

    def _windows(self, n_frames: int | None):
        end = n_frames is not None
        while self._mel_next * HOP + WIN <= self._base + len(self._buf):
            i = self._mel_next
            a = i * HOP - self._base
            mel = log_mel(self._buf[a:a + WIN], self.n_mels, self.fmin, self.fmax,
                          filters=self._filters)[0][0].astype(np.float64)
            at = min(i * HOP + WIN, self._n)
            v = int(np.floor((i * HOP + WIN / 2) / RATE * self.fps))
            if end:
                v = min(v, n_frames - 1)
            if self._acc is not None and v != self._acc[0]:
                j, total, count = self._acc
                self._complete(j, (total / count).astype(np.float32), at)
                self._acc = None
            for gap in range(self.n_feat, v):      # a frame no window is centred in: the nearest, the next one
                self._complete(gap, mel.astype(np.float32), at)
            if self._acc is None:
                self._acc = [v, np.zeros_like(mel), 0]
            self._acc[1] += mel
            self._acc[2] += 1
            self._last_mel = mel
            self._mel_next += 1
        if end:
            if self._acc is not None:
                j, total, count = self._acc
                self._complete(j, (total / count).astype(np.float32), self._n)
                self._acc = None
            for j in range(self.n_feat, n_frames):      # frames after the last window: the last window
                self._complete(j, self._last_mel.astype(np.float32), self._n)
        keep_from = self._mel_next * HOP
        if keep_from > self._base:
            self._buf = self._buf[keep_from - self._base:]
            self._base = keep_from

    def _rows(self, n_frames: int | None) -> list[tuple[int, np.ndarray]]:
        out = []
        while True:
            i = self.n_rows
            if n_frames is not None:
                if i >= n_frames:
                    break
                last = n_frames - 1
            else:
                last = None
                if i + self.right >= self.n_feat:
                    break
            idx = [max(i + d, 0) if last is None else min(max(i + d, 0), last)
                   for d in range(-self.left, self.right + 1)]
            out.append((i, np.concatenate([self._feat[j] for j in idx])))
            self.n_rows = i + 1
            self._feat.pop(i - self.left, None)        # no later row reads it (keys are every frame in turn)
        return out


class AudioColumns:
    """The inference of :class:`~common.features.audio.AudioFeatures` with NumPy alone: a fitted instance's
    parameters (``n_mels``, ``left``, ``right``, ``fmin``, ``fmax``) and state (``mean_``, ``std_``,
    ``phones_``) turn utterances with their recordings into features, offline or as a stream. The estimator
    is this plus ``fit`` and scikit-learn's contract; :mod:`reports.lipsync.runtime` builds one of these
    from a saved model folder.
    """

    def frames(self, utt) -> np.ndarray:
        """The utterance's log-mel energies per video frame ``(n_frames, n_mels)``, not standardised.

        Parameters
        ----------
        utt : Utterance
            With its recording (``utt.audio``).

        Returns
        -------
        float32 array ``(n_frames, n_mels)``

        Raises
        ------
        VsynthError
            If the utterance carries no recording.
        """
        audio = getattr(utt, "audio", None)
        if audio is None:
            raise VsynthError(f"utterance {utt.id}: no recording to read audio features from; systems on audio "
                              f"need utterances that carry their sound (utt.with_audio(samples), or a corpus with "
                              f"audio through common.corpus.cache.corpus_data(..., audio=True))")
        mel, times = log_mel(audio, self.n_mels, self.fmin, self.fmax)
        return to_video_frames(mel, times, utt.n_frames, utt.fps)

    def normalised(self, utt) -> np.ndarray:
        """:meth:`frames`, less their :class:`RunningMean` with ``normalise="running"`` (not standardised)."""
        f = self.frames(utt)
        if getattr(self, "normalise", "corpus") == "running":
            f = RunningMean(self.prior_, utt.fps).apply(f)
        return f

    def transform(self, X) -> list[FeatureSequence]:
        """Standardised log-mel windows per video frame, after the linguistic features if ``phones`` was given.

        Parameters
        ----------
        X : list of Utterance
            With their recordings.

        Returns
        -------
        list of FeatureSequence
            One per utterance, ``n_frames`` rows: without ``phones``, no one-hot blocks and ``n_features_out_``
            numeric columns; with them, their one-hot blocks, then their numeric columns, then the sound's.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before :meth:`fit`.
        """
        _require_fitted(self)
        X = list(X)
        out = []
        ling = self.phones_.transform(X) if self.phones_ is not None else [None] * len(X)
        for u, lf in zip(X, ling):
            f = (self.normalised(u) - self.mean_) / self.std_
            num = windows(f, self.left, self.right)
            if lf is None:
                out.append(FeatureSequence(np.zeros((len(num), 0), np.int32), np.ascontiguousarray(num, np.float32), 0))
            else:
                out.append(FeatureSequence(lf.indices, np.ascontiguousarray(np.hstack([lf.numeric, num]), np.float32),
                                           lf.n_onehot))
        return out

    def stream(self, fps: float) -> MelStream:
        """The streaming twin of :meth:`transform` for a stream of samples at video rate ``fps``: a
        :class:`common.features.mel.MelStream` with this fit's standardisation and window (the sound's columns
        only: a stream has no phones).

        Parameters
        ----------
        fps : float

        Returns
        -------
        MelStream

        Raises
        ------
        VsynthError
            If ``phones`` was given (a stream has no transcript to read phones from).
        """
        _require_fitted(self)
        if self.phones_ is not None:
            raise VsynthError("AudioFeatures with phones cannot stream: a live stream has no transcript")
        running = getattr(self, "normalise", "corpus") == "running"
        return MelStream(self.n_mels, self.fmin, self.fmax, self.mean_, self.std_, self.left, self.right, fps,
                         prior=self.prior_ if running else None)

    def _get_state(self) -> dict:
        return {"mean": self.mean_, "std": self.std_, **({"phones": self.phones_} if self.phones_ is not None else {}),
                **({"prior": self.prior_} if getattr(self, "prior_", None) is not None else {})}

    def _set_state(self, state: dict) -> None:
        self.mean_, self.std_ = np.asarray(state["mean"], np.float32), np.asarray(state["std"], np.float32)
        self.prior_ = np.asarray(state["prior"], np.float32) if "prior" in state else None
        self.n_features_out_ = self.n_mels * (self.left + 1 + self.right)
        self.phones_ = state.get("phones")


def _require_fitted(est) -> None:
    """scikit-learn's NotFittedError before ``fit`` (imported only then: the fitted path needs no scikit-learn)."""
    if "mean_" not in est.__dict__:
        from sklearn.exceptions import NotFittedError

        raise NotFittedError("AudioFeatures is not fitted: call fit(utterances) first")
