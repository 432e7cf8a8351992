"""Articulatory trajectories of the virtual speaker: Cohen and Massaro's (1993) coarticulation model.

Eight articulatory parameters, each in [0, 1] (:data:`PARAMS`): jaw opening, lip aperture (the gap between
the lips as a fraction of what the jaw allows), rounding/protrusion, spreading, upper-lip raising,
labiodental contact, teeth visibility and tongue visibility.

Each phone token ``s`` has a target ``T_s`` and, per parameter, a dominance function
``D_s(t) = alpha_s * exp(-theta_s * |t - c_s| ** c)`` with its own ``theta`` before the centre
(anticipation) and after it (carry-over). The parameter track is ``sum_s D_s T_s / sum_s D_s``. ``c`` is 1
except for the lip-closure and lip-to-teeth gestures, whose dominance is Gaussian (``c = 2``, 35 ms wide):
flat at the top, so a one-frame /b/ still closes the lips, and quickly gone, so it does not eat the
neighbouring vowels.

How the model produces the facts of visual speech:

- /p b m/ dominate lip aperture with ``alpha = 40`` (Gaussian, 35 ms) and a target of 0, so the lips close in
  every token, whatever the neighbours (checked by ``tests/test_corpus_builtin.py``);
- /f v/ dominate labiodental contact (target 1, ``alpha = 20``, Gaussian): the lower lip meets the upper teeth;
- consonants barely constrain rounding (``alpha = 0.05``) while rounded vowels and /w/ spread their rounding
  dominance far ahead (``theta`` before the centre 3.5 /s, about 290 ms to 1/e), so rounding is anticipated
  across several preceding consonants ("strew", "construe");
- dominance centres sit ``lead`` seconds (30-55 ms per utterance) before the acoustic centres: the
  articulators move before the sound, so visual onsets lead acoustic onsets by tens of ms;
- short segments are swamped by their neighbours' dominance: fast speech undershoots targets;
- vowels of stressed syllables have their target pushed away from rest (x 1.15) and dominance raised;
  unstressed ones are pulled towards rest (x 0.8);
- pauses have the rest posture with strong dominance, so the mouth returns to rest in pauses;
- diphthongs are two half-length targets (``ay`` = ``aa`` then ``iy``).

What cannot be predicted from the text (what the reference dynamic visemes of the paper capture and a
text-driven model cannot): the utterance's articulation effort (x N(1, 0.08) on every target's distance from
rest), its visual lead (30-55 ms), per-token target jitter (N(0, 0.04) per parameter), and the speaking rate
(0.85-1.2) that the labels' durations carry but a text-only duration model does not know.
"""

from __future__ import annotations

import numpy as np

PARAMS = ("jaw", "aperture", "round", "spread", "raise", "labiodental", "teeth", "tongue")
_K = len(PARAMS)
REST = np.array([0.06, 0.0, 0.10, 0.35, 0.0, 0.0, 0.0, 0.0])

#               jaw   apert round spread raise  labd  teeth tongue
_V = {
    "aa": (0.85, 0.90, 0.10, 0.50, 0.30, 0.0, 0.40, 0.30),
    "ae": (0.72, 0.85, 0.00, 0.75, 0.40, 0.0, 0.60, 0.30),
    "ah": (0.55, 0.65, 0.10, 0.50, 0.20, 0.0, 0.30, 0.20),
    "ao": (0.70, 0.70, 0.60, 0.25, 0.20, 0.0, 0.20, 0.20),
    "eh": (0.50, 0.60, 0.00, 0.70, 0.35, 0.0, 0.60, 0.30),
    "er": (0.35, 0.40, 0.50, 0.35, 0.20, 0.0, 0.30, 0.10),
    "ih": (0.30, 0.40, 0.00, 0.75, 0.30, 0.0, 0.70, 0.20),
    "iy": (0.20, 0.30, 0.00, 0.90, 0.30, 0.0, 0.80, 0.10),
    "uh": (0.30, 0.35, 0.70, 0.20, 0.10, 0.0, 0.10, 0.10),
    "uw": (0.20, 0.25, 0.95, 0.05, 0.10, 0.0, 0.00, 0.00),
    "ow": (0.55, 0.55, 0.75, 0.20, 0.15, 0.0, 0.10, 0.10),
}
DIPHTHONGS = {"aw": ("aa", "uw"), "ay": ("aa", "iy"), "ey": ("eh", "iy"), "ow": ("ow", "uw"), "oy": ("ao", "iy")}

# consonants: (targets, alphas); an alpha near 0 leaves the parameter to the neighbours
_FREE = 0.05
_C: dict[str, tuple[tuple, tuple]] = {}


def _cons(phones, target, alpha):
    for p in phones.split():
        _C[p] = (target, alpha)


_cons("p b m", (0.15, 0.00, 0.10, 0.35, 0.00, 0.0, 0.0, 0.0), (1.0, 40.0, _FREE, 0.3, 0.5, 5.0, 5.0, 5.0))
_cons("f v", (0.15, 0.10, 0.10, 0.40, 0.50, 1.0, 0.7, 0.0), (1.0, 8.0, _FREE, 0.3, 1.0, 20.0, 3.0, 2.0))
_cons("th dh", (0.20, 0.30, 0.10, 0.45, 0.30, 0.0, 0.8, 1.0), (1.0, 2.0, _FREE, 0.2, 0.3, 5.0, 2.0, 10.0))
_cons("s z", (0.12, 0.25, 0.10, 0.60, 0.30, 0.0, 0.9, 0.0), (3.0, 1.0, _FREE, 0.3, 0.3, 5.0, 2.0, 2.0))
_cons("sh zh ch jh", (0.15, 0.30, 0.70, 0.25, 0.40, 0.0, 0.7, 0.0), (2.0, 1.0, 3.0, 1.0, 0.5, 5.0, 1.0, 2.0))
_cons("t d n", (0.20, 0.30, 0.10, 0.45, 0.20, 0.0, 0.5, 0.3), (1.0, 0.5, _FREE, 0.2, 0.2, 5.0, 0.5, 0.5))
_cons("l", (0.30, 0.40, 0.10, 0.45, 0.20, 0.0, 0.4, 0.6), (0.5, 0.3, _FREE, 0.2, 0.2, 5.0, 0.3, 1.0))
_cons("r", (0.25, 0.35, 0.55, 0.25, 0.20, 0.0, 0.3, 0.1), (0.5, 0.5, 2.0, 0.5, 0.2, 5.0, 0.3, 0.3))
_cons("w", (0.15, 0.15, 1.00, 0.00, 0.10, 0.0, 0.0, 0.0), (1.0, 3.0, 5.0, 3.0, 0.3, 5.0, 1.0, 1.0))
_cons("y", (0.15, 0.30, 0.00, 0.80, 0.30, 0.0, 0.6, 0.1), (1.0, 0.5, 0.5, 1.0, 0.3, 5.0, 0.5, 0.5))
_cons("k g ng", (0.30, 0.45, 0.10, 0.45, 0.20, 0.0, 0.3, 0.1), (0.5, 0.3, _FREE, 0.1, 0.1, 5.0, 0.2, 0.3))
_cons("hh", (0.40, 0.50, 0.10, 0.45, 0.20, 0.0, 0.3, 0.1), (_FREE, 0.1, _FREE, _FREE, _FREE, 5.0, _FREE, _FREE))

_VOWEL_ALPHA = np.array([1.0, 1.0, 1.0, 1.0, 0.6, 5.0, 0.6, 0.5])
_ROUNDED = {"uw", "uh", "ow", "ao", "er"}
THETA = 14.0             # per second, both sides, unless below
LIP_GESTURE_S = 0.035    # bilabial closure and labiodental contact: Gaussian dominance (c = 2) of this width
THETA_ROUND_BEFORE = 3.5  # rounding is anticipated far ahead
THETA_ROUND_AFTER = 8.0


def _targets(phone: str):
    """Target and alpha vectors of a monophthong, consonant or pause."""
    if phone in ("sil", "sp"):
        alpha = np.full(_K, 3.0 if phone == "sil" else 0.8)
        return REST.copy(), alpha
    if phone in _V:
        return np.array(_V[phone]), _VOWEL_ALPHA.copy()
    t, a = _C[phone]
    return np.array(t), np.array(a)


def segments(phones, fps: float, rng: np.random.Generator, effort: float, lead: float, jitter: float = 0.04):
    """Dominance segments of one utterance.

    A diphthong gives two segments (its halves), every other phone one; each segment's centre is its
    interval's middle minus ``lead``. Targets of the parameters a segment controls (alpha above 0.2) are moved
    away from rest by ``effort`` (x 1.15 in stressed vowels, x 0.8 in unstressed ones) plus N(0, ``jitter``)
    noise, and clipped to [0, 1].

    Parameters
    ----------
    phones : sequence of Interval
        The phone tier (frames at ``fps``), with stress on vowels.
    fps : float
    rng : numpy.random.Generator
        For the target jitter.
    effort : float
        The utterance's articulation effort (1: the targets as tabled).
    lead : float
        Seconds the dominance centres sit before the acoustic centres.
    jitter : float
        Sd of the per-token target noise.

    Returns
    -------
    centres : (n_seg,) seconds; targets, alphas, theta_before, theta_after, power : (n_seg, 8)

    Examples
    --------
    >>> import numpy as np
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("ba", 2, 10)], [Interval("sil", 0, 2),
    ...     Interval("b", 2, 4), Interval("aa", 4, 10, 1), Interval("sil", 10, 12)])
    >>> seg = segments(utt.phones, 25, np.random.default_rng(0), effort=1.0, lead=0.04)
    >>> len(seg), seg[1].shape, [round(float(c), 2) for c in seg[0]]
    (6, (4, 8), [0.0, 0.08, 0.24, 0.4])
    """
    centres, targets, alphas, tb, ta, pw = [], [], [], [], [], []
    for p in phones:
        start, end = p.start / fps, p.end / fps
        parts = DIPHTHONGS.get(p.label)
        pieces = [(parts[0], start, (start + end) / 2), (parts[1], (start + end) / 2, end)] if parts else \
            [(p.label, start, end)]
        for label, a, b in pieces:
            target, alpha = _targets(label)
            theta_b = np.full(_K, THETA)
            theta_a = np.full(_K, THETA)
            power = np.ones(_K)
            if label in ("p", "b", "m", "f", "v"):
                theta_b[[1, 5]] = theta_a[[1, 5]] = 1 / LIP_GESTURE_S ** 2
                power[[1, 5]] = 2.0
            if label in _ROUNDED or label == "w":
                theta_b[2], theta_a[2] = THETA_ROUND_BEFORE, THETA_ROUND_AFTER
                alpha[2] *= 1.5
            if label not in ("sil", "sp"):
                gain = effort
                if p.stress is not None:
                    gain *= 1.15 if p.stress > 0 else 0.8
                    if p.stress > 0:
                        alpha = alpha * 1.3
                free = alpha > 0.2  # only parameters the segment controls get effort and jitter
                target = np.where(free, REST + gain * (target - REST) + rng.normal(0, jitter, _K), target)
                target = np.clip(target, 0, 1)
                if label in ("p", "b", "m"):
                    target[1] = 0.0
            centres.append((a + b) / 2 - lead)
            targets.append(target)
            alphas.append(alpha)
            tb.append(theta_b)
            ta.append(theta_a)
            pw.append(power)
    return (np.array(centres), np.array(targets), np.array(alphas), np.array(tb), np.array(ta), np.array(pw))


def trajectories(n_frames: int, fps: float, centres, targets, alphas, theta_b, theta_a, power) -> np.ndarray:
    """Parameter tracks ``(n_frames, 8)`` from dominance segments (the model's weighted average).

    Parameters
    ----------
    n_frames : int
    fps : float
    centres, targets, alphas, theta_b, theta_a, power : arrays
        What :func:`segments` returns: ``(n_seg,)`` seconds, then ``(n_seg, 8)`` each.

    Returns
    -------
    array ``(n_frames, 8)``
        The parameters of :data:`PARAMS` at each frame time, each in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("ba", 2, 10)], [Interval("sil", 0, 2),
    ...     Interval("b", 2, 4), Interval("aa", 4, 10, 1), Interval("sil", 10, 12)])
    >>> tracks = trajectories(utt.n_frames, 25, *segments(utt.phones, 25, np.random.default_rng(0), 1.0, 0.04))
    >>> aperture = tracks[:, PARAMS.index("aperture")]             # closed for /b/, open for /aa/
    >>> tracks.shape, round(float(aperture[2]), 2), int(aperture.argmax())
    ((12, 8), 0.0, 6)
    """
    t = np.arange(n_frames) / fps
    tau = t[None, :, None] - centres[:, None, None]                    # (S, T, 1)
    theta = np.where(tau < 0, theta_b[:, None, :], theta_a[:, None, :])  # (S, T, K)
    dom = alphas[:, None, :] * np.exp(-theta * np.abs(tau) ** power[:, None, :])
    dom = np.maximum(dom, 1e-12)
    return (dom * targets[:, None, :]).sum(0) / dom.sum(0)
