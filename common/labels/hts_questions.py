"""HTS question files: named sets of glob patterns asked of full-context labels (:mod:`common.labels.hts`).

Question files hold ``QS "name" {pattern,...}`` lines; patterns are HTS globs (``*`` any run, ``?`` one
character) matched against the whole label. :func:`question_file` writes the 57 acoustic-class questions
and the phone identities for each quinphone position, ``==``/``<=`` questions on the numeric fields, and
``==`` questions on the categorical ones (the syllable's vowel, the words' parts of speech, the phrase end).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from ..errors import LabelFormatError
from ..phones import PHONES, QUESTIONS, VOWELS
from .build import read_text
from .hts import FIELDS, LAYOUT
from .pos import POS_CLASSES


@dataclass(frozen=True)
class Question:
    """A named set of HTS glob patterns; :meth:`matches` is true if any matches the whole label.

    Parameters
    ----------
    name : str
        The question's name; one with quotes or white space would not read back from a question file.
    patterns : sequence of str
        HTS globs (``*`` any run, ``?`` one character), kept as a tuple (:func:`glob_regex` caches by it).

    Attributes
    ----------
    name, patterns
        As given (the question is frozen).

    Examples
    --------
    >>> [Question("C-ay", ("*-ay+*",)).matches(lab) for lab in ("sil^hh-ay+sil=x", "hh^ay-sil+x=x")]
    [True, False]
    >>> q = Question("C-Syl_Stress<=1", ("*/B:0-*", "*/B:1-*"))
    >>> q.format()
    'QS "C-Syl_Stress<=1" {*/B:0-*,*/B:1-*}'
    >>> bool(q.regex.match("x^x-ay+x=x@1_1/A:x_x_x/B:1-1-1@1-1")), q.matches("x/B:2-x")
    (True, False)
    >>> Question("a", ["*-aa+*"]).patterns                      # a list is kept as a tuple
    ('*-aa+*',)
    """

    name: str
    patterns: tuple[str, ...]

    def __post_init__(self):
        object.__setattr__(self, "patterns", tuple(self.patterns))    # a list given: hashable for glob_regex

    @property
    def regex(self) -> re.Pattern:
        """The compiled :func:`glob_regex` of :attr:`patterns`.

        Returns
        -------
        re.Pattern

        Raises
        ------
        TypeError
            If :attr:`patterns` is not hashable (a list, say).
        """
        return glob_regex(self.patterns)

    def matches(self, label: str) -> bool:
        """Whether any pattern matches the whole of ``label``.

        Parameters
        ----------
        label : str
            One full-context label (see :mod:`common.labels.hts`).

        Returns
        -------
        bool
        """
        return self.regex.match(label) is not None

    def format(self) -> str:
        """The question's ``QS "name" {pattern,...}`` line (no newline); :func:`parse_questions` reads it back.

        Returns
        -------
        str
        """
        return f'QS "{self.name}" {{{",".join(self.patterns)}}}'


@lru_cache(maxsize=None)
def glob_regex(patterns: tuple[str, ...]) -> re.Pattern:
    """One regular expression matching a whole label against any of the HTS glob ``patterns`` (``*`` any run,
    ``?`` one character), compiled once per pattern set.

    Parameters
    ----------
    patterns : tuple of str
        Every other character stands for itself.

    Returns
    -------
    re.Pattern
        Anchored at both ends; ``*`` and ``?`` match any character, newlines included.

    Raises
    ------
    TypeError
        If ``patterns`` is not hashable (a list, say): the cache is keyed by it.

    Examples
    --------
    >>> r = glob_regex(("*-a?+*", "sil^*"))
    >>> [bool(r.match(lab)) for lab in ("x^x-ay+x=x", "sil^x-b+x=x", "x^x-aye+x=x")]
    [True, True, False]
    """
    alts = ["".join(".*" if c == "*" else "." if c == "?" else re.escape(c) for c in p) for p in patterns]
    return re.compile("^(?:" + "|".join(alts) + ")$", re.DOTALL)

POSITIONS = (("LL", "p1"), ("L", "p2"), ("C", "p3"), ("R", "p4"), ("RR", "p5"))


def field_pattern(field: str, value: str) -> str:
    """The glob that matches labels whose ``field`` equals ``value``.

    Parameters
    ----------
    field : str
        A name of :data:`~common.labels.hts.FIELDS`.
    value : str
        The field's value, written as in a label (``"ay"``, ``"1"``, ``"content"``).

    Returns
    -------
    str
        ``value`` between the field's own separator and the next one (:data:`~common.labels.hts.LAYOUT`),
        with ``*`` for the rest of the label.

    Raises
    ------
    ValueError
        If ``field`` is not a name of :data:`~common.labels.hts.FIELDS`.

    Examples
    --------
    >>> field_pattern("p1", "sil"), field_pattern("p3", "ay"), field_pattern("b1", "1"), field_pattern("j3", "2")
    ('sil^*', '*-ay+*', '*/B:1-*', '*-2')
    """
    k = FIELDS.index(field)
    pre = LAYOUT[k][1]
    if k == 0:
        return f"{value}{LAYOUT[1][1]}*"
    if k == len(LAYOUT) - 1:
        return f"*{pre}{value}"
    return f"*{pre}{value}{LAYOUT[k + 1][1]}*"


NUMERIC_QUESTIONS = (
    ("Seg_Fw", "p6", 7), ("Seg_Bw", "p7", 7),
    ("L-Syl_Stress", "a1", 2), ("L-Syl_Accent", "a2", 1), ("L-Syl_Num-Segs", "a3", 7),
    ("C-Syl_Stress", "b1", 2), ("C-Syl_Accent", "b2", 1), ("C-Syl_Num-Segs", "b3", 7),
    ("Pos_C-Syl_in_C-Word(Fw)", "b4", 7), ("Pos_C-Syl_in_C-Word(Bw)", "b5", 7),
    ("Pos_C-Syl_in_C-Phrase(Fw)", "b6", 20), ("Pos_C-Syl_in_C-Phrase(Bw)", "b7", 20),
    ("Num-StressedSyl_before_C-Syl_in_C-Phrase", "b8", 10),
    ("Num-StressedSyl_after_C-Syl_in_C-Phrase", "b9", 10),
    ("Num-AccentedSyl_before_C-Syl_in_C-Phrase", "b10", 10),
    ("Num-AccentedSyl_after_C-Syl_in_C-Phrase", "b11", 10),
    ("Num-Syl_from_prev-StressedSyl", "b12", 10), ("Num-Syl_from_next-StressedSyl", "b13", 10),
    ("Num-Syl_from_prev-AccentedSyl", "b14", 10), ("Num-Syl_from_next-AccentedSyl", "b15", 10),
    ("R-Syl_Stress", "c1", 2), ("R-Syl_Accent", "c2", 1), ("R-Syl_Num-Segs", "c3", 7),
    ("L-Word_Num-Syls", "d2", 7), ("C-Word_Num-Syls", "e2", 7),
    ("Pos_C-Word_in_C-Phrase(Fw)", "e3", 13), ("Pos_C-Word_in_C-Phrase(Bw)", "e4", 13),
    ("Num-ContWord_before_C-Word_in_C-Phrase", "e5", 10), ("Num-ContWord_after_C-Word_in_C-Phrase", "e6", 10),
    ("Num-Words_from_prev-ContWord", "e7", 6), ("Num-Words_from_next-ContWord", "e8", 6),
    ("R-Word_Num-Syls", "f2", 7),
    ("L-Phrase_Num-Syls", "g1", 20), ("L-Phrase_Num-Words", "g2", 13),
    ("C-Phrase_Num-Syls", "h1", 20), ("C-Phrase_Num-Words", "h2", 13),
    ("Pos_C-Phrase_in_Utterance(Fw)", "h3", 4), ("Pos_C-Phrase_in_Utterance(Bw)", "h4", 4),
    ("R-Phrase_Num-Syls", "i1", 20), ("R-Phrase_Num-Words", "i2", 13),
    ("Num-Syls_in_Utterance", "j1", 28), ("Num-Words_in_Utterance", "j2", 13),
    ("Num-Phrases_in_Utterance", "j3", 4),
)
"""(name, field, largest value asked about); values from 0 (1 for positions) to it."""
CATEGORICAL_QUESTIONS = (
    ("C-Syl_Vowel", "b16", tuple(VOWELS) + ("novowel",)),
    ("L-Word_GPOS", "d1", POS_CLASSES + ("content",)),
    ("C-Word_GPOS", "e1", POS_CLASSES + ("content",)),
    ("R-Word_GPOS", "f1", POS_CLASSES + ("content",)),
    ("C-Phrase_End", "h5", ("major", "minor")),
)
_STARTS_AT_ONE = {"p6", "p7", "b4", "b5", "b6", "b7", "e3", "e4", "h3", "h4", "j1", "j2", "j3"}


def questions() -> list[Question]:
    """The question set vsynth writes (see the module docstring).

    Returns
    -------
    list of Question
        For each quinphone position (``LL``, ``L``, ``C``, ``R``, ``RR``) the acoustic-class questions of
        :data:`~common.phones.QUESTIONS` and one per phone of :data:`~common.phones.PHONES`; then for each
        entry of :data:`NUMERIC_QUESTIONS` ``name==v`` for every value and ``name<=v`` for every value but
        the largest; then ``name==v`` for each value of :data:`CATEGORICAL_QUESTIONS`. A new list each call.

    Examples
    --------
    >>> qs = questions()
    >>> len(qs), qs[0].name, qs[0].patterns[:2]
    (1370, 'LL-Vowel', ('aa^*', 'ae^*'))
    >>> [q.patterns for q in qs if q.name == "C-Syl_Stress<=1"]
    [('*/B:0-*', '*/B:1-*')]
    """
    out: list[Question] = []
    for pos, field in POSITIONS:
        for name, members in QUESTIONS.items():
            out.append(Question(f"{pos}-{name}", tuple(field_pattern(field, p) for p in sorted(members))))
        for p in PHONES:
            out.append(Question(f"{pos}-{p}", (field_pattern(field, p),)))
    for name, field, top in NUMERIC_QUESTIONS:
        lo = 1 if field in _STARTS_AT_ONE else 0
        for v in range(lo, top + 1):
            out.append(Question(f"{name}=={v}", (field_pattern(field, str(v)),)))
        for v in range(lo, top):
            out.append(Question(f"{name}<={v}", tuple(field_pattern(field, str(u)) for u in range(lo, v + 1))))
    for name, field, values in CATEGORICAL_QUESTIONS:
        for v in values:
            out.append(Question(f"{name}=={v}", (field_pattern(field, v),)))
    return out


def question_file(qs: list[Question] | None = None) -> str:
    """The question file text of ``qs`` (default :func:`questions`), one ``QS`` line each.

    Parameters
    ----------
    qs : list of Question, optional
        The questions, in order (default: :func:`questions`).

    Returns
    -------
    str
        :meth:`Question.format` of each, each line ending in a newline.

    Examples
    --------
    >>> print(question_file([Question("C-ay", ("*-ay+*",)), Question("C-Syl_Stress==1", ("*/B:1-*",))]), end="")
    QS "C-ay" {*-ay+*}
    QS "C-Syl_Stress==1" {*/B:1-*}
    """
    return "".join(q.format() + "\n" for q in (qs if qs is not None else questions()))


_QS_RE = re.compile(r'^\s*QS\s+"?([^"\s]+)"?\s*\{([^{}]*)\}\s*$')


def parse_questions(text: str, where: str = "<string>") -> list[Question]:
    """Read ``QS "name" {pat,...}`` lines; blank lines and ``#`` comments are skipped.

    Parameters
    ----------
    text : str
        The question file's text. A name may go without quotes; patterns are split at commas and stripped of
        white space, empty ones dropped.
    where : str
        The file, for messages.

    Returns
    -------
    list of Question
        In the file's order.

    Raises
    ------
    LabelFormatError
        For a line that is not a ``QS`` line, a question with no patterns, or a name defined twice (naming
        ``where`` and the line).

    Examples
    --------
    >>> parse_questions('# stress\\nQS "C-Syl_Stress==1" {*/B:1-*}\\n\\nQS C-ay { *-ay+* }\\n')
    [Question(name='C-Syl_Stress==1', patterns=('*/B:1-*',)), Question(name='C-ay', patterns=('*-ay+*',))]
    >>> len(parse_questions(question_file()))
    1370
    """
    out = []
    seen = set()
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = _QS_RE.match(line)
        if not m:
            raise LabelFormatError('expected QS "name" {pattern,...}', where, lineno)
        name, body = m.groups()
        pats = tuple(p.strip() for p in body.split(",") if p.strip())
        if not pats:
            raise LabelFormatError(f"question {name!r} has no patterns", where, lineno)
        if name in seen:
            raise LabelFormatError(f"question {name!r} is defined twice", where, lineno)
        seen.add(name)
        out.append(Question(name, pats))
    return out


def read_questions(path) -> list[Question]:
    """:func:`parse_questions` of the file at ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    list of Question

    Raises
    ------
    LabelFormatError
        If the file cannot be read or decoded (:func:`~common.labels.build.read_text`), or as
        :func:`parse_questions`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = Path(d, "questions.hed").write_text(question_file([Question("C-ay", ("*-ay+*",))]))
    ...     read_questions(Path(d, "questions.hed"))
    [Question(name='C-ay', patterns=('*-ay+*',))]
    """
    return parse_questions(read_text(path), str(path))
