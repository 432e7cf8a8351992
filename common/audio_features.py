"""Audio features of an utterance's recording at the video's frame rate: the input of the systems that map
sound to motion directly, without recognising or aligning phones (ours, beside the paper's systems, which
map text to motion).

:class:`AudioFeatures` is a transformer from utterances carrying their recording
(:meth:`common.labels.Utterance.with_audio`: mono int16 at 16 kHz) to
:class:`~common.features.FeatureSequence` objects of numeric columns only, one row per video frame, as the
DNN and LSTM mappers take them:

1. log-mel energies: a 25 ms Hann window every 10 ms, ``n_mels`` triangular mel bands (HTK's mel scale)
   between ``fmin`` and ``fmax``, ``log(energy + 1e-6)``;
2. resampled to the video's frames: each frame's value is the mean of the mel frames whose centres fall in
   it (a frame with none takes its nearest mel frame), so a frame and its sound line up exactly;
3. standardised per band with the training utterances' mean and deviation (learnt by :meth:`fit`);
4. a window of ``left`` frames before and ``right`` after each frame (edges repeated), flattened: the
   lookahead a live use has to wait for is ``right`` frames;
5. with ``phones`` (a :class:`~common.features.LinguisticFeatures`), the utterance's linguistic features
   beside them (its one-hot blocks, then its numeric columns, then the sound's): for recordings timed by
   forced alignment to their transcripts, the sound and the aligned phones together.

>>> from common.audio_features import AudioFeatures
>>> feats = AudioFeatures(left=7, right=7).fit(train_utterances)      # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from .errors import VsynthError
from .features import FeatureSequence
from .persist import Persistent

RATE = 16000


def mel_filterbank(n_mels: int, n_fft: int, rate: int = RATE, fmin: float = 60.0, fmax: float = 7600.0) -> np.ndarray:
    """Triangular mel filters ``(n_mels, n_fft // 2 + 1)`` on HTK's mel scale."""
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
            win_ms: float = 25.0, hop_ms: float = 10.0, filters: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(log-mel frames (n, n_mels), their centre times in seconds (n,))`` of 16 kHz samples; ``filters``
    the transposed float32 filterbank (:func:`mel_filterbank`), when the caller keeps one."""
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
    """Per-video-frame means ``(n_frames, d)`` of ``values`` sampled at ``times`` (see the module docstring)."""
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
    ``(n, (left + 1 + right) * d)``."""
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
        """The utterance's log-mel energies per video frame ``(n_frames, n_mels)``, not standardised."""
        audio = getattr(utt, "audio", None)
        if audio is None:
            raise VsynthError(f"utterance {utt.id}: no recording to read audio features from; systems on audio "
                              f"need utterances that carry their sound (utt.with_audio(samples), or a corpus with "
                              f"audio through common.corpus.cache.corpus_data(..., audio=True))")
        mel, times = log_mel(audio, self.n_mels, self.fmin, self.fmax)
        return to_video_frames(mel, times, utt.n_frames, utt.fps)

    def fit(self, X, y=None):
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
