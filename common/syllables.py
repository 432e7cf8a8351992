"""Syllabification by the maximal onset principle over the legal onsets of English.

Within a word, each vowel is a syllable nucleus. The consonants between two nuclei are split so that the
following syllable gets the longest run that is a legal English onset (:data:`LEGAL_ONSETS`, the onsets
that begin English words, after Kahn 1976 and Giegerich 1992); the rest closes the previous syllable.
Consonants before the first vowel are the first onset and those after the last vowel the last coda, legal
or not. Syllables never cross word boundaries. A word with no vowel (a rare letter-to-sound result, or an
interjection such as "hmm") is one syllable without a nucleus.
"""

from __future__ import annotations

from .phones import is_vowel

_SINGLE = "b ch d dh f g hh jh k l m n p r s sh t th v w y z zh".split()
_CLUSTERS = """
p r, p l, p y, b r, b l, b y, t r, t w, t y, d r, d w, d y, k r, k l, k w, k y, g r, g l, g w, g y,
f r, f l, f y, v y, th r, th w, th y, sh r, s p, s t, s k, s m, s n, s l, s w, s f, s y, m y, n y, hh y,
hh w, l y, s p r, s p l, s p y, s t r, s t y, s k r, s k l, s k w, s k y, s m y
"""
LEGAL_ONSETS = frozenset([(c,) for c in _SINGLE] +
                         [tuple(c.split()) for c in _CLUSTERS.replace("\n", " ").split(",") if c.strip()])
"""Consonant sequences (ARPAbet, lower case) allowed at the start of an English syllable."""


def syllabify(phones: list[str]) -> list[tuple[int, int]]:
    """Split one word's phones into syllables.

    Parameters
    ----------
    phones : list of str
        Phonemes of one word, lower case, without stress.

    Returns
    -------
    list of (int, int)
        ``(start, end)`` index ranges into ``phones``, covering it in order; ``[]`` for no phones.

    Examples
    --------
    >>> syllabify("eh k s t r ah".split())          # "extra": s t r is a legal onset, k s t r is not
    [(0, 2), (2, 6)]
    >>> syllabify("s ih ng g er".split()), syllabify(["hh", "m"])
    ([(0, 3), (3, 5)], [(0, 2)])
    """
    nuclei = [i for i, p in enumerate(phones) if is_vowel(p)]
    if not phones:
        return []
    if not nuclei:
        return [(0, len(phones))]
    bounds = [0]
    for a, b in zip(nuclei, nuclei[1:]):
        cluster = phones[a + 1 : b]
        split = len(cluster)  # no legal onset at all (e.g. "ng"): everything closes the previous syllable
        for k in range(len(cluster)):
            if tuple(cluster[k:]) in LEGAL_ONSETS:
                split = k
                break
        bounds.append(a + 1 + split)
    bounds.append(len(phones))
    return list(zip(bounds[:-1], bounds[1:]))
