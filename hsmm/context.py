"""Full-context items of the HSMM's units and the questions asked about them, answered from parsed fields.

A *unit instance* is one phone (``units="ph"``) or one dynamic viseme (``units="dv"``) of a training or test
utterance. Its context is a dict of fields:

- phones: the HTS fields of :func:`common.labels.hts.context_fields` (quinphone, syllable, word, phrase and
  utterance context; the question file of the foundation issue applies unchanged);
- dynamic visemes: ``p1 .. p5`` the quin-viseme (two DVs before, the DV, two after; ``x`` beyond the
  utterance) and ``n`` the number of phones the DV spans (:func:`common.visemes.phones_spanned`, capped
  at 9); questions are the identity of each of the five DVs and ``n <= k``.

HTS questions are globs over the whole label string. Matching ~1,600 globs against tens of thousands of
labels by regex takes minutes, so :func:`compile_questions` turns each question whose patterns all test one
field (``*-aa+*`` is "p3 is aa") into a set-membership test on that field's column (numpy ``isin``), and
keeps the regex for any other question. The compiled form is checked against the regex on a sample of
labels before it is used (:func:`answers`), so a user's question file with patterns of its own is still
answered exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.errors import VsynthError
from common.labels.hts import FIELDS, LAYOUT, Question, context_fields, format_label, questions

UNIT_TYPES = ("ph", "dv")
DV_FIELDS = ("p1", "p2", "p3", "p4", "p5", "n")
MAX_SPAN = 9


def unit_tier(utt, units: str):
    """The unit intervals of ``utt`` (phones, or the ``dvs`` tier)."""
    if units == "ph":
        return utt.phones
    if units == "dv":
        if utt.dvs is None:
            raise VsynthError(f"utterance {utt.id}: has no dynamic-viseme tier; label it first with "
                              f"DynamicVisemes.label(utt, track)")
        return utt.dvs
    raise VsynthError(f"units must be one of {UNIT_TYPES}, got {units!r}")


def unit_contexts(utt, units: str) -> list[dict[str, str]]:
    """The context fields of every unit instance of ``utt``."""
    if units == "ph":
        return context_fields(utt)
    from common.visemes import phones_spanned

    tier = unit_tier(utt, "dv")
    labels = [iv.label for iv in tier]
    spans = phones_spanned(utt, [iv.start for iv in tier], [iv.end for iv in tier])
    out = []
    for i in range(len(tier)):
        f = {name: labels[i + d] if 0 <= i + d < len(tier) else "x"
             for d, name in zip(range(-2, 3), DV_FIELDS[:5])}
        f["n"] = str(min(int(spans[i]), MAX_SPAN))
        out.append(f)
    return out


def dv_label(fields: dict[str, str]) -> str:
    """A readable label of a DV context: ``LL^L-C+R=RR@n``."""
    return "{p1}^{p2}-{p3}+{p4}={p5}@{n}".format(**fields)


def dv_questions(classes) -> list[Question]:
    """Identity of each of the five DVs of the quin-viseme and ``n <= k``, as globs over :func:`dv_label`."""
    out = []
    seps = [("", "^"), ("^", "-"), ("-", "+"), ("+", "="), ("=", "@")]
    for pos, (name, (pre, post)) in zip(("LL", "L", "C", "R", "RR"), zip(DV_FIELDS, seps)):
        for c in list(classes) + ["x"]:
            pat = f"{c}{post}*" if name == "p1" else f"*{pre}{c}{post}*"
            out.append(Question(f"{pos}-{c}", (pat,)))
    for k in range(1, MAX_SPAN):
        out.append(Question(f"Span<={k}", tuple(f"*@{v}" for v in range(0, k + 1))))
    return out


def default_questions(units: str, classes=None) -> list[Question]:
    return questions() if units == "ph" else dv_questions(classes or [])


def format_context(fields: dict[str, str], units: str) -> str:
    return format_label(fields) if units == "ph" else dv_label(fields)


# --- compiling globs to field tests --------------------------------------------------------------------------

def _field_forms(units: str):
    """``(field, prefix, suffix)`` of the glob that tests one field: ``prefix + value + suffix``."""
    if units == "dv":
        seps = [("", "^*"), ("*^", "-*"), ("*-", "+*"), ("*+", "=*"), ("*=", "@*"), ("*@", "")]
        return [(f, a, b) for f, (a, b) in zip(DV_FIELDS, seps)]
    forms = []
    for k, (name, pre) in enumerate(LAYOUT):
        nxt = LAYOUT[k + 1][1] + "*" if k + 1 < len(LAYOUT) else ""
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


@dataclass(frozen=True)
class CompiledQuestion:
    """A question as ``field in values`` (``field`` None: answered by the glob itself)."""

    question: Question
    field: str | None
    values: frozenset

    @property
    def name(self) -> str:
        return self.question.name


def compile_questions(qs, units: str) -> list[CompiledQuestion]:
    forms = _field_forms(units)
    out = []
    for q in qs:
        tests = [_field_value(p, forms) for p in q.patterns]
        fields = {t[0] for t in tests if t is not None}
        if all(t is not None for t in tests) and len(fields) == 1:
            out.append(CompiledQuestion(q, fields.pop(), frozenset(t[1] for t in tests)))
        else:
            out.append(CompiledQuestion(q, None, frozenset()))
    return out


def _columns(contexts, units):
    names = FIELDS if units == "ph" else DV_FIELDS
    return {f: np.array([c[f] for c in contexts], dtype=object) for f in names}


def verify_compiled(compiled: list[CompiledQuestion], contexts: list[dict[str, str]], units: str,
                    check: int = 64, seed: int = 0) -> list[CompiledQuestion]:
    """``compiled`` with every field test that disagrees with its glob on ``check`` randomly drawn items
    turned back into a glob (vsynth's own question set always compiles exactly; a test checks it)."""
    if not contexts:
        return compiled
    idx = np.random.default_rng(seed).choice(len(contexts), size=min(check, len(contexts)), replace=False)
    sample = [contexts[i] for i in idx]
    labels = [format_context(c, units) for c in sample]
    A = answers(sample, compiled, units)
    out = []
    for k, cq in enumerate(compiled):
        if cq.field is not None and any(cq.question.matches(lab) != a for lab, a in zip(labels, A[k])):
            cq = CompiledQuestion(cq.question, None, frozenset())
        out.append(cq)
    return out


def answers(contexts: list[dict[str, str]], compiled: list[CompiledQuestion], units: str) -> np.ndarray:
    """``(n_questions, n_items)`` bool: does each question hold for each item (field tests by ``isin``,
    the rest by their globs)."""
    cols = _columns(contexts, units)
    A = np.zeros((len(compiled), len(contexts)), dtype=bool)
    labels = None
    for k, cq in enumerate(compiled):
        if cq.field is not None:
            A[k] = np.isin(cols[cq.field], list(cq.values))
        else:
            if labels is None:
                labels = [format_context(c, units) for c in contexts]
            A[k] = [cq.question.matches(lab) for lab in labels]
    return A
