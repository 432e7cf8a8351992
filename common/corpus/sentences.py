"""Sentences for the virtual speaker: a small grammar over a curated vocabulary, chosen for diphone coverage.

The grammar has eight sentence frames (statements, questions, imperatives, clauses joined by a comma) over a
vocabulary of about 400 words picked so that every English phoneme occurs in several contexts (``measure``
and ``beige`` for /zh/, ``boy`` and ``coin`` for /oy/, ``book`` and ``wood`` for /uh/ ...). Every word is in
CMUdict, so the corpus never depends on letter-to-sound rules.

Selection: a seeded pool of ``pool_factor * n`` candidate sentences is drawn from the grammar, then
sentences are chosen greedily, each time the one that adds the most diphones (pairs of adjacent phones,
pauses included) not yet covered, weighting a new diphone by 5 and a diphone seen fewer than three times by
1, until ``n`` are chosen. :func:`diphone_coverage` reports the result.
"""

from __future__ import annotations

import heapq

import numpy as np

_WORDS = {
    "det": "the a this that every one some",
    "adj": "old young small big bright dark quiet noisy heavy light cheap rich thin thick smooth rough wet "
           "dry warm cool tall short strange usual yellow purple orange beige green blue red white golden "
           "huge tiny happy angry gentle choosy lazy busy pleasant foolish wooden",
    "noun": "farmer teacher doctor sailor driver baker miner judge monkey tiger horse mouse goose cow boy "
            "girl child woman father mother brother king queen soldier pilot singer butcher thief "
            "neighbour nurse author lawyer",
    "thing": "box book coin chair table window bottle basket garage treasure letter picture bridge wagon "
             "kettle engine pillow jacket shoe ring vision measure puzzle voyage bucket feather judgement "
             "boat rope mirror wheel",
    "verb": "carried pushed found painted washed fixed bought sold watched chose moved threw pulled shook "
            "loved hid kept brought caught touched measured enjoyed joined showed cooked visited "
            "stretched mixed rubbed cleaned",
    "verb_i": "waited laughed smiled jumped shouted worked slept arrived vanished coughed sneezed "
              "whispered danced",
    "place": "village garden kitchen harbour market forest valley office theatre station church cottage "
             "palace museum mountain river",
    "prep": "near behind beside under above inside through towards beyond",
    "time": "yesterday today tonight early again soon often always usually",
    "adv": "slowly quickly quietly carefully happily suddenly gently roughly smoothly badly",
    "num": "two three four five six seven eight nine ten twelve twenty thirty",
    "name": "john mary thomas judy charles sophie george vivian joseph ruth peter zoe hugh beth",
}
WORDS = {k: v.split() for k, v in _WORDS.items()}
_NAMES = set(WORDS["name"])

_FRAMES = (
    "det adj noun verb det adj thing prep det place .",
    "name verb num adj thing time .",
    "det noun verb_i adv prep det place , and det noun verb_i .",
    "did det adj noun verb det thing prep det place ?",
    "adv , name verb det adj thing prep det adj place .",
    "name and name verb_i prep det place time .",
    "verb_imp det adj thing prep det place , name .",
    "why did det noun verb_base num adj thing ?",
)
_IMPERATIVE = "carry push find paint wash fix buy sell watch choose move throw pull shake hide keep bring " \
              "catch touch measure join show cook stretch mix rub clean".split()


def _realise(frame: str, rng: np.random.Generator) -> str:
    out = []
    for slot in frame.split():
        if slot in (".", "?", ","):
            out[-1] += slot
        elif slot in ("verb_imp", "verb_base"):
            out.append(_IMPERATIVE[rng.integers(len(_IMPERATIVE))])
        elif slot in WORDS:
            words = WORDS[slot]
            out.append(words[rng.integers(len(words))])
        else:
            out.append(slot)
    for k in range(len(out) - 1):
        if out[k] == "a" and out[k + 1][0] in "aeiou":
            out[k] = "an"
        if out[k].rstrip(",.?") in _NAMES:
            out[k] = out[k].capitalize()
    if out[-1].rstrip(",.?") in _NAMES:
        out[-1] = out[-1].capitalize()
    text = " ".join(out)
    return text[0].upper() + text[1:]


def generate(n: int, seed: int, pool_factor: int = 6, frontend=None) -> list[str]:
    """``n`` sentences chosen for diphone coverage from a seeded pool (see the module docstring).

    Parameters
    ----------
    n : int
    seed : int
        Seeds the pool drawn from the grammar.
    pool_factor : int
        The pool holds up to ``pool_factor * n`` distinct candidates.
    frontend : FrontEnd, optional
        Gives the candidates' phones; by default a new :class:`common.text.frontend.FrontEnd`.

    Returns
    -------
    list of str
        At most ``n`` sentences, in the order they were chosen.

    Examples
    --------
    >>> chosen = generate(2, seed=0, pool_factor=2)
    >>> len(chosen), chosen == generate(2, seed=0, pool_factor=2), all(s[-1] in ".?" for s in chosen)
    (2, True, True)
    """
    from common.text.frontend import FrontEnd

    fe = frontend if frontend is not None else FrontEnd()
    rng = np.random.default_rng(seed)
    pool, seen = [], set()
    for _ in range(pool_factor * n * 3):
        if len(pool) >= pool_factor * n:
            break
        s = _realise(_FRAMES[rng.integers(len(_FRAMES))], rng)
        if s not in seen:
            seen.add(s)
            pool.append(s)
    dips = [_diphones_of(fe, s) for s in pool]
    counts: dict[tuple[str, str], int] = {}

    def gain(i):  # integers (new diphone 5, rare one 1), so that the sum does not depend on set order
        return sum(5 if counts.get(d, 0) == 0 else (1 if counts[d] < 3 else 0) for d in dips[i])

    # lazy greedy: a sentence's gain can only fall as others are chosen, so a stale gain is an upper bound
    heap = [(-gain(i), i) for i in range(len(pool))]
    heapq.heapify(heap)
    chosen: list[int] = []
    while heap and len(chosen) < n:
        neg, i = heapq.heappop(heap)
        g = gain(i)
        if heap and (-g, i) > heap[0]:
            heapq.heappush(heap, (-g, i))
            continue
        chosen.append(i)
        for d in dips[i]:
            counts[d] = counts.get(d, 0) + 1
    return [pool[i] for i in chosen]


def _diphones_of(fe, text: str) -> set[tuple[str, str]]:
    phones = [p for words, _ in fe.analyse(text) for w in words for p, _ in w.phones]
    seq = ["sil"] + phones + ["sil"]
    return set(zip(seq, seq[1:]))


def diphone_coverage(utterances) -> dict:
    """Distinct diphones (adjacent phone pairs of the phone tiers) in ``utterances``, and how many of
    the 41 x 41 possible pairs and of the pairs found in CMUdict words (plus pause contexts) that is.

    Only each CMUdict word's first pronunciation counts, stress marks dropped, between two ``sil``.

    Parameters
    ----------
    utterances : iterable of Utterance

    Returns
    -------
    dict
        ``diphones`` (distinct pairs in the utterances), ``of_possible`` (41 x 41), ``lexical_diphones``
        (distinct pairs of the CMUdict words) and ``lexical_covered`` (the utterances' pairs among them).

    Examples
    --------
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("ba", 2, 10)], [Interval("sil", 0, 2),
    ...     Interval("b", 2, 4), Interval("aa", 4, 10, 1), Interval("sil", 10, 12)])
    >>> cov = diphone_coverage([utt])                            # sil-b, b-aa, aa-sil
    >>> cov["diphones"], cov["of_possible"], cov["lexical_covered"]
    (3, 1681, 3)
    """
    from common.text.lexicon import _cmudict

    seen = set()
    for u in utterances:
        labels = [p.label for p in u.phones]
        seen.update(zip(labels, labels[1:]))
    lexical = set()
    for prons in _cmudict().values():
        seq = ["sil"] + [s.rstrip("012").lower() for s in prons[0]] + ["sil"]
        lexical.update(zip(seq, seq[1:]))
    return {"diphones": len(seen), "of_possible": 41 * 41, "lexical_diphones": len(lexical),
            "lexical_covered": len(seen & lexical)}
