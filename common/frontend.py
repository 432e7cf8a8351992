"""The text front end: text -> words -> phonemes with stress -> syllables -> phrases -> timed Utterance.

>>> from common.frontend import FrontEnd
>>> utt = FrontEnd(fps=29.97)("Steve collects rare and novel coins.")
>>> [p.label for p in utt.phones][:4]
['sil', 's', 't', 'iy']

Stages: :func:`common.normalise.normalise` (numbers, abbreviations, punctuation -> phrase breaks),
:class:`common.lexicon.Lexicon` (CMUdict with stress, morphology, letter-to-sound rules),
:func:`common.syllables.syllabify` (maximal onset), :class:`common.durations.DurationModel` (Klatt's rules),
then boundaries snapped onto the frame grid (:func:`common.labels.to_frames`). Timing layout: silence
``lead_silence`` s before speech and ``trail_silence`` s after it, a short pause ``sp`` at each minor break,
silence ``sil`` at each sentence end inside the text.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .durations import DurationModel, PhoneContext
from .labels import Interval, Utterance, to_frames
from .lexicon import Lexicon, Pronunciation
from .normalise import MAJOR_BREAK, Word, normalise
from .phones import SHORT_PAUSE, SILENCE, is_vowel
from .syllables import syllabify


@dataclass(frozen=True)
class AnalysedWord:
    """A normalised word with its pronunciation and syllables (phone index ranges)."""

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
        Defaults to CMUdict with letter-to-sound rules.
    durations : callable, optional
        ``PhoneContext -> seconds``; defaults to :class:`~common.durations.DurationModel` (Klatt).
    lead_silence, trail_silence, minor_pause, major_pause : float
        Pause lengths in seconds.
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
        """Phrases of analysed words, each with its break (:data:`~common.normalise.MINOR_BREAK` or
        :data:`~common.normalise.MAJOR_BREAK`); no timing."""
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
        """Analyse and time ``text`` (see the module docstring)."""
        return self.time(self.analyse(text), id=id, text=text)

    def time(self, phrases, id: str = "utt", text: str = "") -> Utterance:
        """Give analysed phrases durations and put them on the frame grid."""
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
