"""Synthetic voices from the text-to-speech engines installable here, named ``ENGINE:VOICE``: speech for
training a sound model on voices other than the corpus speaker's, and for measuring it on voices it never
heard.

- ``espeak:VOICE``: espeak-ng's library (:mod:`common.speech.espeak`; ``VOICE`` any of ``espeak-ng
  --voices``, variants as ``en-us+f3``), with its own phone timing;
- ``flite:VOICE``: the ``flite`` program (``kal``, ``kal16``, ``awb``, ``rms``, ``slt``), its ``-psdur`` phone
  ends as its timing;
- ``festival:VOICE``: Festival's ``text2wave`` with the voice's ``voice_VOICE`` function (e.g.
  ``festival:cmu_us_slt_arctic_hts``, Debian's ``festvox-us-slt-hts``); no phone timing (align it).

:func:`synthesise` returns 16 kHz mono int16 samples (what every reader of sound here takes) and the
engine's phones ``(label, start s, end s)`` where it gives them, in its own phone set (espeak's mapped to
ARPAbet, flite's CMU ARPAbet with ``pau``).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from common.errors import VsynthError

ENGINES = {"espeak": "espeak-ng", "flite": "flite", "festival": "text2wave"}
"""Engine -> the program (espeak: the library's package) that must be installed."""


class VoiceError(VsynthError):
    """A voice that cannot be used: a bad name, an engine not installed, or speech not made."""


def parse(voice: str) -> tuple[str, str]:
    """``(engine, voice name)`` of ``ENGINE:VOICE``, or :class:`VoiceError` naming what is wrong.

    Examples
    --------
    >>> parse("flite:slt"), parse("espeak:en-us+f3")
    (('flite', 'slt'), ('espeak', 'en-us+f3'))
    """
    engine, sep, name = str(voice).partition(":")
    if not sep or engine not in ENGINES or not name or any(c in name for c in " ;()\"'"):
        raise VoiceError(f"{voice!r}: a voice is ENGINE:VOICE with ENGINE one of {', '.join(ENGINES)} "
                         f"(e.g. espeak:en-us, flite:slt, festival:cmu_us_slt_arctic_hts)")
    return engine, name


def available(voice: str) -> bool:
    """Whether ``voice``'s engine is installed (the voice itself is checked when it speaks)."""
    engine, _ = parse(voice)
    if engine == "espeak":
        from common.speech import espeak

        return espeak.available()
    return shutil.which(ENGINES[engine]) is not None


def synthesise(voice: str, text: str) -> tuple:
    """``(16 kHz int16 samples, phones or None)`` of ``voice`` saying ``text`` (see the module docstring).

    Raises
    ------
    VoiceError
        If the engine is not installed, the voice is unknown to it, or it made no sound.
    """
    engine, name = parse(voice)
    if not available(voice):
        raise VoiceError(f"{voice}: {ENGINES[engine]} is not installed (e.g. apt-get install {ENGINES[engine]})")
    if engine == "espeak":
        from common.speech import espeak

        utt, samples = espeak.utterance(text, 100.0, voice=name)
        return samples, [(p.label, p.start / 100, p.end / 100) for p in utt.phones]
    if engine == "flite" and name not in _flite_voices():
        raise VoiceError(f"{voice}: flite has no voice {name!r} (it has {', '.join(_flite_voices())})")
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "speech.wav"
        if engine == "flite":
            cmd = ["flite", "-voice", name, "-t", text, "-o", str(wav), "-psdur"]
            done = subprocess.run(cmd, capture_output=True, text=True)
        else:
            cmd = ["text2wave", "-eval", f"(voice_{name})", "-o", str(wav)]
            done = subprocess.run(cmd, input=text, capture_output=True, text=True)
        if done.returncode != 0 or not wav.is_file() or wav.stat().st_size <= 44:
            why = (done.stderr or done.stdout).strip().splitlines()
            raise VoiceError(f"{voice}: no speech made for {text[:40]!r} ({why[-1] if why else 'no output'})")
        from common.audio import read_audio

        samples = read_audio(wav)
    if engine == "festival" and "not defined" in (done.stdout + done.stderr):
        raise VoiceError(f"{voice}: festival has no voice {name!r} (ls /usr/share/festival/voices/*/)")
    if engine == "flite":
        return samples, _flite_phones(done.stdout)
    return samples, None


def _flite_voices() -> list[str]:
    """The voices ``flite -lv`` lists (flite speaks with its default voice for a name it does not have)."""
    out = subprocess.run(["flite", "-lv"], capture_output=True, text=True).stdout
    return out.split(":", 1)[-1].split()


def _flite_phones(out: str) -> list[tuple[str, float, float]]:
    """flite's ``-psdur`` output (``label:end`` per phone) as ``(label, start, end)``.

    Examples
    --------
    >>> _flite_phones("pau:0.2 b:0.3 ih:0.4 pau:0.6")
    [('pau', 0.0, 0.2), ('b', 0.2, 0.3), ('ih', 0.3, 0.4), ('pau', 0.4, 0.6)]
    """
    phones, t = [], 0.0
    for item in out.split():
        lab, _, end = item.rpartition(":")
        try:
            end_s = float(end)
        except ValueError:
            continue
        phones.append((lab, t, end_s))
        t = end_s
    return phones
