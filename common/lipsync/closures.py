"""Lip closures heard in the sound: where the lips shut for m, b, p, found without a transcript.

A system on the sound alone predicts the mean mouth of what the sound allows, and a bilabial's closure is
too short and too much like its neighbours' (the mouth barely open around it) for that mean to close: its
lips never meet, and without phones no rule can close them. So the closure is predicted as its own target:
:class:`ClosureDetector`, a logistic regression over a window of standardised log-mel frames (the sound
model's own 40 bands, 10 ms apart, ``left`` frames before and ``right`` after each: a bilabial is the
murmur of an m or the silence and burst of a b or p), fitted on a corpus's training recordings against the
frames our forced alignment puts inside m, b and p (:func:`common.lipsync.learning.fit_closures`), its
threshold chosen on the validation recordings. Lip-sync gives the frames it finds the closed mouth (A).
NumPy only: it runs where the rest of lip-sync runs, from its state in a model folder's ``system.json``.
"""

from __future__ import annotations

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.features.mel import HOP, WIN, log_mel

BILABIALS = ("m", "b", "p")
MAX_SHARE = 0.15
"""The largest share of a recording's speech a detector may close: where it would close more (a voice far
from the one it learnt, whose sound it misreads as closures), only the frames it is surest of, that share, are
closed. On GRID s1's validation recordings its closures take a median 5% of the speech (at most 13.5%);
m, b and p a median 7.5%."""
ABSTAIN = 0.3
"""Where a detector would close more than this share of a recording's speech, it hears a voice it does not
know at all (flite's kal and slt: a median 64% and 32%, where GRID s1's own recordings are at 5%) and closes
nothing there: no closure is better than closures all through the vowels."""


def context(frames: np.ndarray, left: int, right: int) -> np.ndarray:
    """Each frame's neighbours ``left`` before to ``right`` after (edges repeated), flattened."""
    n = len(frames)
    idx = np.clip(np.arange(n)[:, None] + np.arange(-left, right + 1)[None], 0, n - 1)
    return frames[idx].reshape(n, -1)


def mel_frames(samples, n_mels: int, fmin: float, fmax: float, mean, std) -> np.ndarray:
    """Standardised log-mel frames ``(n, n_mels)`` of 16 kHz samples, one per 10 ms (centred at 12.5 ms + 10 ms k)."""
    mel, _ = log_mel(samples, n_mels, fmin, fmax)
    return ((mel - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)).astype(np.float32)


class ClosureDetector:
    """Per 10 ms of sound, the probability that the lips are shut for a bilabial (see the module docstring).

    Attributes
    ----------
    n_mels, fmin, fmax, mean, std : the log-mel analysis and its standardisation (the sound model's)
    left, right : int, mel frames of context before and after
    coef : array ``(n_mels * (left + 1 + right),)``, intercept : float, the logistic regression
    threshold : float, the probability from which a frame is a closure
    """

    KEYS = ("n_mels", "fmin", "fmax", "mean", "std", "left", "right", "coef", "intercept", "threshold")

    def __init__(self, **state):
        missing = [k for k in self.KEYS if k not in state]
        if missing:
            raise VsynthError(f"a closure detector's state is malformed: {', '.join(missing)} missing")
        for k in self.KEYS:
            setattr(self, k, state[k])
        self.mean, self.std = np.asarray(self.mean, np.float32), np.asarray(self.std, np.float32)
        self.coef = np.asarray(self.coef, np.float64)
        self.left, self.right, self.n_mels = int(self.left), int(self.right), int(self.n_mels)
        if self.coef.shape != (self.n_mels * (self.left + 1 + self.right),) or self.mean.shape != (self.n_mels,):
            raise VsynthError(f"a closure detector's state is malformed: {self.coef.shape[0]} coefficients for "
                              f"{self.n_mels} bands and {self.left + 1 + self.right} frames")
        self.extra = {k: v for k, v in state.items() if k not in self.KEYS}

    def to_dict(self) -> dict:
        """The state as plain lists (for ``system.json``)."""
        out = {k: getattr(self, k) for k in self.KEYS}
        out.update(mean=self.mean.tolist(), std=self.std.tolist(), coef=self.coef.tolist(),
                   intercept=float(self.intercept), threshold=float(self.threshold))
        return {**out, **self.extra}

    def probabilities(self, samples) -> np.ndarray:
        """The closure probability of each 10 ms mel frame of the samples, ``(n_mel_frames,)``."""
        x = context(mel_frames(samples, self.n_mels, self.fmin, self.fmax, self.mean, self.std), self.left, self.right)
        return 1.0 / (1.0 + np.exp(-(x.astype(np.float64) @ self.coef + self.intercept)))

    def frames(self, samples, rate: float, n: int, speech=None) -> np.ndarray:
        """Whether each of ``n`` frames at ``rate`` (frame k from ``k / rate``) is a closure: the mel frame
        nearest its middle above :attr:`threshold`, and (given ``speech``, the frames that are not pauses) at
        most :data:`MAX_SHARE` of the speech frames, the likeliest; none where it would close more than
        :data:`ABSTAIN` of them."""
        p = self.probabilities(samples)
        centre = ((np.arange(n) + 0.5) / rate * RATE - WIN / 2) / HOP
        p = p[np.clip(np.round(centre).astype(int), 0, len(p) - 1)]
        threshold = self.threshold
        if speech is not None and np.any(speech):
            speech = np.asarray(speech, bool)
            share = np.mean(p[speech] > threshold)
            if share > ABSTAIN:
                return np.zeros(n, bool)
            if share > MAX_SHARE:
                threshold = max(threshold, float(np.quantile(p[speech], 1 - MAX_SHARE)))
        return p > threshold
