"""Segment durations for text-only input: Klatt's (1979) rule model.

Each phone has an inherent and a minimum duration (ms, :data:`KLATT_TABLE`, the values of Klatt's table as
used in MITalk, mapped to ARPAbet; unstressed ``ah`` takes the schwa values). Rules multiply a percentage
``PRCNT`` (starting at 100) and the duration is ``DUR = (INHDUR - MINDUR) * PRCNT / 100 + MINDUR``:

========================================  ======================================================
rule                                       effect
========================================  ======================================================
2 clause-final lengthening                 vowel and following consonants of a phrase-final syllable: 140
3 non-phrase-final shortening              vowels not in a phrase-final syllable: 60
4 non-word-final shortening                vowels not in a word-final syllable: 85
5 polysyllabic shortening                  vowels in a word of several syllables: 80
6 non-initial consonant shortening         consonants not word-initial: 85
7 unstressed shortening                    unstressed: MINDUR halved; vowels 70 (50 word-medially),
                                           prevocalic liquids and glides 10, other consonants 70
9 postvocalic context                      vowel before a voiceless stop 70, a voiced fricative 160,
                                           a voiced stop 120, a nasal 85, word-finally 120; halfway
                                           towards 100 outside phrase-final syllables
10 clusters                                vowel after a vowel 70, before a vowel 120; consonant
                                           between consonants 50, next to one consonant 70
11 aspiration                              stressed vowel or sonorant after a voiceless stop: +25 ms
========================================  ======================================================

Rule 1 (pause insertion) is the front end's: a minor phrase break gets a pause of ``minor_pause`` s, a
sentence end ``major_pause`` s. Rule 8 (emphasis) needs markup that plain text does not carry and is not
applied. A speaking ``rate`` (1 = Klatt's) divides every duration. The model only needs phone contexts,
so a learned duration model can replace it behind :class:`DurationModel`'s ``__call__``.
"""

from __future__ import annotations

from dataclasses import dataclass

from common.errors import VsynthError
from common.phones import QUESTIONS, is_vowel

KLATT_TABLE = {
    "aa": (240, 100), "ae": (230, 80), "ah": (140, 60), "ao": (240, 100), "aw": (260, 100),
    "ay": (250, 150), "eh": (150, 70), "er": (180, 80), "ey": (180, 100), "ih": (135, 40),
    "iy": (155, 55), "ow": (220, 80), "oy": (280, 150), "uh": (160, 60), "uw": (210, 70),
    "b": (85, 60), "ch": (70, 50), "d": (75, 50), "dh": (50, 30), "f": (100, 80), "g": (80, 60),
    "hh": (80, 20), "jh": (70, 50), "k": (80, 60), "l": (80, 40), "m": (70, 60), "n": (60, 50),
    "ng": (95, 60), "p": (90, 50), "r": (80, 30), "s": (105, 60), "sh": (105, 80), "t": (75, 50),
    "th": (90, 60), "v": (60, 40), "w": (80, 60), "y": (80, 40), "z": (75, 40), "zh": (70, 40),
}
"""phone -> (inherent, minimum) duration in ms."""
SCHWA = (120, 60)

_VOICELESS_STOPS = {"p", "t", "k"}
_VOICED_STOPS = {"b", "d", "g"}
_VOICED_FRIC = {"v", "dh", "z", "zh"}
_NASALS = QUESTIONS["Nasal"]
_LIQ_GLIDE = QUESTIONS["Approximant"]
_SONORANT = QUESTIONS["Sonorant"]


@dataclass(frozen=True)
class PhoneContext:
    """What the rules need to know about one phone of a word.

    Parameters
    ----------
    phone : str
        Lower case, no stress digit.
    stress : int or None
        The vowel's stress; for a consonant, its syllable's (rule 7 reads it).
    syllable_index, n_syllables : int
        The phone's syllable within its word, and the word's syllable count.
    phrase_final : bool
        The syllable is the last of its phrase.
    after_nucleus : bool
        The phone follows its syllable's vowel.
    word_initial : bool
    prev, next : str or None
        The neighbouring phones within the phrase (None at a pause).
    next_in_word : str or None
        The next phone of the same word.

    Examples
    --------
    >>> PhoneContext("ay", 1, 0, 1, True, False, False, "hh", None, None).phrase_final
    True
    """

    phone: str
    stress: int | None
    syllable_index: int      # of the syllable within its word
    n_syllables: int         # in the word
    phrase_final: bool       # the syllable is the last of its phrase
    after_nucleus: bool      # the phone follows its syllable's vowel
    word_initial: bool
    prev: str | None         # neighbouring phones within the phrase (None at a pause)
    next: str | None
    next_in_word: str | None


class DurationModel:
    """Klatt's rules (see the module docstring).

    Parameters
    ----------
    rate : float
        Speaking rate; 1.2 is 20% faster than Klatt's model (every duration divided by it).

    Examples
    --------
    >>> ctx = PhoneContext("ay", 1, 0, 1, True, False, False, "hh", None, None)   # "hi" at a phrase end
    >>> round(DurationModel()(ctx), 3), round(DurationModel(rate=2)(ctx), 3)
    (0.318, 0.159)
    """

    def __init__(self, rate: float = 1.0):
        self.rate = rate

    def __call__(self, ctx: PhoneContext) -> float:
        """Duration of one phone in seconds.

        Parameters
        ----------
        ctx : PhoneContext

        Returns
        -------
        float
            Seconds.

        Raises
        ------
        VsynthError
            If ``rate`` is not positive.
        """
        if not (self.rate > 0):
            raise VsynthError(f"speaking rate must be positive, got {self.rate}")
        p = ctx.phone
        vowel = is_vowel(p)
        inh, mn = SCHWA if (p == "ah" and not ctx.stress) else KLATT_TABLE[p]
        pct = 100.0
        stressed = bool(ctx.stress) if vowel else None
        if vowel:
            if ctx.phrase_final:
                pct *= 1.40
            else:
                pct *= 0.60
            if ctx.syllable_index != ctx.n_syllables - 1:
                pct *= 0.85
            if ctx.n_syllables > 1:
                pct *= 0.80
            if not stressed:
                mn /= 2
                medial = 0 < ctx.syllable_index < ctx.n_syllables - 1
                pct *= 0.50 if medial else 0.70
            post = self._postvocalic(ctx.next_in_word)
            if not ctx.phrase_final:
                post = 100 + (post - 100) / 2
            pct *= post / 100
            if ctx.prev is not None and is_vowel(ctx.prev):
                pct *= 0.70
            if ctx.next is not None and is_vowel(ctx.next):
                pct *= 1.20
        else:
            if ctx.phrase_final and ctx.after_nucleus:
                pct *= 1.40
            if not ctx.word_initial:
                pct *= 0.85
            # rule 7 applies to consonants of unstressed syllables; their stress is that of the syllable
            if ctx.stress == 0:
                mn /= 2
                pct *= 0.10 if (p in _LIQ_GLIDE and ctx.next is not None and is_vowel(ctx.next)) else 0.70
            prev_c = ctx.prev is not None and not is_vowel(ctx.prev)
            next_c = ctx.next is not None and not is_vowel(ctx.next)
            if prev_c and next_c:
                pct *= 0.50
            elif prev_c or next_c:
                pct *= 0.70
        dur = (inh - mn) * pct / 100 + mn
        if (vowel and stressed or (not vowel and p in _SONORANT and ctx.stress)) and \
                ctx.prev in _VOICELESS_STOPS:
            dur += 25
        return dur / 1000.0 / self.rate

    @staticmethod
    def _postvocalic(nxt: str | None) -> float:
        if nxt is None:
            return 120
        if nxt in _VOICELESS_STOPS:
            return 70
        if nxt in _VOICED_FRIC:
            return 160
        if nxt in _VOICED_STOPS:
            return 120
        if nxt in _NASALS:
            return 85
        return 100
