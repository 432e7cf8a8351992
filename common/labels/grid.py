"""GRID corpus word alignments (``.align``): lines ``start end word``, times in 1/25000 s.

``sil`` is silence and ``sp`` a short pause. GRID's letters are spoken as letter names: :data:`GRID_LETTERS`
tells which words of its grammar are letters.
"""

from __future__ import annotations

from dataclasses import dataclass
from ..errors import LabelFormatError
from .build import read_text

UNITS_PER_SECOND = 25_000
GRID_LETTERS = frozenset("abcdefghijklmnopqrstuvxyz")
"""GRID's letter slot: a-z without w."""


@dataclass(frozen=True)
class AlignedWord:
    """One line of an ``.align`` file; ``start``/``end`` in seconds."""

    start: float
    end: float
    word: str
    line: int

    @property
    def is_pause(self) -> bool:
        return self.word in ("sil", "sp")


def parse_grid_align(text: str, where: str = "<string>") -> list[AlignedWord]:
    """Parse an ``.align`` file: contiguous, non-decreasing intervals, at least one."""
    out: list[AlignedWord] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 3:
            raise LabelFormatError(f"expected 'start end word', found {len(fields)} fields", where, lineno)
        try:
            a, b = int(fields[0]), int(fields[1])
        except ValueError:
            raise LabelFormatError(f"times must be integers in 1/25000 s, found {fields[0]!r} {fields[1]!r}",
                                   where, lineno) from None
        if b < a or a < 0:
            raise LabelFormatError(f"interval {a}-{b} is reversed or negative", where, lineno)
        if out and abs(a / UNITS_PER_SECOND - out[-1].end) > 1e-9:
            raise LabelFormatError(f"interval starts at {a}, but the previous one ended at "
                                   f"{round(out[-1].end * UNITS_PER_SECOND)}", where, lineno)
        word = fields[2].lower()
        if not word.isalpha():
            raise LabelFormatError(f"word {fields[2]!r} is not a word of letters", where, lineno)
        out.append(AlignedWord(a / UNITS_PER_SECOND, b / UNITS_PER_SECOND, word, lineno))
    if not out:
        raise LabelFormatError("no alignment lines", where)
    return out


def read_grid_align(path) -> list[AlignedWord]:
    return parse_grid_align(read_text(path), str(path))


def format_grid_align(words: list[AlignedWord]) -> str:
    return "".join(f"{round(w.start * UNITS_PER_SECOND)} {round(w.end * UNITS_PER_SECOND)} {w.word}\n"
                   for w in words)


def transcript(words: list[AlignedWord]) -> str:
    """The spoken words without pauses, e.g. ``"bin blue at f two now"``."""
    return " ".join(w.word for w in words if not w.is_pause)
