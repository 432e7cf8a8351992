"""How speech is timed for a system, one entry for ``vsynth say``, ``vsynth lipsync`` and ``rhubarb``.

A recording (:func:`time_speech`, :func:`time_sound`, :func:`time_with_hint`): forced alignment to its
transcript where there is one (:mod:`common.speech.timing`), else phone recognition
(:mod:`common.speech.recognise`); a system on the sound alone needs the phones only for the pauses, so
without a transcript they come from the sound's energy (:func:`common.lipsync.pauses.pauses_from_energy`, no
recognition). A transcript is a hint, as Rhubarb treats its dialog: one that does not fit the recording is
said, and the sound times it instead. Text without a recording (:func:`time_text`): espeak-ng's speech with
its own phone events where espeak-ng is installed, else the front end's duration model (a silent video).

Each returns a :class:`Timed`: the utterance (on the system's frame grid), how it was timed, its phones per
frame (read from the utterance once, for the pauses and the /l/ runs the mouth shapes need), and the phone
segments in seconds where the timing gives them (the aligner's and recogniser's 10 ms, the energy's pauses),
which the mouth cues are decided at (:meth:`Timed.labels_at`, Rhubarb's 10 ms grid).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.audio import RATE
from common.errors import NoSpeech, VsynthError
from common.lipsync.pauses import pause_segments
from common.lipsync.shapes import REST_PAUSE, long_pauses
from common.phones import split_stress
from common.speech import espeak
from common.speech.align import AlignmentError
from common.speech.recognise import NoSpeechRecognised, recognise_phones, utterance_from_phones
from common.speech.timing import align_transcript, utterance_from_alignment
from common.text.frontend import FrontEnd

MAX_CHARS_PER_SECOND, MAX_CHARS_SLACK = 60, 200
"""A transcript longer than this many characters per second of its recording (and the slack) is refused
before it is aligned: fast speech is about 20 characters a second; a longer one cannot fit, and its alignment
would take minutes and a gigabyte (issue #43: 1 MB of dialog for 3 s ran past 12 minutes)."""


class TranscriptMismatch(VsynthError):
    """A transcript that does not fit its recording (it does not align, or holds nothing to speak)."""


@dataclass
class Timed:
    """A timed utterance and how it was timed.

    Attributes
    ----------
    utterance : common.labels.Utterance
    how : str, what timed it (said in the outputs' notes)
    segments : list of ``(label, start s, end s)`` or None, the timing's own phone segments
    heard : bool, whether the phones are speech's phones (False where only the pauses are known: the energy's)
    phones : list of str, each frame's phone label (``sil`` and ``sp`` in pauses)
    """

    utterance: object
    how: str
    segments: list | None = None
    heard: bool = True
    phones: list = field(init=False)

    def __post_init__(self):
        utt = self.utterance
        self.phones = [utt.phones[i].label for i in utt.phone_at_frame]

    def labels_at(self, rate: float, n: int) -> list[str]:
        """The phone of each of ``n`` frames at ``rate`` (frame k from ``k / rate``), by the phone segment
        holding the frame's middle: the timing's own segments where it gave them, else the utterance's phones
        (on its frame grid)."""
        utt = self.utterance
        segs = self.segments or [(p.label, p.start / utt.fps, p.end / utt.fps) for p in utt.phones]
        ends = np.array([b for _, _, b in segs])
        at = np.minimum(np.searchsorted(ends, (np.arange(n) + 0.5) / rate, side="right"), len(segs) - 1)
        return [split_stress(segs[k][0])[0] for k in at]

    def long_pauses(self, min_pause: float = REST_PAUSE) -> np.ndarray:
        """Per frame, whether it is in a pause of at least ``min_pause`` seconds
        (:func:`common.lipsync.shapes.long_pauses`)."""
        return long_pauses(self.phones, self.utterance.fps, min_pause)


def _naming(exc: VsynthError, where: str) -> VsynthError:
    """``exc`` as an error that names the file ``where`` (once)."""
    return VsynthError(str(exc) if where in str(exc) else f"{where}: {exc}")


def time_speech(samples, fps: float, text: str | None, where: str, id: str = "audio") -> Timed:
    """A recording timed by forced alignment to ``text`` if given (:class:`TranscriptMismatch` if it does not
    fit), else by phone recognition (:class:`common.errors.NoSpeech` if none is recognised). ``where`` names
    the recording in errors and notes; ``id`` is its utterance's id (the caller's: a file's stem, a corpus
    id)."""
    uid = id
    if text:
        seconds = len(samples) / RATE
        if len(text) > MAX_CHARS_PER_SECOND * seconds + MAX_CHARS_SLACK:
            raise TranscriptMismatch(f"{where}: the transcript has {len(text)} characters for {seconds:.1f} s of "
                                     f"sound, more than {MAX_CHARS_PER_SECOND} a second (no one speaks that fast): "
                                     f"it is not this recording's")
        try:
            phones, words = align_transcript(samples, text, id=uid)
            utt = utterance_from_alignment(phones, words, len(samples) / RATE, fps, uid, text)
        except AlignmentError as exc:
            raise TranscriptMismatch(f"{where}: the transcript does not match the recording ({exc})") from None
        except VsynthError as exc:                       # e.g. a transcript with nothing speakable
            raise TranscriptMismatch(_naming(exc, where)) from None
        return Timed(utt, "forced alignment", _contiguous([(lab, a, b) for a, b, lab, _ in phones]))
    try:
        segments = recognise_phones(samples, where)
        utt = utterance_from_phones(segments, fps, id=uid)
    except NoSpeechRecognised as exc:
        raise NoSpeech(_naming(exc, where)) from None
    except VsynthError as exc:
        raise _naming(exc, where) from None
    return Timed(utt, "phone recognition (no transcript)", _contiguous(segments))


def _contiguous(segments) -> list:
    """Phone segments ``(label, start, end)`` with any gap between them (and before the first) as ``sil``."""
    out, t = [], 0.0
    for lab, a, b in segments:
        if a > t + 1e-6:
            out.append(("sil", t, a))
        out.append((lab, a, b))
        t = b
    return out


def time_sound(samples, system, text: str | None, where: str, id: str = "audio") -> Timed:
    """A recording timed for ``system`` (a :class:`~reports.lipsync.system.LipSyncSystem`), carrying the sound
    where the system reads it: from its energy for a system on the sound alone without a transcript, else
    :func:`time_speech`."""
    if system.needs_audio and not text and not system.needs_phones:
        segments = pause_segments(samples, where)
        utt = utterance_from_phones(segments, system.fps, id=id)
        return Timed(utt.with_audio(samples), "the sound itself (pauses from its energy)", segments, heard=False)
    timed = time_speech(samples, system.fps, text, where, id=id)
    if system.needs_audio:
        timed.utterance = timed.utterance.with_audio(samples)
    return timed


def time_with_hint(samples, systems, text: str | None, where: str, note, given=None, what: str = "transcript",
                   id: str = "audio"):
    """``(system, Timed)`` of a recording, its transcript ``text`` (or None) a hint, as Rhubarb treats its
    dialog: the system for it (``given``, else :meth:`LipSyncSystems.for_transcript
    <reports.lipsync.defaults.LipSyncSystems.for_transcript>` of ``systems``) times it with the transcript;
    one that does not fit is said to ``note`` (naming it ``what``) and the system without a transcript times
    the recording from its sound (or recognition, for a system on phones). :class:`common.errors.NoSpeech`
    is the caller's."""
    system = given or systems.for_transcript(bool(text))
    try:
        return system, time_sound(samples, system, text, where, id=id)
    except TranscriptMismatch as exc:
        system = given or systems.sound
        instead = "its phones are recognised instead" if system.needs_phones else "the sound alone times it"
        note(f"the {what} does not fit the recording ({str(exc).split(': ', 1)[-1][:160]}); {instead}")
        return system, time_sound(samples, system, None, where, id=id)


def time_text(text: str, fps: float, speak: bool = True, id: str = "say"):
    """``(Timed, audio or None)`` of text to say: espeak-ng's speech and its own phone events where espeak-ng
    is installed and ``speak``, ``audio`` then ``(16 kHz int16 samples, 16000)``; else the front end's
    duration model, no audio."""
    if speak and espeak.available():
        utt, samples = espeak.utterance(text, fps)
        return Timed(utt, "espeak-ng's own phoneme events"), (samples, RATE)
    return Timed(FrontEnd(fps=fps)(text, id=id), "the duration model (silent video)"), None
