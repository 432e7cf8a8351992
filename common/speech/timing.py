"""Phone timing of a recording whose transcript is known: the front end's words and pronunciations, timed by
forced alignment of the audio (:func:`common.speech.align.force_align`).

``utterance_from_audio(samples, text, fps)`` gives the timed :class:`~common.labels.Utterance` that any
estimator's ``predict`` takes, and says how it was timed. Without a transcript, :mod:`common.speech.recognise`
times the phones it recognises; synthesised speech is timed by its synthesiser (:mod:`common.speech.espeak`).
"""

from __future__ import annotations

import numpy as np


def utterance_from_audio(samples: np.ndarray, text: str, fps: float, id: str = "audio"):
    """``(utterance, how it was timed)`` for recorded speech and its transcript; a transcript the aligner
    cannot follow raises :class:`~common.speech.align.AlignmentError` (it does not match the recording).

    Parameters
    ----------
    samples : array ``(n_samples,)``, int16
        The recording, mono at 16 kHz (:data:`common.audio.RATE`).
    text : str
        Its transcript, read by the front end (:class:`~common.text.frontend.FrontEnd`).
    fps : float
        The utterance's frame rate; it has ``ceil(duration * fps)`` frames.
    id : str
        The utterance's id (also what the error messages name).

    Returns
    -------
    utterance : Utterance
        Words and phones (with the front end's stress) timed by :func:`common.speech.align.force_align`; a ``sil``
        closes any time after the last phone.
    how : str
        ``"forced alignment"``.

    Raises
    ------
    AlignmentError
        As :func:`common.speech.align.force_align`.

    Examples
    --------
    espeak-ng's speech stands in for a recording (roughly resampled to 16 kHz); the front end's lexicon takes
    about a second to load on first use:

    >>> from common.speech.espeak import synthesise
    >>> s, rate, _ = synthesise("hello world")
    >>> x = np.interp(np.arange(len(s) * 16000 // rate) / 16000, np.arange(len(s)) / rate, s).astype(np.int16)
    >>> utt, how = utterance_from_audio(x, "hello world", fps=25, id="hello")
    >>> how, [w.label for w in utt.words], [p.label for p in utt.phones if p.label != "sil"]
    ('forced alignment', ['hello', 'world'], ['hh', 'ah', 'l', 'ow', 'w', 'er', 'l', 'd'])
    >>> utt.n_frames == int(np.ceil(len(x) / 16000 * 25)), [p.stress for p in utt.phones if p.label == "ow"]
    (True, [1])
    """
    from common.audio import RATE

    phones, words = align_transcript(samples, text, id)
    return utterance_from_alignment(phones, words, len(samples) / RATE, fps, id, text), "forced alignment"


def align_transcript(samples: np.ndarray, text: str, id: str = "audio"):
    """The transcript's words and phones timed by forced alignment, in seconds: ``(phones, words)``, each a
    list of ``(start, end, label, None)`` (phone labels with the front end's stress digit, ``sil`` closing
    any time after the last phone; a gap between them is silence). :func:`utterance_from_audio` is these on
    a frame grid; lip-sync reads them at 10 ms as well."""
    from common.audio import RATE
    from common.speech.align import force_align
    from common.text.frontend import FrontEnd

    words = [w for phrase, _ in FrontEnd().analyse(text) for w in phrase]
    aligned = force_align(samples, [(w.word.text, [p for p, _ in w.phones]) for w in words], where=id)
    phones, word_iv = [], []
    for w, a in zip(words, aligned):
        for (ph, st), ap in zip(w.phones, a.phones):
            phones.append((ap.start, ap.end, ph + (str(st) if st is not None else ""), None))
        word_iv.append((a.start, a.end, w.word.text, None))
    duration = len(samples) / RATE
    if phones[-1][1] < duration - 1e-3:
        phones.append((phones[-1][1], duration, "sil", None))
    return phones, word_iv


def utterance_from_alignment(phones, words, duration: float, fps: float, id: str, text: str = ""):
    """The timed Utterance of aligned phones and words (:func:`align_transcript`) at ``fps``, ``ceil(duration
    * fps)`` frames long."""
    from common.labels import utterance_from_times

    n_frames = int(np.ceil(duration * fps))
    return utterance_from_times(id, fps, phones, words, id, text=text, n_frames=n_frames, balanced=True)
