"""HTS full-context labels and question files.

One line per phone, ``start end label`` (100 ns units), the label in HTS's English layout::

    p1^p2-p3+p4=p5@p6_p7/A:a1_a2_a3/B:b1-b2-b3@b4-b5&b6-b7#b8-b9$b10-b11!b12-b13;b14-b15|b16
    /C:c1+c2+c3/D:d1_d2/E:e1+e2@e3+e4&e5+e6#e7+e8/F:f1_f2/G:g1_g2/H:h1=h2^h3=h4|h5/I:i1_i2/J:j1+j2-j3

(one line in the file). Fields we emit (``x`` where a field does not apply, e.g. the current syllable of a
pause; "previous"/"next" run over the whole utterance, across pauses and phrases):

=====  ===================================================================================================
p1-p5  the phones two before, one before, current, one after, two after (quinphone; ``sil``, ``sp``)
p6 p7  position of the phone in its syllable, forward and backward (1-based)
a1-a3  previous syllable: lexical stress (CMUdict digit 0/1/2), accent, number of phones
b1-b3  current syllable: stress, accent, number of phones
b4 b5  position of the syllable in its word, forward/backward
b6 b7  position of the syllable in its phrase, forward/backward
b8 b9  primary-stressed syllables in the phrase before / after the current one
b10 11 accented syllables in the phrase before / after the current one
b12 13 syllables from the previous / to the next primary-stressed syllable in the phrase (0: none)
b14 15 syllables from the previous / to the next accented syllable in the phrase (0: none)
b16    the syllable's vowel (``novowel`` if it has none)
c1-c3  next syllable: stress, accent, number of phones
d1 d2  previous word: guessed part of speech (:func:`guess_pos`), number of syllables
e1 e2  current word: guessed part of speech, number of syllables
e3 e4  position of the word in its phrase, forward/backward
e5 e6  content words in the phrase before / after the current word
e7 e8  words from the previous / to the next content word in the phrase (0: none)
f1 f2  next word: part of speech, number of syllables
g1 g2  previous phrase: syllables, words
h1 h2  current phrase: syllables, words
h3 h4  position of the phrase in the utterance, forward/backward
h5     what ends the phrase: ``major`` or ``minor`` (where HTS puts a ToBI end tone, which vsynth does
       not predict)
i1 i2  next phrase: syllables, words
j1-j3  the utterance: syllables, words, phrases
=====  ===================================================================================================

Accent is our stand-in for a pitch accent, Festival's default rule: the primary-stressed syllable of a
content word. Reading labels back gives the phones, stress, syllables, words and phrases; HTS labels do not
carry spelling, so words read back are named by their phones (``k_ao_r``).

The question files asked of these labels: :mod:`common.labels.hts_questions`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import LabelFormatError
from ..phones import PAUSES, PHONES, is_vowel
from .build import read_text, utterance_from_times
from .model import Utterance
from .pos import guess_pos

UNITS_PER_SECOND = 10_000_000

LAYOUT = (
    ("p1", ""), ("p2", "^"), ("p3", "-"), ("p4", "+"), ("p5", "="), ("p6", "@"), ("p7", "_"),
    ("a1", "/A:"), ("a2", "_"), ("a3", "_"),
    ("b1", "/B:"), ("b2", "-"), ("b3", "-"), ("b4", "@"), ("b5", "-"), ("b6", "&"), ("b7", "-"),
    ("b8", "#"), ("b9", "-"), ("b10", "$"), ("b11", "-"), ("b12", "!"), ("b13", "-"), ("b14", ";"),
    ("b15", "-"), ("b16", "|"),
    ("c1", "/C:"), ("c2", "+"), ("c3", "+"),
    ("d1", "/D:"), ("d2", "_"),
    ("e1", "/E:"), ("e2", "+"), ("e3", "@"), ("e4", "+"), ("e5", "&"), ("e6", "+"), ("e7", "#"), ("e8", "+"),
    ("f1", "/F:"), ("f2", "_"),
    ("g1", "/G:"), ("g2", "_"),
    ("h1", "/H:"), ("h2", "="), ("h3", "^"), ("h4", "="), ("h5", "|"),
    ("i1", "/I:"), ("i2", "_"),
    ("j1", "/J:"), ("j2", "+"), ("j3", "-"),
)
FIELDS = tuple(name for name, _ in LAYOUT)
_LABEL_RE = re.compile("^" + "".join(re.escape(pre) + r"([A-Za-z0-9]+)" for _, pre in LAYOUT) + "$")

def _q(value) -> str:
    return "x" if value is None else str(value)


POSITIONAL_FIELDS = ("p6", "p7", "b1", "b3", "b4", "b5", "b6", "b7", "e2", "e3", "e4", "h1", "h2", "h3", "h4",
                     "j1", "j2", "j3")
"""The numeric position and count fields that :func:`positional_fields` computes."""


def positional_fields(utt: Utterance) -> dict[str, np.ndarray]:
    """Vectorised numeric fields of :data:`POSITIONAL_FIELDS` per phone; :func:`context_fields` takes them from here.

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    dict of str to int array ``(n_phones,)``
        -1 where the field is ``x`` (pauses; ``j1``-``j3`` are set on every phone).

    Examples
    --------
    >>> from common.labels import Interval as I
    >>> u = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> {k: positional_fields(u)[k].tolist() for k in ("p6", "p7", "j2")}
    {'p6': [-1, 1, 2], 'p7': [-1, 2, 1], 'j2': [1, 1, 1]}
    """
    par = utt.parents
    syl_of, word_of, phr_of = par["syllable"], par["word"], par["phrase"]
    n_ph = len(utt.phones)
    first_of = lambda ivs: utt.phone_at_frame[np.array([iv.start for iv in ivs], dtype=np.int64)]  # noqa: E731
    syl_first = first_of(utt.syllables) if utt.syllables else np.zeros(0, np.int64)
    syl_nph = np.bincount(syl_of[syl_of >= 0], minlength=len(utt.syllables))
    syl_word, syl_phrase = word_of[syl_first], phr_of[syl_first]
    syl_stress = np.array([s.stress or 0 for s in utt.syllables], dtype=np.int64)
    word_nsyl = np.bincount(syl_word, minlength=len(utt.words))
    word_first_syl = np.searchsorted(syl_word, np.arange(len(utt.words)))
    word_phrase = phr_of[first_of(utt.words)] if utt.words else np.zeros(0, np.int64)
    phr_nsyl = np.bincount(syl_phrase, minlength=len(utt.phrases))
    phr_nword = np.bincount(word_phrase, minlength=len(utt.phrases))
    phr_first_syl = np.searchsorted(syl_phrase, np.arange(len(utt.phrases)))
    phr_first_word = np.searchsorted(word_phrase, np.arange(len(utt.phrases)))
    i = np.arange(n_ph)
    sp = syl_of >= 0
    s, w, ph = np.maximum(syl_of, 0), np.maximum(word_of, 0), np.maximum(phr_of, 0)
    out = {
        "p6": i - syl_first[s] + 1 if len(syl_first) else i * 0, "p7": syl_first[s] + syl_nph[s] - i if len(syl_first) else i * 0,
        "b1": syl_stress[s] if len(syl_stress) else i * 0, "b3": syl_nph[s] if len(syl_nph) else i * 0,
    }
    if len(utt.syllables):
        ws, ps_ = word_first_syl[syl_word[s]], phr_first_syl[syl_phrase[s]]
        out.update({"b4": s - ws + 1, "b5": ws + word_nsyl[syl_word[s]] - s,
                    "b6": s - ps_ + 1, "b7": ps_ + phr_nsyl[syl_phrase[s]] - s,
                    "e2": word_nsyl[w], "e3": w - phr_first_word[ph] + 1,
                    "e4": phr_first_word[ph] + phr_nword[ph] - w,
                    "h1": phr_nsyl[ph], "h2": phr_nword[ph], "h3": ph + 1, "h4": len(utt.phrases) - ph})
    else:
        out.update({k: i * 0 for k in ("b4", "b5", "b6", "b7", "e2", "e3", "e4", "h1", "h2", "h3", "h4")})
    out = {k: np.where(sp, v, -1).astype(np.int64) for k, v in out.items()}
    out.update({"j1": np.full(n_ph, len(utt.syllables)), "j2": np.full(n_ph, len(utt.words)),
                "j3": np.full(n_ph, len(utt.phrases))})
    return out


def context_fields(utt: Utterance) -> list[dict[str, str]]:
    """The full-context fields of every phone of ``utt`` (see the module docstring), one dict per phone.

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    list of dict of str to str
        Per phone, a value for each name of :data:`FIELDS`, ``"x"`` where the field does not apply.

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> f = context_fields(Utterance.from_alignment("u", 100, [I("i", 0, 2)], [I("ay", 0, 2, 1)]))[0]
    >>> f["p3"], f["b1"], f["b16"], f["e1"], f["c1"]
    ('ay', '1', 'ay', 'pps', 'x')
    """
    P, S, W = utt.phones, utt.syllables, utt.words
    par = utt.parents
    syl_of, word_of, phr_of = par["syllable"], par["word"], par["phrase"]
    n_ph = len(P)
    labels = [p.label for p in P]
    # syllable-level tables
    syl_word = np.array([word_of[_first_phone(utt, s)] for s in S], dtype=np.int64)
    syl_phrase = np.array([phr_of[_first_phone(utt, s)] for s in S], dtype=np.int64)
    syl_nph = np.zeros(len(S), dtype=np.int64)
    np.add.at(syl_nph, syl_of[syl_of >= 0], 1)
    pos_of_word = [guess_pos(w.label) for w in W]
    syl_stress = np.array([s.stress or 0 for s in S], dtype=np.int64)
    syl_accent = np.array([int(syl_stress[k] == 1 and pos_of_word[syl_word[k]] == "content")
                           for k in range(len(S))], dtype=np.int64)
    syl_vowel = [next((P[i].label for i in range(_first_phone(utt, s), n_ph)
                       if P[i].start < s.end and is_vowel(P[i].label)), "novowel") for s in S]
    word_nsyl = np.bincount(syl_word, minlength=len(W)) if len(S) else np.zeros(len(W), np.int64)
    word_phrase = np.array([phr_of[_first_phone(utt, w)] for w in W], dtype=np.int64)
    phr_nsyl = np.bincount(syl_phrase, minlength=len(utt.phrases))
    phr_nword = np.bincount(word_phrase, minlength=len(utt.phrases))
    phr_first_syl = np.searchsorted(syl_phrase, np.arange(len(utt.phrases)))
    phr_first_word = np.searchsorted(word_phrase, np.arange(len(utt.phrases)))
    content = np.array([p == "content" for p in pos_of_word])

    def syl_fields(k):
        if k is None or k < 0 or k >= len(S):
            return (None, None, None)
        return (syl_stress[k], syl_accent[k], syl_nph[k])

    def word_fields(k):
        if k is None or k < 0 or k >= len(W):
            return (None, None)
        return (pos_of_word[k], word_nsyl[k])

    def phrase_fields(k):
        if k is None or k < 0 or k >= len(utt.phrases):
            return (None, None)
        return (phr_nsyl[k], phr_nword[k])

    # the syllable / word / phrase before and after each pause
    prev_syl = np.maximum.accumulate(np.where(syl_of >= 0, syl_of, -1))
    positional = positional_fields(utt)
    out = []
    for i in range(n_ph):
        f: dict[str, object] = {}
        for d, name in zip(range(-2, 3), ("p1", "p2", "p3", "p4", "p5")):
            f[name] = labels[i + d] if 0 <= i + d < n_ph else None
        s = int(syl_of[i])
        if s >= 0:
            ps, ns = s - 1, s + 1
            w, ph = int(syl_word[s]), int(syl_phrase[s])
            pw, nw, pp, nph = w - 1, w + 1, ph - 1, ph + 1
        else:
            ps = int(prev_syl[i])
            ns = ps + 1
            pw = int(syl_word[ps]) if ps >= 0 else -1
            nw = pw + 1
            pp = int(syl_phrase[ps]) if ps >= 0 else -1
            nph = pp + 1
            w = ph = None
        f["a1"], f["a2"], f["a3"] = syl_fields(ps)
        f["b2"] = syl_accent[s] if s >= 0 else None
        if s >= 0:
            p0 = phr_first_syl[ph]
            in_phr = slice(p0, p0 + phr_nsyl[ph])
            st = syl_stress[in_phr] == 1
            ac = syl_accent[in_phr] == 1
            r = s - p0
            f["b8"], f["b9"] = int(st[:r].sum()), int(st[r + 1:].sum())
            f["b10"], f["b11"] = int(ac[:r].sum()), int(ac[r + 1:].sum())
            f["b12"], f["b13"] = _dist_prev(st, r), _dist_next(st, r)
            f["b14"], f["b15"] = _dist_prev(ac, r), _dist_next(ac, r)
            f["b16"] = syl_vowel[s]
        else:
            for k in ("b8", "b9", "b10", "b11", "b12", "b13", "b14", "b15", "b16"):
                f[k] = None
        f["c1"], f["c2"], f["c3"] = syl_fields(ns)
        f["d1"], f["d2"] = word_fields(pw)
        if w is not None:
            f["e1"] = pos_of_word[w]
            q0 = phr_first_word[ph]
            nwp = phr_nword[ph]
            cw = content[q0:q0 + nwp]
            r = w - q0
            f["e5"], f["e6"] = int(cw[:r].sum()), int(cw[r + 1:].sum())
            f["e7"], f["e8"] = _dist_prev(cw, r), _dist_next(cw, r)
        else:
            for k in ("e1", "e5", "e6", "e7", "e8"):
                f[k] = None
        f["f1"], f["f2"] = word_fields(nw)
        f["g1"], f["g2"] = phrase_fields(pp)
        f["h5"] = utt.phrases[ph].label if ph is not None else None
        f["i1"], f["i2"] = phrase_fields(nph)
        for k in POSITIONAL_FIELDS:
            v = positional[k][i]
            f[k] = None if v < 0 else int(v)
        out.append({k: _q(f[k]) for k in FIELDS})
    return out


def _first_phone(utt: Utterance, iv) -> int:
    return int(utt.phone_at_frame[iv.start])


def _dist_prev(flags: np.ndarray, r: int) -> int:
    hits = np.flatnonzero(flags[:r])
    return int(r - hits[-1]) if len(hits) else 0


def _dist_next(flags: np.ndarray, r: int) -> int:
    hits = np.flatnonzero(flags[r + 1:])
    return int(hits[0] + 1) if len(hits) else 0


def format_label(fields: dict[str, str]) -> str:
    """One label from ``fields``; :func:`parse_label` reads it back.

    Parameters
    ----------
    fields : dict of str to str
        A value for each name of :data:`FIELDS` (KeyError if one is missing; values are not checked).

    Returns
    -------
    str

    Examples
    --------
    >>> format_label({**dict.fromkeys(FIELDS, "x"), "p3": "ay"})[:14]
    'x^x-ay+x=x@x_x'
    """
    return "".join(pre + fields[name] for name, pre in LAYOUT)


def parse_label(label: str, where: str = "<string>", line: int | None = None) -> dict[str, str]:
    """A label -> its fields by name.

    Parameters
    ----------
    label : str
    where : str
        The file, for messages.
    line : int, optional

    Returns
    -------
    dict of str to str

    Raises
    ------
    LabelFormatError
        If ``label`` is not in :data:`LAYOUT` with alphanumeric values (naming ``where`` and ``line``).

    Examples
    --------
    >>> parse_label(format_label(dict.fromkeys(FIELDS, "x")).replace("-x+", "-ay+", 1))["p3"]
    'ay'
    """
    m = _LABEL_RE.match(label)
    if not m:
        raise LabelFormatError(f"not a full-context label in vsynth's HTS layout: {label[:80]!r}", where, line)
    return dict(zip(FIELDS, m.groups()))


def full_context_labels(utt: Utterance) -> list[str]:
    """The full-context label of every phone of ``utt``: :func:`format_label` of each of :func:`context_fields`.

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    list of str

    Examples
    --------
    >>> from common.labels import Interval as I
    >>> full_context_labels(Utterance.from_alignment("u", 100, [I("i", 0, 2)], [I("ay", 0, 2, 1)]))[0][:19]
    'x^x-ay+x=x@1_1/A:x_'
    """
    return [format_label(f) for f in context_fields(utt)]


def format_hts(utt: Utterance) -> str:
    """The label file text of ``utt``: ``start end label`` lines, times in 100 ns units.

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    str

    Examples
    --------
    >>> from common.labels import Interval as I
    >>> u = Utterance.from_alignment("u", 100, [I("i", 1, 3)], [I("sil", 0, 1), I("ay", 1, 3, 1)])
    >>> [line.split()[:2] for line in format_hts(u).splitlines()]
    [['0', '100000'], ['100000', '300000']]
    """
    t = lambda f: round(f / utt.fps * UNITS_PER_SECOND)  # noqa: E731
    return "".join(f"{t(p.start)} {t(p.end)} {lab}\n" for p, lab in zip(utt.phones, full_context_labels(utt)))


def write_hts(utt: Utterance, path) -> None:
    """Write :func:`format_hts` of ``utt`` to ``path`` (atomically; its folder is made if missing).

    Parameters
    ----------
    utt : Utterance
    path : str or Path

    Examples
    --------
    >>> import tempfile
    >>> from common.labels import Interval as I
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_hts(Utterance.from_alignment("u", 100, [I("i", 0, 2)], [I("ay", 0, 2, 1)]), Path(d, "u.lab"))
    ...     Path(d, "u.lab").read_text().split()[:2]
    ['0', '200000']
    """
    from .io import atomic_write_text

    atomic_write_text(path, format_hts(utt))


def parse_hts(text: str, fps: float, id: str, where: str = "<string>", n_frames: int | None = None) -> Utterance:
    """Full-context labels -> :class:`Utterance` (words named by their phones), times snapped at ``fps``.

    Parameters
    ----------
    text : str
        ``start end label`` lines, times in 100 ns units; blank lines are skipped.
    fps : float
        The frame rate the times are snapped to.
    id : str
        The utterance's id.
    where : str
        What the error messages name (a file name).
    n_frames : int, optional
        The utterance's length in frames, where known (see :func:`common.labels.utterance_from_times`).

    Returns
    -------
    Utterance
        Phones with stress from ``b1``, words from ``p6``/``b4`` (named by their phones, joined by ``_``).

    Raises
    ------
    LabelFormatError
        Naming ``where`` and the line: a line that is not three fields, times that are not integers, a label
        that does not parse, an unknown phone, a vowel without stress 0-2, a phone that starts no word.

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> u = parse_hts(format_hts(Utterance.from_alignment("u", 100, [I("i", 0, 2)], [I("ay", 0, 2, 1)])), 100, "u")
    >>> u.phones, u.words[0].label
    ((Interval(label='ay', start=0, end=2, stress=1),), 'ay')
    """
    phones, words = [], []
    open_word = None
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 3:
            raise LabelFormatError(f"expected 'start end label', found {len(parts)} fields", where, lineno)
        try:
            a, b = int(parts[0]) / UNITS_PER_SECOND, int(parts[1]) / UNITS_PER_SECOND
        except ValueError:
            raise LabelFormatError("times must be integers in 100 ns units", where, lineno) from None
        f = parse_label(parts[2], where, lineno)
        ph = f["p3"]
        if ph not in PHONES:
            raise LabelFormatError(f"unknown phone {ph!r} in field p3", where, lineno)
        stress = None
        if is_vowel(ph):
            if f["b1"] not in ("0", "1", "2"):
                raise LabelFormatError(f"vowel {ph!r} has syllable stress {f['b1']!r}, expected 0, 1 or 2",
                                       where, lineno)
            stress = int(f["b1"])
        phones.append((a, b, ph + (str(stress) if stress is not None else ""), lineno))
        if ph in PAUSES:
            if open_word is not None:
                words.append(tuple(open_word))
                open_word = None
            continue
        if f["p6"] == "1" and f["b4"] == "1":
            if open_word is not None:
                words.append(tuple(open_word))
            open_word = [a, b, ph, lineno]
        elif open_word is None:
            raise LabelFormatError("phone does not start a word (p6 and b4 should be 1 after a pause)",
                                   where, lineno)
        else:
            open_word[1] = b
            open_word[2] += "_" + ph
    if open_word is not None:
        words.append(tuple(open_word))
    if not phones:
        raise LabelFormatError("no label lines", where)
    return utterance_from_times(id, fps, phones, words, where, n_frames=n_frames)


def load_hts(path, fps: float, id: str | None = None, n_frames: int | None = None) -> Utterance:
    """:func:`parse_hts` of the file at ``path``; ``id`` defaults to the file's stem.

    Parameters
    ----------
    path : str or Path
    fps : float
    id : str, optional
    n_frames : int, optional

    Returns
    -------
    Utterance

    Raises
    ------
    LabelFormatError
        If the file cannot be read or decoded (:func:`~common.labels.build.read_text`), or as :func:`parse_hts`.

    Examples
    --------
    >>> import tempfile
    >>> from common.labels import Interval as I
    >>> u = Utterance.from_alignment("u", 100, [I("i", 1, 3)], [I("sil", 0, 1), I("ay", 1, 3, 1)])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_hts(u, Path(d, "bbaf2n.lab"))
    ...     v = load_hts(Path(d, "bbaf2n.lab"), 100)
    >>> v.id, v.phones == u.phones
    ('bbaf2n', True)
    """
    return parse_hts(read_text(path), fps, id or Path(path).stem, str(path), n_frames=n_frames)
