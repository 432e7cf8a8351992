"""Audio features of an utterance's recording at the video's frame rate: the input of the systems that map
sound to motion directly, without recognising or aligning phones (ours, beside the paper's systems, which
map text to motion).

:class:`AudioFeatures` is a transformer from utterances carrying their recording
(:meth:`common.labels.Utterance.with_audio`: mono int16 at 16 kHz) to
:class:`~common.features.linguistic.FeatureSequence` objects of numeric columns only, one row per video frame, as the
DNN and LSTM mappers take them:

1. log-mel energies: a 25 ms Hann window every 10 ms, ``n_mels`` triangular mel bands (HTK's mel scale)
   between ``fmin`` and ``fmax``, ``log(energy + 1e-6)``;
2. resampled to the video's frames: each frame's value is the mean of the mel frames whose centres fall in
   it (a frame with none takes the first mel frame at or after its centre, or the last one), so a frame and
   its sound line up exactly;
3. standardised per band with the training utterances' mean and deviation (learnt by :meth:`fit`);
4. a window of ``left`` frames before and ``right`` after each frame (edges repeated), flattened: the
   lookahead a live use has to wait for is ``right`` frames;
5. with ``phones`` (a :class:`~common.features.linguistic.LinguisticFeatures`), the utterance's linguistic features
   beside them (its one-hot blocks, then its numeric columns, then the sound's): for recordings timed by
   forced alignment to their transcripts, the sound and the aligned phones together.

>>> from common.features.audio import AudioFeatures
>>> feats = AudioFeatures(left=7, right=7).fit(train_utterances)      # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from common.errors import VsynthError
from common.features.linguistic import FeatureSequence
from common.persist import Persistent

RATE = 16000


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
    x = np.asarray(samples, dtype=np.float32) / 32768.0
    win, hop = int(round(RATE * win_ms / 1000)), int(round(RATE * hop_ms / 1000))
    n_fft = 1 << (win - 1).bit_length()
    if len(x) < win:
        x = np.pad(x, (0, win - len(x)))
    n = 1 + (len(x) - win) // hop
    idx = np.arange(win)[None, :] + hop * np.arange(n)[:, None]
    frames = x[idx] * np.hanning(win).astype(np.float32)
    power = np.abs(np.fft.rfft(frames, n_fft, axis=1)) ** 2
    if filters is None:
        filters = mel_filterbank(n_mels, n_fft, RATE, fmin, fmax).T.astype(np.float32)
    mel = power @ filters
    return np.log(mel + 1e-6).astype(np.float32), (np.arange(n) * hop + win / 2) / RATE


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


class AudioFeatures(Persistent, TransformerMixin, BaseEstimator):
    """Utterances with their recordings -> log-mel windows at the video's frame rate (see the module docstring).

    Parameters
    ----------
    n_mels : int
        Mel bands.
    left, right : int
        Video frames of context before and after each frame (``right`` is the lookahead).
    fmin, fmax : float
        The mel bands' range, Hz.
    phones : LinguisticFeatures or None
        Linguistic features to put beside the sound's (fitted on the same utterances), or None.

    Attributes
    ----------
    mean_, std_ : float arrays ``(n_mels,)``
        Per-band standardisation, from the training recordings.
    n_features_out_ : int
        The sound's numeric columns.
    phones_ : LinguisticFeatures or None
        ``phones``, fitted.

    Examples
    --------
    >>> import numpy as np
    >>> from common.examples import toy_data
    >>> utts, _ = toy_data()
    >>> rng = np.random.default_rng(0)                          # noise for speech: the shapes are the point
    >>> heard = [u.with_audio(rng.normal(0, 1000, int(u.n_frames / u.fps * 16000)).astype(np.int16))
    ...          for u in utts]
    >>> feats = AudioFeatures(left=2, right=2).fit(heard)
    >>> x = feats.transform(heard[:1])[0]
    >>> len(x) == utts[0].n_frames, x.numeric.shape[1], feats.n_features_out_
    (True, 200, 200)
    """

    def __init__(self, n_mels: int = 40, left: int = 7, right: int = 7, fmin: float = 60.0, fmax: float = 7600.0,
                 phones=None):
        self.n_mels = n_mels
        self.left = left
        self.right = right
        self.fmin = fmin
        self.fmax = fmax
        self.phones = phones

    def _check_params(self):
        for name in ("n_mels", "left", "right"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < (1 if name == "n_mels" else 0):
                raise VsynthError(f"AudioFeatures: {name} must be a whole number >= {1 if name == 'n_mels' else 0}, "
                                  f"got {v!r}")
        if not 0 <= self.fmin < self.fmax <= RATE / 2:
            raise VsynthError(f"AudioFeatures: need 0 <= fmin < fmax <= {RATE // 2} Hz, got {self.fmin}, {self.fmax}")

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

    def fit(self, X, y=None):
        """Check the parameters, learn the per-band mean and deviation, fit ``phones`` (a clone) if given.

        Parameters
        ----------
        X : list of Utterance
            With their recordings.
        y : ignored

        Returns
        -------
        AudioFeatures
            ``self``.

        Raises
        ------
        VsynthError
            For a bad parameter, no utterances, or an utterance without a recording.
        """
        self._check_params()
        X = list(X)
        if not X:
            raise VsynthError("AudioFeatures.fit: no utterances")
        total, sq, n = np.zeros(self.n_mels), np.zeros(self.n_mels), 0
        for u in X:
            f = self.frames(u).astype(np.float64)
            total += f.sum(0)
            sq += (f ** 2).sum(0)
            n += len(f)
        self.mean_ = (total / n).astype(np.float32)
        self.std_ = np.sqrt(np.maximum(sq / n - (total / n) ** 2, 1e-8)).astype(np.float32)
        self.n_features_out_ = self.n_mels * (self.left + 1 + self.right)
        if self.phones is not None:
            from sklearn.base import clone

            self.phones_ = clone(self.phones).fit(X)
        else:
            self.phones_ = None
        return self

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
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "mean_", msg="AudioFeatures is not fitted: call fit(utterances) first")
        X = list(X)
        out = []
        ling = self.phones_.transform(X) if self.phones_ is not None else [None] * len(X)
        for u, lf in zip(X, ling):
            f = (self.frames(u) - self.mean_) / self.std_
            num = windows(f, self.left, self.right)
            if lf is None:
                out.append(FeatureSequence(np.zeros((len(num), 0), np.int32), np.ascontiguousarray(num, np.float32), 0))
            else:
                out.append(FeatureSequence(lf.indices, np.ascontiguousarray(np.hstack([lf.numeric, num]), np.float32),
                                           lf.n_onehot))
        return out

    def get_feature_names_out(self, input_features=None):
        """Column names: ``phones0 ..`` for the linguistic features (if any), then ``mel{band}@{offset:+d}``.

        Parameters
        ----------
        input_features : ignored

        Returns
        -------
        object array of str
        """
        sound = [f"mel{b}@{d:+d}" for d in range(-self.left, self.right + 1) for b in range(self.n_mels)]
        ph = getattr(self, "phones_", None)
        ling = [] if ph is None else [f"phones{k}" for k in range(ph.n_features_)]
        return np.array(ling + sound, dtype=object)

    def _get_state(self) -> dict:
        return {"mean": self.mean_, "std": self.std_, **({"phones": self.phones_} if self.phones_ is not None else {})}

    def _set_state(self, state: dict) -> None:
        self.mean_, self.std_ = np.asarray(state["mean"], np.float32), np.asarray(state["std"], np.float32)
        self.n_features_out_ = self.n_mels * (self.left + 1 + self.right)
        self.phones_ = state.get("phones")
