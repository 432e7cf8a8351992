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
    """One line of an ``.align`` file; ``start``/``end`` in seconds.

    Parameters
    ----------
    start, end : float
        Seconds.
    word : str
        Lower case; ``sil`` and ``sp`` are pauses.
    line : int
        The line of the file it was read from.

    Attributes
    ----------
    is_pause : bool
        True for ``sil`` and ``sp``.

    Examples
    --------
    >>> AlignedWord(0.0, 0.5, "sil", 1).is_pause, AlignedWord(0.5, 0.8, "bin", 2).is_pause
    (True, False)
    """

    start: float
    end: float
    word: str
    line: int

    @property
    def is_pause(self) -> bool:
        return self.word in ("sil", "sp")


def parse_grid_align(text: str, where: str = "<string>") -> list[AlignedWord]:
    """Parse an ``.align`` file: contiguous, non-decreasing intervals, at least one.

    Parameters
    ----------
    text : str
        ``start end word`` lines, times in 1/25000 s; blank lines are skipped.
    where : str
        The file, for messages.

    Returns
    -------
    list of AlignedWord
        Words lower-cased, times in seconds.

    Raises
    ------
    LabelFormatError
        On a line that is not three fields, a time that is not an integer, a reversed, negative or
        non-contiguous interval, a word that is not letters, or no lines at all.

    Examples
    --------
    >>> words = parse_grid_align("0 12500 sil\\n12500 20000 bin\\n20000 27500 Blue\\n")
    >>> [(w.start, w.end, w.word) for w in words]
    [(0.0, 0.5, 'sil'), (0.5, 0.8, 'bin'), (0.8, 1.1, 'blue')]
    """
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
    """:func:`parse_grid_align` of the file at ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    list of AlignedWord

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "a.align").write_text("0 12500 sil\\n12500 20000 bin\\n")
    ...     transcript(read_grid_align(pathlib.Path(d, "a.align")))
    'bin'
    """
    return parse_grid_align(read_text(path), str(path))


def format_grid_align(words: list[AlignedWord]) -> str:
    """The ``.align`` text of ``words``: ``start end word`` lines, times rounded to 1/25000 s.

    Parameters
    ----------
    words : list of AlignedWord

    Returns
    -------
    str

    Examples
    --------
    >>> format_grid_align([AlignedWord(0.0, 0.5, "sil", 1), AlignedWord(0.5, 0.8, "bin", 2)])
    '0 12500 sil\\n12500 20000 bin\\n'
    """
    return "".join(f"{round(w.start * UNITS_PER_SECOND)} {round(w.end * UNITS_PER_SECOND)} {w.word}\n"
                   for w in words)


def transcript(words: list[AlignedWord]) -> str:
    """The spoken words without pauses, e.g. ``"bin blue at f two now"``.

    Parameters
    ----------
    words : list of AlignedWord

    Returns
    -------
    str
        The non-pause words joined by single spaces.

    Examples
    --------
    >>> transcript(parse_grid_align("0 12500 sil\\n12500 20000 bin\\n20000 21000 sp\\n21000 27500 blue\\n"))
    'bin blue'
    """
    return " ".join(w.word for w in words if not w.is_pause)
