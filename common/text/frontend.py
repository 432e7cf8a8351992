"""The text front end: text -> words -> phonemes with stress -> syllables -> phrases -> timed Utterance.

>>> from common.text.frontend import FrontEnd
>>> utt = FrontEnd(fps=29.97)("Steve collects rare and novel coins.")
>>> [p.label for p in utt.phones][:4]
['sil', 's', 't', 'iy']

Stages: :func:`common.text.normalise.normalise` (numbers, abbreviations, punctuation -> phrase breaks),
:class:`common.text.lexicon.Lexicon` (CMUdict with stress, morphology, letter-to-sound rules),
:func:`common.syllables.syllabify` (maximal onset), :class:`common.text.durations.DurationModel` (Klatt's rules),
then boundaries snapped onto the frame grid (:func:`common.labels.to_frames`). Timing layout: silence
``lead_silence`` s before speech and ``trail_silence`` s after it, a short pause ``sp`` at each minor break,
silence ``sil`` at each sentence end inside the text.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from common.labels import Interval, Utterance, to_frames
from common.phones import SHORT_PAUSE, SILENCE, is_vowel
from common.syllables import syllabify
from common.text.durations import DurationModel, PhoneContext
from common.text.lexicon import Lexicon, Pronunciation
from common.text.normalise import MAJOR_BREAK, Word, normalise


@dataclass(frozen=True)
class AnalysedWord:
    """A normalised word with its pronunciation and syllables (phone index ranges).

    Parameters
    ----------
    word : Word
    pronunciation : Pronunciation
    syllables : tuple of (int, int)
        Per syllable, the ``[start, end)`` range of its phones in ``pronunciation.phones``.

    Attributes
    ----------
    phones : tuple of (str, int or None)
        ``pronunciation.phones``: ``(phone, stress)`` pairs.

    Examples
    --------
    >>> from common.text.normalise import Word
    >>> from common.text.lexicon import Pronunciation
    >>> w = AnalysedWord(Word("hello"), Pronunciation((("hh", None), ("ah", 0), ("l", None), ("ow", 1)), "user"),
    ...                  ((0, 2), (2, 4)))
    >>> [p for p, _ in w.phones[slice(*w.syllables[1])]]
    ['l', 'ow']
    """

    word: Word
    pronunciation: Pronunciation
    syllables: tuple[tuple[int, int], ...]

    @property
    def phones(self):
        return self.pronunciation.phones


class FrontEnd:
    """Text -> :class:`~common.labels.Utterance`.

    Parameters
    ----------
    fps : float
        Frame rate of the output grid.
    lexicon : Lexicon, optional
        Defaults to CMUdict with letter-to-sound rules (one :class:`~common.text.lexicon.Lexicon` shared by the
        front ends of a process).
    durations : callable, optional
        ``PhoneContext -> seconds``; defaults to :class:`~common.text.durations.DurationModel` (Klatt).
    lead_silence, trail_silence, minor_pause, major_pause : float
        Pause lengths in seconds: the ``sil`` before the first phrase and after the last, the ``sp`` at a
        minor break and the ``sil`` at a sentence end inside the text.

    Attributes
    ----------
    fps, lexicon, durations, lead_silence, trail_silence, minor_pause, major_pause
        The parameters, stored as given.

    Examples
    --------
    >>> fe = FrontEnd(fps=100, durations=lambda ctx: 0.1)              # every phone 100 ms
    >>> utt = fe("A cat.", id="u1")
    >>> [(p.label, p.start, p.end) for p in utt.phones]
    [('sil', 0, 25), ('ah', 25, 35), ('k', 35, 45), ('ae', 45, 55), ('t', 55, 65), ('sil', 65, 90)]
    >>> [(w.label, w.start, w.end) for w in utt.words], utt.text
    ([('a', 25, 35), ('cat', 35, 65)], 'A cat.')
    >>> phrases = fe.analyse("Hello, world.")
    >>> [([w.word.text for w in words], brk) for words, brk in phrases]
    [(['hello'], 1), (['world'], 2)]
    >>> phrases[0][0][0].syllables, [p.label for p in fe.time(phrases).phones]
    (((0, 2), (2, 4)), ['sil', 'hh', 'ah', 'l', 'ow', 'sp', 'w', 'er', 'l', 'd', 'sil'])
    """

    def __init__(self, fps: float = 29.97, lexicon: Lexicon | None = None, durations=None,
                 lead_silence: float = 0.25, trail_silence: float = 0.25, minor_pause: float = 0.15,
                 major_pause: float = 0.35):
        self.fps = fps
        self.lexicon = lexicon
        self.durations = durations
        self.lead_silence = lead_silence
        self.trail_silence = trail_silence
        self.minor_pause = minor_pause
        self.major_pause = major_pause

    def analyse(self, text: str) -> list[tuple[list[AnalysedWord], int]]:
        """Phrases of analysed words, each with its break (:data:`~common.text.normalise.MINOR_BREAK` or
        :data:`~common.text.normalise.MAJOR_BREAK`); no timing.

        Parameters
        ----------
        text : str

        Returns
        -------
        list of (list of AnalysedWord, int)

        Raises
        ------
        FrontendError
            From :func:`~common.text.normalise.normalise` (no speakable word) or the lexicon (an unknown word when its
            letter-to-sound rules are off).
        """
        lexicon = self.lexicon if self.lexicon is not None else _default_lexicon()
        out = []
        for phrase in normalise(text):
            words = []
            for w in phrase.words:
                pron = lexicon.lookup(w)
                sylls = syllabify([p for p, _ in pron.phones])
                words.append(AnalysedWord(w, pron, tuple(sylls)))
            out.append((words, phrase.break_after))
        return out

    def __call__(self, text: str, id: str = "utt") -> Utterance:
        """Analyse and time ``text`` (see the module docstring).

        Parameters
        ----------
        text : str
        id : str
            The utterance's id.

        Returns
        -------
        Utterance
            With ``text`` as its transcript.
        """
        return self.time(self.analyse(text), id=id, text=text)

    def time(self, phrases, id: str = "utt", text: str = "") -> Utterance:
        """Give analysed phrases durations and put them on the frame grid.

        Parameters
        ----------
        phrases : list of (list of AnalysedWord, int)
            As :meth:`analyse` returns them.
        id : str
        text : str
            The transcript to store.

        Returns
        -------
        Utterance
            Phones from ``durations`` (or Klatt's), with the pauses of the class docstring, snapped to frames at
            ``fps``; its words span their phones.
        """
        model = self.durations if self.durations is not None else DurationModel()
        labels: list[tuple[str, int | None]] = [(SILENCE, None)]
        secs: list[float] = [self.lead_silence]
        word_span: list[tuple[int, int, str]] = []  # phone index range and text per word
        for pi, (words, brk) in enumerate(phrases):
            flat = [p for w in words for p, _ in w.phones]
            k = 0
            for wi, w in enumerate(words):
                w0 = len(labels)
                for si, (a, b) in enumerate(w.syllables):
                    stress = max((s for _, s in w.phones[a:b] if s is not None), default=0)
                    nucleus = next((i for i in range(a, b) if is_vowel(w.phones[i][0])), b)
                    for i in range(a, b):
                        ph, st = w.phones[i]
                        ctx = PhoneContext(
                            phone=ph, stress=st if st is not None else stress, syllable_index=si,
                            n_syllables=len(w.syllables),
                            phrase_final=(wi == len(words) - 1 and si == len(w.syllables) - 1),
                            after_nucleus=i > nucleus, word_initial=i == 0,
                            prev=flat[k - 1] if k > 0 else None,
                            next=flat[k + 1] if k + 1 < len(flat) else None,
                            next_in_word=w.phones[i + 1][0] if i + 1 < len(w.phones) else None)
                        labels.append((ph, st))
                        secs.append(model(ctx))
                        k += 1
                word_span.append((w0, len(labels), w.word.text))
            last = pi == len(phrases) - 1
            if last:
                labels.append((SILENCE, None))
                secs.append(self.trail_silence)
            elif brk == MAJOR_BREAK:
                labels.append((SILENCE, None))
                secs.append(self.major_pause)
            else:
                labels.append((SHORT_PAUSE, None))
                secs.append(self.minor_pause)
        bounds = to_frames(np.concatenate([[0.0], np.cumsum(secs)]), self.fps, what=f"utterance {id}")
        phones = [Interval(lab, int(bounds[i]), int(bounds[i + 1]), st) for i, (lab, st) in enumerate(labels)]
        words_iv = [Interval(t, int(bounds[a]), int(bounds[b])) for a, b, t in word_span]
        return Utterance.from_alignment(id, self.fps, words_iv, phones, text=text)


@lru_cache(maxsize=1)
def _default_lexicon() -> Lexicon:
    """The lexicon front ends share when given none (CMUdict with the shipped letter-to-sound model): read
    once per process, never changed."""
    return Lexicon()
