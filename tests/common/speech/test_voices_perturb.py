"""The synthetic voices and the perturbations the sound model's training recipes use
(:mod:`common.speech.voices`, :mod:`common.speech.perturb`)."""

from fractions import Fraction

import numpy as np
import pytest

from common.audio import RATE
from common.speech import perturb
from common.speech.voices import VoiceError, available, parse, synthesise


def _tone(hz, seconds=1.0, amp=3000.0):
    return amp * np.sin(2 * np.pi * hz * np.arange(int(seconds * RATE)) / RATE)


def _peak_hz(x):
    return float(np.argmax(np.abs(np.fft.rfft(x))) * RATE / len(x))


@pytest.mark.parametrize("bad", ["slt", "nope:slt", "flite:", "festival:x;(quit)", "espeak:a b"])
def test_a_bad_voice_name_is_refused_with_the_form(bad):
    with pytest.raises(VoiceError, match="ENGINE:VOICE"):
        parse(bad)


def test_a_missing_engine_or_voice_is_named():
    if available("flite:slt"):
        with pytest.raises(VoiceError, match="flite has no voice 'nosuch'"):
            synthesise("flite:nosuch", "hello")
    else:
        with pytest.raises(VoiceError, match="flite is not installed"):
            synthesise("flite:slt", "hello")


@pytest.mark.skipif(not available("espeak:en-us"), reason="espeak-ng is not installed")
def test_espeak_speaks_with_its_phones():
    samples, phones = synthesise("espeak:en-us+f3", "a bee")
    assert samples.dtype == np.int16 and len(samples) > 0.3 * RATE and np.abs(samples).max() > 1000
    labels = [p[0] for p in phones]
    assert "b" in labels and all(a <= b for _, a, b in phones)


def test_speed_moves_pitch_and_length_together():
    y = perturb.speed(_tone(200.0), Fraction(11, 10))
    assert len(y) == int(np.ceil(RATE / 1.1)) and _peak_hz(y) == pytest.approx(220.0, abs=2.0)


@pytest.mark.parametrize("colour", ["white", "pink"])
def test_noise_lands_at_the_asked_snr(colour):
    x = _tone(300.0, 2.0)
    y = perturb.noise(x, np.random.default_rng(0), 20.0, colour=colour)
    snr = 10 * np.log10(np.mean(x ** 2) / np.mean((y - x) ** 2))
    assert snr == pytest.approx(20.0, abs=0.01)


def test_babble_is_a_bed_looped_under_the_speech():
    x, bed = _tone(300.0, 2.0), _tone(1000.0, 0.3)
    y = perturb.noise(x, np.random.default_rng(0), 10.0, bed=bed)
    spectrum = np.abs(np.fft.rfft(y - x))
    assert np.argmax(spectrum) * RATE / len(x) == pytest.approx(1000.0, abs=1.0)


def test_a_telephone_band_takes_the_low_end_out():
    x = _tone(100.0) + _tone(1000.0)
    y = perturb.band(x, 300.0, 3400.0)
    s = np.abs(np.fft.rfft(y))
    assert s[100] < 0.05 * s[1000] and len(y) == len(x)


def test_reverb_keeps_the_length_and_the_energy_and_smears_an_onset():
    x = np.zeros(RATE)
    x[8000:8400] = _tone(500.0, 0.025)
    y = perturb.reverb(x, np.random.default_rng(0), rt60=0.4, wet=0.5)
    assert len(y) == len(x) and np.sum(y ** 2) == pytest.approx(np.sum(x ** 2))
    assert np.sum(y[9000:12000] ** 2) > 0.05 * np.sum(y ** 2)        # the tail after the burst


def test_perturbed_copies_are_drawn_from_the_seed():
    x = np.random.default_rng(1).normal(0, 2000, RATE)
    a, fa = perturb.perturbed(x, np.random.default_rng(5))
    b, fb = perturb.perturbed(x, np.random.default_rng(5))
    c, _ = perturb.perturbed(x, np.random.default_rng(6))
    assert fa == fb and np.array_equal(a, b) and not (len(a) == len(c) and np.array_equal(a, c))
    assert fa in perturb.SPEEDS + (Fraction(1),) and len(a) == int(np.ceil(RATE / fa))
