"""Lip closures heard in the sound: where the lips shut for m, b, p, found without a transcript.

A system on the sound alone predicts the mean mouth of what the sound allows, and a bilabial's closure is
too short and too much like its neighbours' (the mouth barely open around it) for that mean to close: its
lips never meet, and without phones no rule can close them. So the closure is predicted as its own target:
:class:`ClosureDetector`, a logistic regression over a window of standardised log-mel frames (the sound
model's own 40 bands, 10 ms apart, ``left`` frames before and ``right`` after each: a bilabial is the
murmur of an m or the silence and burst of a b or p), or a logistic regression over one hidden layer of
rectified units of that window (the shipped ones: it hears closures in voices the linear one misses),
fitted on a corpus's training recordings against the frames our forced alignment puts inside m, b and p
(:func:`common.lipsync.learning.fit_closures`), its threshold chosen on the validation recordings. Lip-sync
gives the frames it finds the closed mouth (A).
NumPy only: it runs where the rest of lip-sync runs, from its state in a model folder's ``system.json``.
"""

from __future__ import annotations

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.features.mel import HOP, WIN, RunningMean, log_mel

BILABIALS = ("m", "b", "p")
BLOCK = 4096
"""Mel frames whose windows :meth:`ClosureDetector.probabilities` forms at a time (41 s of sound)."""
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


def mel_frames(samples, n_mels: int, fmin: float, fmax: float, mean, std, prior=None) -> np.ndarray:
    """Standardised log-mel frames ``(n, n_mels)`` of 16 kHz samples, one per 10 ms (centred at 12.5 ms + 10 ms
    k); with ``prior``, each first less its running mean (:class:`common.features.mel.RunningMean`, as the
    sound model's ``normalise="running"``)."""
    mel, _ = log_mel(samples, n_mels, fmin, fmax)
    if prior is not None:
        mel = RunningMean(prior, 1 / (HOP / RATE)).apply(mel)
    return ((mel - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)).astype(np.float32)


class ClosureDetector:
    """Per 10 ms of sound, the probability that the lips are shut for a bilabial (see the module docstring).

    Attributes
    ----------
    n_mels, fmin, fmax, mean, std : the log-mel analysis and its standardisation (the sound model's; with a
        ``prior`` in the state, each frame first less its running mean from it)
    left, right : int, mel frames of context before and after
    coef : array ``(n_inputs,)``, intercept : float, the logistic regression, on the window's
        ``n_mels * (left + 1 + right)`` numbers, or with ``hidden`` on the hidden units
    hidden, hidden_bias : optional, arrays ``(n_mels * (left + 1 + right), n_hidden)`` and ``(n_hidden,)``:
        the hidden layer, ``max(0, window @ hidden + hidden_bias)``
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
        n_in = self.n_mels * (self.left + 1 + self.right)
        self.hidden = None
        if state.get("hidden") is not None:
            self.hidden = np.asarray(state["hidden"], np.float32)
            self.hidden_bias = np.asarray(state.get("hidden_bias", ()), np.float32)
            if self.hidden.ndim != 2 or self.hidden.shape[0] != n_in or self.hidden_bias.shape != self.hidden.shape[1:]:
                raise VsynthError(f"a closure detector's state is malformed: a hidden layer of shape "
                                  f"{self.hidden.shape} (bias {self.hidden_bias.shape}) for {n_in} inputs")
            n_in = self.hidden.shape[1]
        if self.coef.shape != (n_in,) or self.mean.shape != (self.n_mels,):
            raise VsynthError(f"a closure detector's state is malformed: {self.coef.shape[0]} coefficients for "
                              f"{self.n_mels} bands and {self.left + 1 + self.right} frames"
                              + ("" if self.hidden is None else f" through {n_in} hidden units"))
        self.extra = {k: v for k, v in state.items() if k not in self.KEYS + ("hidden", "hidden_bias")}

    def to_dict(self) -> dict:
        """The state as plain lists (for ``system.json``)."""
        out = {k: getattr(self, k) for k in self.KEYS}
        out.update(mean=self.mean.tolist(), std=self.std.tolist(), coef=self.coef.tolist(),
                   intercept=float(self.intercept), threshold=float(self.threshold))
        if self.hidden is not None:
            out.update(hidden=self.hidden.tolist(), hidden_bias=self.hidden_bias.tolist())
        return {**out, **self.extra}

    def probabilities(self, samples) -> np.ndarray:
        """The closure probability of each 10 ms mel frame of the samples, ``(n_mel_frames,)``."""
        mel = mel_frames(samples, self.n_mels, self.fmin, self.fmax, self.mean, self.std, self.extra.get("prior"))
        out = np.empty(len(mel))
        for a in range(0, len(mel), BLOCK):          # in blocks, each with its context: memory flat in the length
            b = min(a + BLOCK, len(mel))
            lo, hi = max(0, a - self.left), min(len(mel), b + self.right)
            out[a:b] = self.probability(context(mel[lo:hi], self.left, self.right)[a - lo:a - lo + b - a])
        return out

    def probability(self, x: np.ndarray) -> np.ndarray:
        """The closure probability of windows ``x`` ``(n, n_mels * (left + 1 + right))``."""
        if self.hidden is not None:
            x = np.maximum(x.astype(np.float32) @ self.hidden + self.hidden_bias, 0.0)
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
