"""Letter-to-phoneme alignment of a pronouncing dictionary by hard EM: step 1 of :mod:`common.text.letter_to_sound`.

Every letter emits a chunk of zero, one or two phonemes (``e`` in "make" emits nothing, ``x`` in "box" emits
``K S``). :func:`align` starts from letter-phoneme co-occurrences at similar relative positions of the same
words (two-phone chunks penalised, so that they are used only where one letter really makes two sounds), finds
each word's best alignment by dynamic programming, re-estimates the (letter, chunk) probabilities from the
counts, and repeats. The dynamic programme runs vectorised over all words of the same (letters, phones) shape,
so a pass over CMUdict's 120k words takes seconds. Phonemes are aligned without stress; the chunks returned
carry the dictionary's stress digits.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from common.phones import PHONEMES

LETTERS = "abcdefghijklmnopqrstuvwxyz'"
_N_BASE = len(PHONEMES)
_BASE_INDEX = {p.upper(): i for i, p in enumerate(PHONEMES)}
_PAIR_PENALTY = np.log(0.02)


def _strip(sym: str) -> str:
    return sym[:-1] if sym[-1].isdigit() else sym



def training_pairs(entries) -> list[tuple[str, list[str]]]:
    """Usable (word, CMUdict symbols) pairs: lower-case letters and apostrophes only, first pronunciation.

    Parameters
    ----------
    entries : iterable of (str, list of list of str), as ``cmudict.dict().items()`` gives them

    Returns
    -------
    list of (str, list of str)

    Examples
    --------
    >>> training_pairs([("box", [["B", "AA1", "K", "S"]]), ("x-ray", [["EH1", "K", "S"]]), ("uh", [])])
    [('box', ['B', 'AA1', 'K', 'S'])]
    """
    out = []
    for word, prons in entries:
        if word and all(c in LETTERS for c in word) and prons:
            out.append((word, list(prons[0])))
    return out



def align(pairs, n_iter: int = 6):
    """Hard-EM alignment of letters to chunks of 0-2 phonemes.

    Parameters
    ----------
    pairs : list of (str, list of str)
        Words and their CMUdict symbols.
    n_iter : int, EM passes

    Returns
    -------
    list of list of str or None
        Per word, per letter, the chunk as a space-joined string of CMUdict symbols (with stress), ``""``
        for none; ``None`` for a word that cannot be aligned (more than two phonemes per letter).

    Examples
    --------
    >>> align([("box", ["B", "AA1", "K", "S"]), ("bat", ["B", "AE1", "T"]), ("x", ["EH1", "K", "S"])])
    [['B', 'AA1 K', 'S'], ['B', 'AE1', 'T'], None]
    """
    buckets: dict[tuple[int, int], list[int]] = defaultdict(list)
    letter_ids, phone_ids = [], []
    for k, (word, syms) in enumerate(pairs):
        letter_ids.append(np.array([LETTERS.index(c) for c in word], dtype=np.int64))
        phone_ids.append(np.array([_BASE_INDEX[_strip(s)] for s in syms], dtype=np.int64))
        if len(syms) <= 2 * len(word):
            buckets[(len(word), len(syms))].append(k)
    logp = _initial_scores(buckets, letter_ids, phone_ids)
    moves: dict[int, np.ndarray] = {}
    for _ in range(n_iter):
        counts = np.zeros_like(logp)
        for (n, m), members in buckets.items():
            L = np.stack([letter_ids[k] for k in members])
            P = np.stack([phone_ids[k] for k in members]) if m else np.zeros((len(members), 0), np.int64)
            back = _viterbi_bucket(L, P, logp)
            for row, k in enumerate(members):
                moves[k] = back[row]
            chunk_ids = _chunk_ids(L, P, back)
            np.add.at(counts, (L.ravel(), chunk_ids.ravel()), 1.0)
        seen = counts > 0
        probs = (counts + 0.01 * seen) / np.maximum((counts + 0.01 * seen).sum(1, keepdims=True), 1e-12)
        with np.errstate(divide="ignore"):
            logp = np.where(seen, np.log(np.maximum(probs, 1e-300)), -1e9)
        logp[:, 1 + _N_BASE:] += _PAIR_PENALTY
    result: list[list[str] | None] = []
    for k, (word, syms) in enumerate(pairs):
        if k not in moves:
            result.append(None)
            continue
        chunks, j = [], 0
        for step in moves[k]:
            chunks.append(" ".join(syms[j:j + step]))
            j += step
        result.append(chunks)
    return result



def _initial_scores(buckets, letter_ids, phone_ids) -> np.ndarray:
    """Starting (letter, chunk) log-probabilities: letters and phones that occur at similar relative
    positions of the same words are likely to belong together (a soft count over all alignments);
    a letter is silent with probability 0.3; a two-phone chunk scores as its two phones, penalised."""
    cooc = np.full((len(LETTERS), _N_BASE), 1e-3)
    for (n, m), members in buckets.items():
        if m == 0:
            continue
        L = np.stack([letter_ids[k] for k in members])
        P = np.stack([phone_ids[k] for k in members])
        rel = np.abs((np.arange(n)[:, None] + 0.5) / n - (np.arange(m)[None, :] + 0.5) / m)
        weight = np.exp(-8.0 * rel)
        weight /= weight.sum(1, keepdims=True)
        for i in range(n):
            for j in range(m):
                np.add.at(cooc, (L[:, i], P[:, j]), weight[i, j])
    single = np.log(0.7 * cooc / cooc.sum(1, keepdims=True))
    logp = np.empty((len(LETTERS), 1 + _N_BASE + _N_BASE * _N_BASE))
    logp[:, 0] = np.log(0.3)
    logp[:, 1:1 + _N_BASE] = single
    logp[:, 1 + _N_BASE:] = (single[:, :, None] + single[:, None, :]).reshape(len(LETTERS), -1) + _PAIR_PENALTY
    return logp



def _viterbi_bucket(L: np.ndarray, P: np.ndarray, logp: np.ndarray) -> np.ndarray:
    """Best alignment of a batch of same-shape words; returns the phones consumed per letter, (B, n)."""
    B, n = L.shape
    m = P.shape[1]
    score = np.full((B, n + 1, m + 1), -np.inf)
    score[:, 0, 0] = 0.0
    step = np.zeros((B, n + 1, m + 1), dtype=np.int8)
    for i in range(1, n + 1):
        li = L[:, i - 1]
        for j in range(0, m + 1):
            best = score[:, i - 1, j] + logp[li, 0]
            arg = np.zeros(B, dtype=np.int8)
            if j >= 1:
                cand = score[:, i - 1, j - 1] + logp[li, 1 + P[:, j - 1]]
                better = cand > best
                best = np.where(better, cand, best)
                arg[better] = 1
            if j >= 2:
                cand = score[:, i - 1, j - 2] + logp[li, 1 + _N_BASE + P[:, j - 2] * _N_BASE + P[:, j - 1]]
                better = cand > best
                best = np.where(better, cand, best)
                arg[better] = 2
            score[:, i, j] = best
            step[:, i, j] = arg
    out = np.zeros((B, n), dtype=np.int8)
    j = np.full(B, m)
    rows = np.arange(B)
    for i in range(n, 0, -1):
        s = step[rows, i, j]
        out[:, i - 1] = s
        j = j - s
    return out



def _chunk_ids(L, P, back):
    B, n = L.shape
    ids = np.zeros((B, n), dtype=np.int64)
    j = np.zeros(B, dtype=np.int64)
    rows = np.arange(B)
    for i in range(n):
        s = back[:, i].astype(np.int64)
        p0 = P[rows, np.minimum(j, max(P.shape[1] - 1, 0))] if P.shape[1] else np.zeros(B, np.int64)
        p1 = P[rows, np.minimum(j + 1, max(P.shape[1] - 1, 0))] if P.shape[1] else np.zeros(B, np.int64)
        ids[:, i] = np.where(s == 0, 0, np.where(s == 1, 1 + p0, 1 + _N_BASE + p0 * _N_BASE + p1))
        j = j + s
    return ids
