"""Full-context items of the HSMM's units and the questions asked about them, answered from parsed fields.

A *unit instance* is one unit of a training or test utterance. The unit types are those of the linguistic
features (:data:`common.units.UNITS`): phones ``ph``, static visemes ``sv``, dynamic visemes ``dv``, and
``ph+sv`` / ``ph+dv``, phones whose context also holds the viseme around them. Its context is a dict of
fields, laid out as a label string by a *layout* (``(field, prefix)`` pairs):

- phones: the HTS fields of :func:`common.labels.hts.context_fields` (quinphone, syllable, word, phrase and
  utterance context; vsynth's question file applies unchanged);
- visemes (static or dynamic): ``v1 .. v5`` the quin-viseme (two visemes before, the viseme, two after;
  ``x`` beyond the utterance) and ``vn`` the number of phones the viseme spans
  (:func:`common.visemes.dynamic.phones_spanned`, capped at 9), laid out ``v1^v2-v3+v4=v5@vn``; then the levels
  above the segment that the linguistic features' V column has (Table 1), so the HMM over visemes is asked
  what the DNN over visemes is told: ``vs`` the position of the viseme in its syllable (``s``, ``m``, ``e``,
  ``single``) and ``vsn`` the visemes in that syllable (the syllable holding the viseme's middle frame), and
  the word, phrase and utterance fields of :data:`LEVEL_FIELDS` (HTS's, of the phone at the viseme's middle:
  the syllable's position in its word and phrase, the word's syllables and position in its phrase, the
  phrase's syllables, words and position, the utterance's syllables, words and phrases), each behind a
  separator of its own (``/VS:``, ``/B4:``, ...);
- phones + visemes: the HTS fields, then the fields of the viseme that holds the phone's middle, each with
  a separator of its own (``/V1:`` .. ``/V5:``, ``/VN:``).

Questions come from the unit inventory (:func:`default_questions`): vsynth's HTS phone questions for phones,
and for visemes the identity of each of the five visemes of the quin-viseme, ``vn <= k``, the position and
count of the viseme in its syllable, and vsynth's HTS questions on the level fields.

HTS questions are globs over the whole label string. Matching ~1,600 globs against tens of thousands of
labels by regex takes minutes, so :func:`compile_questions` turns each question whose patterns all test one
field (``*-aa+*`` is "p3 is aa") into a set-membership test on that field's column (numpy ``isin``), and
keeps the regex for any other question. The compiled form is checked against the regex on a sample of
labels before it is used (:func:`verify_compiled`), so a user's question file with patterns of its own is
still answered exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.errors import VsynthError
from common.units import unit_kinds as kinds, unit_tier
from common.labels.hts import LAYOUT, context_fields
from common.labels.hts_questions import Question, questions

VISEME_FIELDS = ("v1", "v2", "v3", "v4", "v5", "vn")
VISEME_LAYOUT = (("v1", ""), ("v2", "^"), ("v3", "-"), ("v4", "+"), ("v5", "="), ("vn", "@"))
MAX_SPAN = 9
SYLLABLE_FIELDS = ("vs", "vsn")
LEVEL_FIELDS = ("b4", "b5", "b6", "b7", "e2", "e3", "e4", "h1", "h2", "h3", "h4", "j1", "j2", "j3")
"""The HTS fields of the word, phrase and utterance levels that viseme units get (Table 1's V column)."""


def layout(units: str) -> tuple[tuple[str, str], ...]:
    """The label layout of a unit type (see the module docstring).

    Parameters
    ----------
    units : {"ph", "sv", "dv", "ph+sv", "ph+dv"}

    Returns
    -------
    tuple of (str, str)
        ``(field, prefix)`` pairs in label order.

    Examples
    --------
    >>> layout("sv")[:3], layout("ph+sv")[-1]
    ((('v1', ''), ('v2', '^'), ('v3', '-')), ('vn', '/VN:'))
    """
    k = kinds(units)
    if k == ("ph",):
        return LAYOUT
    if len(k) == 1:
        return VISEME_LAYOUT + tuple((f, f"/{f.upper()}:") for f in SYLLABLE_FIELDS + LEVEL_FIELDS)
    # separators of their own, so that no glob over the phone fields also matches a viseme field
    return LAYOUT + tuple((f, f"/{f.upper()}:") for f in VISEME_FIELDS)


def _symbol(label: str) -> str:
    """A viseme label as a context value (letters and digits only: ``V_aa`` -> ``Vaa``)."""
    return "".join(c for c in label if c.isalnum())


def viseme_contexts(utt, tier, levels: bool = False) -> list[dict[str, str]]:
    """The quin-viseme and span fields of each viseme of ``tier``; with ``levels``, also its syllable, word,
    phrase and utterance fields (see the module docstring).

    Parameters
    ----------
    utt : Utterance
    tier : sequence of Interval
        The visemes of ``utt`` (static or dynamic), in order, in frames.
    levels : bool
        Add ``vs``, ``vsn`` and :data:`LEVEL_FIELDS` (those of the phone at each viseme's middle frame).

    Returns
    -------
    list of dict
        One dict of field -> value (str) per viseme.

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> u = Utterance.from_alignment("u", 25, [I("i", 2, 4)], [I("sil", 0, 2), I("ay", 2, 4, 1), I("sil", 4, 6)])
    >>> viseme_contexts(u, unit_tier(u, "sv"))[1]
    {'v1': 'x', 'v2': 'Vsil', 'v3': 'Vay', 'v4': 'Vsil', 'v5': 'x', 'vn': '1'}
    """
    from common.visemes.tiers import phones_spanned

    labels = [_symbol(iv.label) for iv in tier]
    spans = phones_spanned(utt, [iv.start for iv in tier], [iv.end for iv in tier])
    out = []
    for i in range(len(tier)):
        f = {name: labels[i + d] if 0 <= i + d < len(tier) else "x"
             for d, name in zip(range(-2, 3), VISEME_FIELDS[:5])}
        f["vn"] = str(min(int(spans[i]), MAX_SPAN))
        out.append(f)
    if levels and len(tier):
        hts = context_fields(utt)
        mids = np.array([(iv.start + iv.end - 1) // 2 for iv in tier])
        phone = np.asarray(utt.phone_at_frame)[np.clip(mids, 0, utt.n_frames - 1)]
        syl = np.asarray(utt.parents["syllable"])[phone]
        for i, f in enumerate(out):
            f.update({name: hts[phone[i]][name] for name in LEVEL_FIELDS})
            if syl[i] < 0:
                f["vs"], f["vsn"] = "x", "x"
                continue
            same = np.flatnonzero(syl == syl[i])
            n, r = len(same), int(np.searchsorted(same, i))
            f["vs"] = "single" if n == 1 else "s" if r == 0 else "e" if r == n - 1 else "m"
            f["vsn"] = str(min(n, MAX_SPAN))
    return out


def unit_contexts(utt, units: str, viseme_map=None) -> tuple[list, list[dict[str, str]]]:
    """The unit intervals of ``utt`` and the context fields of each (see the module docstring).

    Parameters
    ----------
    utt : Utterance
    units : {"ph", "sv", "dv", "ph+sv", "ph+dv"}
    viseme_map : VisemeMap or None
        Static viseme map for ``sv`` where the utterance has no viseme tier (None: the default map).

    Returns
    -------
    intervals : list of Interval
        The units (phones, or visemes for viseme units).
    contexts : list of dict
        Each unit's fields (phones + visemes: also those of the viseme holding the phone's middle frame).

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> u = Utterance.from_alignment("u", 25, [I("i", 2, 4)], [I("sil", 0, 2), I("ay", 2, 4, 1), I("sil", 4, 6)])
    >>> tier, ctx = unit_contexts(u, "ph+sv")
    >>> [iv.label for iv in tier], ctx[1]["p3"], ctx[1]["v3"]
    (['sil', 'ay', 'sil'], 'ay', 'Vay')
    """
    k = kinds(units)
    primary = unit_tier(utt, k[0], viseme_map)
    ctx = context_fields(utt) if k[0] == "ph" else viseme_contexts(utt, primary, levels=len(k) == 1)
    if len(k) == 2:
        vis = unit_tier(utt, k[1], viseme_map)
        vctx = viseme_contexts(utt, vis)
        starts = np.array([iv.start for iv in vis])
        mids = np.array([(iv.start + iv.end - 1) // 2 for iv in primary])
        holder = np.searchsorted(starts, mids, side="right") - 1
        ctx = [{**c, **vctx[j]} for c, j in zip(ctx, holder)]
    return list(primary), ctx


def format_context(fields: dict[str, str], lay) -> str:
    """The label string of a unit's context fields: each field's prefix and value, in the order of ``lay``.

    Parameters
    ----------
    fields : dict
        Field -> value (str), for every field of ``lay``.
    lay : tuple of (str, str)

    Returns
    -------
    str

    Examples
    --------
    >>> format_context({"v1": "x", "v2": "Vsil", "v3": "Vaa", "v4": "Vb", "v5": "x", "vn": "2"}, VISEME_LAYOUT)
    'x^Vsil-Vaa+Vb=x@2'
    """
    return "".join(pre + fields[name] for name, pre in lay)


def _forms(lay):
    """``(field, prefix, suffix)`` of the glob that tests one field: ``prefix + value + suffix``."""
    forms = []
    for k, (name, pre) in enumerate(lay):
        nxt = lay[k + 1][1] + "*" if k + 1 < len(lay) else ""
        forms.append((name, "" if k == 0 else "*" + pre, nxt))
    return forms


def _field_value(pattern: str, forms):
    hits = set()
    for name, pre, suf in forms:
        if len(pattern) > len(pre) + len(suf) and pattern.startswith(pre) and pattern.endswith(suf):
            value = pattern[len(pre): len(pattern) - len(suf)]
            if value.isalnum():
                hits.add((name, value))
    return hits.pop() if len(hits) == 1 else None


def _pattern(forms_by_field, field, value) -> str:
    pre, suf = forms_by_field[field]
    return pre + value + suf


def viseme_questions(classes, lay) -> list[Question]:
    """Identity of each of the five visemes of the quin-viseme and ``vn <= k``, as globs over ``lay``.

    Parameters
    ----------
    classes : sequence of str
        The viseme inventory (labels such as ``V_aa``; ``x``, beyond the utterance, is added).
    lay : tuple of (str, str)
        A layout with ``v1`` .. ``v5`` and ``vn``.

    Returns
    -------
    list of Question
        ``V-{LL,L,C,R,RR}-{symbol}`` for each position and symbol, then ``V-Span<=k`` (``k = 1 .. 8``).

    Examples
    --------
    >>> qs = viseme_questions(["V_aa", "V_b"], VISEME_LAYOUT)
    >>> len(qs), qs[0], qs[-1].name
    (23, Question(name='V-LL-Vaa', patterns=('Vaa^*',)), 'V-Span<=8')
    """
    f = {name: (pre, suf) for name, pre, suf in _forms(lay)}
    symbols = [_symbol(c) for c in classes] + ["x"]
    out = []
    for pos, name in zip(("LL", "L", "C", "R", "RR"), VISEME_FIELDS):
        for c in symbols:
            out.append(Question(f"V-{pos}-{c}", (_pattern(f, name, c),)))
    for k in range(1, MAX_SPAN):
        out.append(Question(f"V-Span<={k}", tuple(_pattern(f, "vn", str(v)) for v in range(0, k + 1))))
    return out


def relayout(qs, src, dst) -> list[Question]:
    """Questions written for labels of layout ``src`` rewritten for layout ``dst`` (which holds all of
    ``src``'s fields); every pattern must test one field.

    Parameters
    ----------
    qs : iterable of Question
    src, dst : tuple of (str, str)
        The layout the questions are written for, and the one to rewrite them for.

    Returns
    -------
    list of Question

    Raises
    ------
    VsynthError
        If a pattern does not test exactly one field of ``src``.

    Examples
    --------
    >>> relayout([Question("C-ay", ("*-ay+*",))], LAYOUT, layout("ph+sv"))
    [Question(name='C-ay', patterns=('*-ay+*',))]
    """
    src_forms, f = _forms(src), {name: (pre, suf) for name, pre, suf in _forms(dst)}
    out = []
    for q in qs:
        pats = []
        for p in q.patterns:
            t = _field_value(p, src_forms)
            if t is None:
                raise VsynthError(f"question {q.name!r}: pattern {p!r} does not test one field, so it cannot be "
                                  f"asked of phone + viseme labels; use it with units='ph'")
            pats.append(_pattern(f, *t))
        out.append(Question(q.name, tuple(pats)))
    return out


def level_questions(lay, phone_questions=None) -> list[Question]:
    """Questions on the viseme's syllable (``vs``, ``vsn``) and, rewritten for ``lay``, vsynth's HTS questions
    (or ``phone_questions``) whose patterns all test one of :data:`LEVEL_FIELDS`.

    Parameters
    ----------
    lay : tuple of (str, str)
        The viseme layout (:func:`layout` of ``"sv"`` or ``"dv"``).
    phone_questions : list of Question or None
        Questions over HTS phone labels; None: vsynth's (:func:`common.labels.hts_questions.questions`).

    Returns
    -------
    list of Question
        ``VS-Pos=`` ``s``, ``m``, ``e``, ``single``, ``x``; ``VS-Num<=k`` (``k = 1 .. 8``); the phone questions kept.

    Examples
    --------
    >>> qs = level_questions(layout("sv"), phone_questions=[])
    >>> len(qs), qs[0]
    (13, Question(name='VS-Pos=s', patterns=('*/VS:s/VSN:*',)))
    """
    f = {name: (pre, suf) for name, pre, suf in _forms(lay)}
    out = [Question(f"VS-Pos={v}", (_pattern(f, "vs", v),)) for v in ("s", "m", "e", "single", "x")]
    out += [Question(f"VS-Num<={k}", tuple(_pattern(f, "vsn", str(v)) for v in range(1, k + 1)))
            for k in range(1, MAX_SPAN)]
    src = _forms(LAYOUT)
    keep = []
    for q in phone_questions if phone_questions is not None else questions():
        tests = [_field_value(p, src) for p in q.patterns]
        if tests and all(t is not None and t[0] in LEVEL_FIELDS for t in tests):
            keep.append(q)
    return out + relayout(keep, LAYOUT, lay)


def default_questions(units: str, inventories: dict, phone_questions=None) -> list[Question]:
    """The questions of a unit type: phone questions (vsynth's, or ``phone_questions``) for phones, viseme
    questions over the viseme inventory for visemes, and for viseme units alone the questions on their
    syllable, word, phrase and utterance (see the module docstring).

    Parameters
    ----------
    units : {"ph", "sv", "dv", "ph+sv", "ph+dv"}
    inventories : dict
        Unit type -> tuple of unit labels (:func:`common.units.unit_inventories`); read for the viseme type.
    phone_questions : list of Question or None
        Questions over HTS phone labels; None: vsynth's.

    Returns
    -------
    list of Question
        Globs over the labels of ``layout(units)``.

    Examples
    --------
    >>> len(default_questions("sv", {"sv": ("V_aa", "V_b")}, phone_questions=[]))   # 23 viseme + 13 syllable
    36
    """
    k, lay = kinds(units), layout(units)
    out = []
    if k[0] == "ph":
        qs = phone_questions if phone_questions is not None else questions()
        out += qs if lay == LAYOUT else relayout(qs, LAYOUT, lay)
    vkind = k[-1] if k[-1] != "ph" else None
    if vkind:
        out += viseme_questions(inventories[vkind], lay)
    if len(k) == 1 and vkind:
        out += level_questions(lay, phone_questions)
    return out


# --- compiling globs to field tests --------------------------------------------------------------------------

@dataclass(frozen=True)
class CompiledQuestion:
    """A question as ``field in values`` (``field`` None: answered by the glob itself).

    Parameters
    ----------
    question : Question
    field : str or None
        The one context field every pattern of ``question`` tests; None where they do not.
    values : frozenset of str
        The values of ``field`` for which the question holds (empty without ``field``).

    Attributes
    ----------
    name : str
        The question's name.

    Examples
    --------
    >>> CompiledQuestion(Question("C-Vaa", ("*-Vaa+*",)), "v3", frozenset({"Vaa"})).name
    'C-Vaa'
    """

    question: Question
    field: str | None
    values: frozenset

    @property
    def name(self) -> str:
        return self.question.name


def compile_questions(qs, lay) -> list[CompiledQuestion]:
    """Each question as a membership test on one field where all its patterns test that field, else its glob.

    Parameters
    ----------
    qs : iterable of Question
    lay : tuple of (str, str)

    Returns
    -------
    list of CompiledQuestion
        One per question, in order, not yet checked against the globs (:func:`verify_compiled`).

    Examples
    --------
    >>> cqs = compile_questions([Question("C-Vaa", ("*-Vaa+*",)), Question("odd", ("*aa*",))], VISEME_LAYOUT)
    >>> [(c.name, c.field, sorted(c.values)) for c in cqs]
    [('C-Vaa', 'v3', ['Vaa']), ('odd', None, [])]
    """
    forms = _forms(lay)
    out = []
    for q in qs:
        tests = [_field_value(p, forms) for p in q.patterns]
        fields = {t[0] for t in tests if t is not None}
        if all(t is not None for t in tests) and len(fields) == 1:
            out.append(CompiledQuestion(q, fields.pop(), frozenset(t[1] for t in tests)))
        else:
            out.append(CompiledQuestion(q, None, frozenset()))
    return out


def _columns(contexts, lay):
    return {f: np.array([c[f] for c in contexts], dtype=object) for f, _ in lay}


def verify_compiled(compiled: list[CompiledQuestion], contexts: list[dict[str, str]], lay,
                    check: int = 64, seed: int = 0) -> list[CompiledQuestion]:
    """``compiled`` with every field test that disagrees with its glob on ``check`` randomly drawn items
    turned back into a glob (vsynth's own question set always compiles exactly; a test checks it).

    Parameters
    ----------
    compiled : list of CompiledQuestion
    contexts : list of dict
        Context fields of the items to draw from.
    lay : tuple of (str, str)
    check, seed : int
        How many items to draw (all of them if there are fewer), and the draw's seed.

    Returns
    -------
    list of CompiledQuestion

    Examples
    --------
    >>> wrong = CompiledQuestion(Question("C-Vaa", ("*-Vaa+*",)), "v3", frozenset({"Vb"}))
    >>> verify_compiled([wrong], [dict.fromkeys(VISEME_FIELDS, "x") | {"v3": "Vaa"}], VISEME_LAYOUT)[0].field is None
    True
    """
    if not contexts:
        return compiled
    idx = np.random.default_rng(seed).choice(len(contexts), size=min(check, len(contexts)), replace=False)
    sample = [contexts[i] for i in idx]
    labels = [format_context(c, lay) for c in sample]
    A = answers(sample, compiled, lay)
    out = []
    for k, cq in enumerate(compiled):
        if cq.field is not None and any(cq.question.matches(lab) != a for lab, a in zip(labels, A[k])):
            cq = CompiledQuestion(cq.question, None, frozenset())
        out.append(cq)
    return out


def answers(contexts: list[dict[str, str]], compiled: list[CompiledQuestion], lay) -> np.ndarray:
    """``(n_questions, n_items)`` bool: does each question hold for each item (field tests by ``isin``,
    the rest by their globs).

    Parameters
    ----------
    contexts : list of dict
        Context fields of the items (every field of ``lay``).
    compiled : list of CompiledQuestion
    lay : tuple of (str, str)

    Returns
    -------
    ndarray of bool, shape ``(n_questions, n_items)``

    Examples
    --------
    >>> cqs = compile_questions([Question("C-Vaa", ("*-Vaa+*",)), Question("odd", ("*aa*",))], VISEME_LAYOUT)
    >>> ctxs = [dict(v1="x", v2="Vsil", v3="Vaa", v4="Vb", v5="x", vn="2"),
    ...         dict(v1="Vsil", v2="Vaa", v3="Vb", v4="x", v5="x", vn="1")]
    >>> answers(ctxs, cqs, VISEME_LAYOUT).tolist()
    [[True, False], [True, True]]
    """
    cols = _columns(contexts, lay)
    A = np.zeros((len(compiled), len(contexts)), dtype=bool)
    labels = None
    for k, cq in enumerate(compiled):
        if cq.field is not None:
            A[k] = np.isin(cols[cq.field], list(cq.values))
        else:
            if labels is None:
                labels = [format_context(c, lay) for c in contexts]
            A[k] = [cq.question.matches(lab) for lab in labels]
    return A
