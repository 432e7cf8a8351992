"""Forced alignment of speech to a known word sequence with pocketsphinx.

Why pocketsphinx: its PyPI wheel ships an English acoustic model, so phone-level alignment works offline with
no model download; it aligns a 3 s clip in about 0.1 s on one core.

The caller gives each word's pronunciation (vsynth's own: CMUdict with stress, letter names for spelled
letters); each word is added to a fresh decoder's dictionary under a unique name, so the phones that come
back are exactly the given ones, with times. A fresh decoder per utterance: reusing one across utterances
has crashed in this setting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.audio import RATE
from common.errors import VsynthError

FRAME_S = 0.01  # pocketsphinx frames


class AlignmentError(VsynthError):
    """Speech that could not be aligned to its words.

    Parameters
    ----------
    message : str
        What went wrong, naming the recording.

    Examples
    --------
    >>> import numpy as np
    >>> try:
    ...     force_align(np.zeros(800, np.int16), [("bin", ["b", "ih", "n"])], where="clip1")
    ... except AlignmentError as exc:
    ...     print(exc)
    clip1: audio is 0.05 s long; too short to align
    """


@dataclass(frozen=True)
class AlignedPhone:
    """One aligned phone.

    Attributes
    ----------
    phone : str
        Lower-case ARPAbet, without stress.
    start, end : float
        Seconds from the start of the recording.

    Examples
    --------
    >>> AlignedPhone("b", 0.1, 0.16)
    AlignedPhone(phone='b', start=0.1, end=0.16)
    """

    phone: str
    start: float
    end: float


@dataclass(frozen=True)
class AlignedWordPhones:
    """One aligned word and its phones.

    Attributes
    ----------
    word : str
        The word as given to :func:`force_align`.
    start, end : float
        Seconds from the start of the recording.
    phones : tuple of AlignedPhone
        Its phones, in order.

    Examples
    --------
    >>> w = AlignedWordPhones("bin", 0.1, 0.3, (AlignedPhone("b", 0.1, 0.16), AlignedPhone("ih", 0.16, 0.3)))
    >>> [p.phone for p in w.phones], w.end
    (['b', 'ih'], 0.3)
    """

    word: str
    start: float
    end: float
    phones: tuple[AlignedPhone, ...]


def force_align(samples: np.ndarray, words: list[tuple[str, list[str]]],
                where: str = "audio") -> list[AlignedWordPhones]:
    """Align 16 kHz mono int16 ``samples`` to ``words``.

    Parameters
    ----------
    samples : array ``(n_samples,)``, int16
        At least 0.1 s of audio at :data:`RATE`, not silent.
    words : list of (word, phones)
        Phones in vsynth's lower-case ARPAbet without stress; at least one word, each with phones.
    where : str
        What the error messages name.

    Returns
    -------
    list of AlignedWordPhones
        One per given word, in order, times in seconds (multiples of :data:`FRAME_S`).

    Raises
    ------
    AlignmentError
        For input that is not int16, too short or silent, a word without phones, or words that pocketsphinx
        cannot align to the audio (see :class:`AlignmentError` for an example).

    Examples
    --------
    espeak-ng's speech, roughly resampled to 16 kHz, aligned to its words; times vary a little with the
    synthesis, so the example checks the second word's start against espeak's own:

    >>> from common.speech.espeak import synthesise
    >>> s, rate, events = synthesise("hello world")
    >>> x = np.interp(np.arange(len(s) * RATE // rate) / RATE, np.arange(len(s)) / rate, s).astype(np.int16)
    >>> words = force_align(x, [("hello", ["hh", "ah", "l", "ow"]), ("world", ["w", "er", "l", "d"])], "hello")
    >>> [w.word for w in words], [p.phone for p in words[1].phones]
    (['hello', 'world'], ['w', 'er', 'l', 'd'])
    >>> bool(abs(words[1].start - next(t for kind, t, w in events if w == "world")) < 0.05)
    True
    >>> try:
    ...     force_align(x, [("cat", ["k", "ae", "t"])] * 30, where="hello")
    ... except AlignmentError as exc:
    ...     print(exc)
    hello: pocketsphinx could not align the words (...); does the transcript match the audio?
    """
    x = np.asarray(samples)
    if x.dtype != np.int16:
        raise AlignmentError(f"{where}: expected int16 samples at {RATE} Hz")
    if len(x) < RATE // 10:
        raise AlignmentError(f"{where}: audio is {len(x) / RATE:.2f} s long; too short to align")
    if np.abs(x.astype(np.int32)).max() < 30:
        raise AlignmentError(f"{where}: audio is silent (peak amplitude {np.abs(x).max()})")
    if not words:
        raise AlignmentError(f"{where}: no words to align")
    for word, phones in words:
        if not phones:
            raise AlignmentError(f"{where}: word {word!r} has no phones")
    from pocketsphinx import Decoder

    # no language model or dictionary: the words to align are added below (loading the defaults took 0.28 s,
    # most of the time of aligning a 3 s clip; the alignments are identical)
    dec = Decoder(samprate=RATE, bestpath=False, loglevel="FATAL", lm=None, dict=None)
    names = []
    for k, (word, phones) in enumerate(words):
        name = f"vsw{k}"
        dec.add_word(name, " ".join(p.upper() for p in phones), k == len(words) - 1)
        names.append(name)
    raw = x.tobytes()
    try:
        dec.set_align_text(" ".join(names))
        dec.start_utt()
        dec.process_raw(raw, full_utt=True)
        dec.end_utt()
        dec.set_alignment()
        dec.start_utt()
        dec.process_raw(raw, full_utt=True)
        dec.end_utt()
        alignment = dec.get_alignment()
    except (RuntimeError, ValueError) as exc:
        raise AlignmentError(f"{where}: pocketsphinx could not align the words ({exc}); does the transcript "
                             f"match the audio?") from None
    if alignment is None:
        raise AlignmentError(f"{where}: pocketsphinx found no alignment of {len(words)} words; the transcript "
                             f"may not match the audio")
    out = []
    k = 0
    for seg in alignment:
        if k == len(names) or seg.name != names[k]:
            continue  # <sil> and fillers
        phones = tuple(AlignedPhone(p.name.lower(), p.start * FRAME_S, (p.start + p.duration) * FRAME_S)
                       for p in seg)
        out.append(AlignedWordPhones(words[k][0], seg.start * FRAME_S, (seg.start + seg.duration) * FRAME_S,
                                     phones))
        k += 1
    if len(out) != len(words):
        raise AlignmentError(f"{where}: aligned {len(out)} of {len(words)} words; the transcript may not match "
                             f"the audio")
    for w, (_, phones) in zip(out, words):
        if [p.phone for p in w.phones] != list(phones):
            raise AlignmentError(f"{where}: aligner returned phones {[p.phone for p in w.phones]} for "
                                 f"{w.word!r}, expected {phones}")
    return out
