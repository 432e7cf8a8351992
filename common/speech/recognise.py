"""Phone timing of speech without a transcript: pocketsphinx's phone recogniser.

Why phone recognition, not word decoding: the pocketsphinx wheel ships both a phonetic language model
(``en-us-phone.lm.bin``) and a general English word model. Word decoding of a 3 s GRID clip took 3.4 s on
one core (loading the word model dominates) and gave "been us to know" for "bin blue at f two now"; the
phone recogniser takes 0.16 s and what the mouth needs is phone classes and timing (a bilabial is closed
whatever the word), not words. So :func:`recognise_phones` runs pocketsphinx's ``allphone`` search and
:func:`utterance_from_phones` turns the phones into a timed :class:`~common.labels.Utterance`: each run of
phones between silences becomes one (unnamed) word, syllabified as usual; vowels get stress 1 (the
recogniser reports none).
"""

from __future__ import annotations

import os

import numpy as np

from common.errors import VsynthError
from common.audio import RATE
from common.speech.align import FRAME_S

_NOISE = {"SIL", "+NSN+", "+SPN+", "+BREATH+", "+COUGH+", "+NOISE+", "+SMACK+", "+UH+", "+UM+"}


class RecognitionError(VsynthError):
    """Speech in which no phone could be recognised.

    Parameters
    ----------
    message : str
        What went wrong, naming the recording.

    Examples
    --------
    >>> import numpy as np
    >>> try:
    ...     recognise_phones(np.zeros(800, np.int16), where="clip1")
    ... except RecognitionError as exc:
    ...     print(exc)
    clip1: 0.05 s of audio is too short to recognise speech in
    """


class NoSpeechRecognised(RecognitionError):
    """A recording in which nothing was recognised as speech (silence, noise).

    Its message as :class:`RecognitionError`'s.

    Examples
    --------
    >>> import numpy as np
    >>> try:
    ...     recognise_phones(np.zeros(16000, np.int16), where="clip1")
    ... except NoSpeechRecognised as exc:
    ...     print(exc)
    clip1: no speech was recognised: the audio is silent
    """


def _model_dir() -> str:
    import pocketsphinx

    return pocketsphinx.get_model_path("en-us")


def recognise_phones(samples: np.ndarray, where: str = "audio") -> list[tuple[str, float, float]]:
    """``(phone, start s, end s)`` of 16 kHz mono int16 ``samples``: vsynth's lower-case ARPAbet, ``sil`` for
    silence and noise; the segments cover the recording.

    Parameters
    ----------
    samples : array ``(n_samples,)``, int16
        At least 0.1 s of audio at 16 kHz.
    where : str
        What the error messages name.

    Returns
    -------
    list of (str, float, float)
        Contiguous segments from 0 to the recording's duration; neighbouring silences joined.

    Raises
    ------
    RecognitionError
        For input that is not int16 or is too short; :class:`NoSpeechRecognised` where it is silent or no
        phone is recognised.

    Examples
    --------
    espeak-ng's "hello world", roughly resampled to 16 kHz; which phones are heard varies with the synthesis,
    so the example prints what does not:

    >>> from common.speech.espeak import synthesise
    >>> s, rate, _ = synthesise("hello world")
    >>> x = np.interp(np.arange(len(s) * RATE // rate) / RATE, np.arange(len(s)) / rate, s).astype(np.int16)
    >>> segments = recognise_phones(x, where="hello")
    >>> segments[0][1], segments[-1][2] == len(x) / RATE, all(a[2] == b[1] for a, b in zip(segments, segments[1:]))
    (0.0, True, True)
    >>> sum(p != "sil" for p, _, _ in segments) >= 3
    True
    """
    from pocketsphinx import Decoder

    from common.phones import PHONE_INDEX

    x = np.asarray(samples)
    if x.dtype != np.int16:
        raise RecognitionError(f"{where}: expected int16 samples at {RATE} Hz")
    if len(x) < RATE // 10:
        raise RecognitionError(f"{where}: {len(x) / RATE:.2f} s of audio is too short to recognise speech in")
    if int(np.abs(x.astype(np.int32)).max()) < 300:
        raise NoSpeechRecognised(f"{where}: no speech was recognised: the audio is silent")
    model = _model_dir()
    dec = Decoder(hmm=os.path.join(model, "en-us"), allphone=os.path.join(model, "en-us-phone.lm.bin"),
                  samprate=RATE, lw=2.0, beam=1e-20, pbeam=1e-20, loglevel="FATAL",
                  dict=None)        # the phone search needs no word dictionary (loading it took 0.1 s a clip)
    dec.start_utt()
    dec.process_raw(x.tobytes(), full_utt=True)
    dec.end_utt()
    out = []
    for seg in dec.seg():
        name = seg.word.lower() if seg.word not in _NOISE else "sil"
        if name not in PHONE_INDEX:
            name = "sil"
        a, b = seg.start_frame * FRAME_S, (seg.end_frame + 1) * FRAME_S
        if out and out[-1][0] == "sil" == name:
            out[-1] = ("sil", out[-1][1], b)
        else:
            out.append((name, a, b))
    if not any(p != "sil" for p, _, _ in out):
        raise NoSpeechRecognised(f"{where}: no speech was recognised (silence, noise, or not speech)")
    duration = len(x) / RATE
    out[0] = (out[0][0], 0.0, out[0][2])
    if out[-1][2] < duration:
        out[-1] = (out[-1][0], out[-1][1], duration)
    return out


def utterance_from_phones(segments, fps: float, id: str = "audio", text: str = ""):
    """A timed utterance from recognised phones (see the module docstring).

    Parameters
    ----------
    segments : list of (phone, start s, end s)
        As from :func:`recognise_phones`: contiguous, ``sil`` for silence. Where there are more segments than
        frames, the shortest are merged into a neighbour until each can get a frame.
    fps : float
        The utterance's frame rate; it has ``ceil(end of the last segment * fps)`` frames.
    id : str
        The utterance's id (also what the error messages name).
    text : str
        Its text, if known.

    Returns
    -------
    Utterance
        Each run of phones between silences one word (``w0``, ``w1``, ...), vowels with stress 1.

    Examples
    --------
    >>> segments = [("sil", 0.0, 0.1), ("b", 0.1, 0.2), ("iy", 0.2, 0.4), ("sil", 0.4, 0.5)]
    >>> utt = utterance_from_phones(segments, fps=10, id="u1")
    >>> utt.n_frames, [(p.label, p.start, p.end, p.stress) for p in utt.phones], [w.label for w in utt.words]
    (5, [('sil', 0, 1, None), ('b', 1, 2, None), ('iy', 2, 4, 1), ('sil', 4, 5, None)], ['w0'])
    """
    from common.labels import utterance_from_times
    from common.phones import is_vowel

    n_frames = int(np.ceil(segments[-1][2] * fps))
    segments = _fit_frames(list(segments), n_frames)
    phones, words, run = [], [], []
    for k, (p, a, b) in enumerate(segments):
        if p == "sil":
            phones.append((a, b, "sil", None))
        else:
            phones.append((a, b, p + ("1" if is_vowel(p) else ""), None))
        if p != "sil":
            run.append((a, b))
        if run and (p == "sil" or k == len(segments) - 1):
            words.append((run[0][0], run[-1][1], f"w{len(words)}", None))
            run = []
    return utterance_from_times(id, fps, phones, words, id, text=text, n_frames=n_frames, balanced=True)


def _fit_frames(segments: list, n_frames: int) -> list:
    """At most ``n_frames`` segments, so that each can get a frame: while there are more (very fast or noisy
    speech, recognised as a run of 10-30 ms phones), the shortest is merged into its shorter neighbour, and
    the merged segment keeps the label of the longer of the two."""
    segments = [tuple(x) for x in segments]
    while len(segments) > max(n_frames, 1):
        lengths = [b - a for _, a, b in segments]
        k = int(np.argmin(lengths))
        if k == 0:
            j = 1
        elif k == len(segments) - 1:
            j = k - 1
        else:
            j = k - 1 if lengths[k - 1] <= lengths[k + 1] else k + 1
        lo, hi = min(k, j), max(k, j)
        label = segments[j][0] if lengths[j] >= lengths[k] else segments[k][0]
        segments[lo:hi + 1] = [(label, segments[lo][1], segments[hi][2])]
    return segments
