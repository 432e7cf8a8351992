"""Perturbations of a recording, for training a sound model that hears more than one speaker and one
microphone: speed (its pitch, formants and tempo together, Ko et al. 2015's speed perturbation), a
microphone's or a telephone's band, a room's reverberation, noise, and gain. Each takes and returns 16 kHz
mono samples (float64 on int16's scale) and draws what it needs from the ``numpy.random.Generator`` given,
so a seed gives the same copy; :func:`perturbed` applies a random chain of them.

Speed changes the timing, so it returns the factor: the recording's time ``t`` is the copy's ``t / speed``,
and a target sampled on the recording's frames is resampled onto the copy's (the caller's job).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from common.audio import RATE, resample

SPEEDS = (Fraction(7, 8), Fraction(9, 10), Fraction(19, 20), Fraction(21, 20), Fraction(11, 10), Fraction(8, 7))
"""The speed factors :func:`perturbed` draws from (ratios of small numbers: a short resampling filter)."""


def speed(x: np.ndarray, factor: Fraction) -> np.ndarray:
    """``x`` played ``factor`` times as fast (pitch and formants up by ``factor``, ``len(x) / factor`` samples).

    Examples
    --------
    >>> len(speed(np.zeros(16000), Fraction(8, 7)))
    14000
    """
    f = Fraction(factor)
    return resample(np.asarray(x, np.float64), f.numerator, f.denominator)


def band(x: np.ndarray, low: float, high: float, tilt_db_per_octave: float = 0.0) -> np.ndarray:
    """``x`` through a band-pass of ``low``-``high`` Hz (smooth edges, an octave wide) with a spectral
    ``tilt`` about 1 kHz: a telephone (300-3400 Hz) or a cheap microphone.

    Examples
    --------
    >>> t = np.arange(16000) / 16000
    >>> y = band(np.sin(2 * np.pi * 100 * t) + np.sin(2 * np.pi * 1000 * t), 300, 3400)
    >>> spectrum = np.abs(np.fft.rfft(y))
    >>> bool(spectrum[100] < 0.2 * spectrum[1000])
    True
    """
    x = np.asarray(x, np.float64)
    n = len(x)
    f = np.fft.rfftfreq(n, 1 / RATE)
    octaves_low = np.log2(np.maximum(f, 1.0) / low)
    octaves_high = np.log2(high / np.maximum(f, 1.0))
    gain = np.clip(octaves_low + 1, 0, 1) * np.clip(octaves_high + 1, 0, 1)
    gain = gain * 10 ** (tilt_db_per_octave * np.log2(np.maximum(f, 50.0) / 1000.0) / 20)
    return np.fft.irfft(np.fft.rfft(x) * gain, n)


def reverb(x: np.ndarray, rng: np.random.Generator, rt60: float | None = None, wet: float | None = None) -> np.ndarray:
    """``x`` in a room: convolved with an impulse response of a direct path and exponentially decaying noise
    (``rt60`` s to fall 60 dB; drawn in 0.15-0.6 s), the reverberant part ``wet`` of the direct's energy
    (drawn in 0.1-0.6). The output has ``len(x)`` samples."""
    rt60 = float(rng.uniform(0.15, 0.6)) if rt60 is None else rt60
    wet = float(rng.uniform(0.1, 0.6)) if wet is None else wet
    n = int(rt60 * RATE)
    tail = rng.standard_normal(n) * np.exp(-6.9 * np.arange(n) / n)       # -60 dB at rt60
    tail *= np.sqrt(wet / max(np.sum(tail ** 2), 1e-12))
    ir = np.concatenate([[1.0], np.zeros(int(0.005 * RATE)), tail])     # early reflections after 5 ms
    size = 1 << int(np.ceil(np.log2(len(x) + len(ir))))
    y = np.fft.irfft(np.fft.rfft(x, size) * np.fft.rfft(ir, size), size)[: len(x)]
    return y * np.sqrt(np.sum(x ** 2) / max(np.sum(y ** 2), 1e-12))


def noise(x: np.ndarray, rng: np.random.Generator, snr_db: float, colour: str = "white",
          bed: np.ndarray | None = None) -> np.ndarray:
    """``x`` with noise at ``snr_db`` (of the recording's mean power): white, pink (1/f), or ``bed`` (other
    recordings' sound, looped: babble)."""
    x = np.asarray(x, np.float64)
    if bed is not None and len(bed):
        reps = int(np.ceil(len(x) / len(bed)))
        start = int(rng.integers(0, len(bed)))
        n = np.roll(np.tile(np.asarray(bed, np.float64), reps), -start)[: len(x)]
    else:
        n = rng.standard_normal(len(x))
        if colour == "pink":
            f = np.fft.rfftfreq(len(x), 1 / RATE)
            n = np.fft.irfft(np.fft.rfft(n) / np.sqrt(np.maximum(f, 20.0)), len(x))
    px, pn = np.mean(x ** 2), np.mean(n ** 2)
    if pn <= 0 or px <= 0:
        return x
    return x + n * np.sqrt(px / pn / 10 ** (snr_db / 10))


def padded(x: np.ndarray, before: float, after: float, rng: np.random.Generator, level_db: float = -60.0):
    """``x`` with ``before`` and ``after`` seconds of a quiet room (pink noise ``level_db`` below full scale)
    around it, int16: a synthetic voice's line as a recording has it (speech engines start and stop on the
    first and last sound).

    Examples
    --------
    >>> y = padded(np.full(1600, 1000, np.int16), 0.5, 0.25, np.random.default_rng(0))
    >>> len(y), int(np.abs(y[:8000]).max()) < 200, int(y[8000])
    (13600, True, 1000)
    """
    n0, n1 = int(round(before * RATE)), int(round(after * RATE))
    room = noise(np.zeros(n0 + n1) + 1.0, rng, 0.0, colour="pink") - 1.0     # unit-power pink noise
    room *= 32768 * 10 ** (level_db / 20) / max(np.sqrt(np.mean(room ** 2)), 1e-12)
    return to_int16(np.concatenate([room[:n0], np.asarray(x, np.float64), room[n0:]]))


def to_int16(x: np.ndarray) -> np.ndarray:
    """Float samples on int16's scale as int16, clipped."""
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)


def perturbed(x: np.ndarray, rng: np.random.Generator, beds: list | None = None) -> tuple[np.ndarray, Fraction]:
    """``(int16 copy, speed factor)``: ``x`` at a speed drawn from :data:`SPEEDS` (or unchanged, one time in
    four), then one or two of a band (telephone, or a microphone's 80-150 Hz to 5-7.6 kHz with a tilt of
    -3..3 dB per octave), reverberation, noise (white or pink at 15-35 dB SNR, or babble from ``beds`` at 10-25
    dB), and a gain of -12..+6 dB.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> y, f = perturbed(np.random.default_rng(1).normal(0, 1000, 16000), rng)
    >>> y.dtype.name, len(y) == int(np.ceil(16000 / f))
    ('int16', True)
    """
    x = np.asarray(x, np.float64)
    factor = Fraction(1) if rng.random() < 0.25 else SPEEDS[int(rng.integers(len(SPEEDS)))]
    if factor != 1:
        x = speed(x, factor)
    effects = rng.permutation(["band", "reverb", "noise"])[: int(rng.integers(1, 3))]
    for e in effects:
        if e == "band":
            if rng.random() < 0.3:
                x = band(x, 300.0, 3400.0)
            else:
                x = band(x, float(rng.uniform(80, 150)), float(rng.uniform(5000, 7600)), float(rng.uniform(-3, 3)))
        elif e == "reverb":
            x = reverb(x, rng)
        elif beds and rng.random() < 0.4:
            x = noise(x, rng, float(rng.uniform(10, 25)), bed=beds[int(rng.integers(len(beds)))])
        else:
            x = noise(x, rng, float(rng.uniform(15, 35)), colour="pink" if rng.random() < 0.5 else "white")
    x = x * 10 ** (float(rng.uniform(-12, 6)) / 20)
    return to_int16(x), factor
