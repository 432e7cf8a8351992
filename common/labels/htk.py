"""HTK label files (``.lab``): one line per phone, ``start end label [word]``, times in 100 ns units.

We write the phone with its CMUdict stress digit and, on the first phone of each word, the word as HTK's
auxiliary label (as ``HVite -o`` output carries word boundaries); pauses are ``sil`` and ``sp``. The
reader accepts lines of three fields (phones only: then every run of phones between pauses is read as
one word named by its phones joined with ``_``) or four (the word on its first phone), and HTK's
``start end label score`` lines are refused with a message, since a score cannot be told from a word.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import LabelFormatError
from ..phones import PAUSES, is_vowel
from .build import phone_label, read_text, utterance_from_times
from .model import Utterance

UNITS_PER_SECOND = 10_000_000


def format_htk(utt: Utterance) -> str:
    """The utterance as HTK label text (see the module docstring).

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    str
        ``start end PHONE [word]`` lines, times in 100 ns units, vowels with their stress digit, the word on
        its first phone.

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> utt = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> print(format_htk(utt), end="")
    0 100000 sil
    100000 200000 HH hi
    200000 300000 AY1
    """
    word_start = {w.start: w.label for w in utt.words}
    t = lambda f: round(f / utt.fps * UNITS_PER_SECOND)  # noqa: E731
    lines = []
    for p in utt.phones:
        lab = p.label if p.label in PAUSES else p.label.upper() + (str(p.stress) if is_vowel(p.label) else "")
        word = word_start.get(p.start) if p.label not in PAUSES else None
        lines.append(f"{t(p.start)} {t(p.end)} {lab}" + (f" {word}" if word else ""))
    return "\n".join(lines) + "\n"


def write_htk(utt: Utterance, path) -> None:
    """Write :func:`format_htk` of ``utt`` to ``path`` (UTF-8), through a temporary file renamed into place.

    Parameters
    ----------
    utt : Utterance
    path : str or Path
        The file; its folder is made if missing.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from common.labels import Interval as I, Utterance
    >>> utt = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_htk(utt, pathlib.Path(d, "lab", "u.lab"))
    ...     print(pathlib.Path(d, "lab", "u.lab").read_text(), end="")
    0 100000 sil
    100000 200000 HH hi
    200000 300000 AY1

    :func:`load_htk` reads it back.
    """
    from .io import atomic_write_text

    atomic_write_text(path, format_htk(utt))


def parse_htk(text: str, fps: float, id: str, where: str = "<string>", n_frames: int | None = None) -> Utterance:
    """HTK label text -> :class:`Utterance` (see the module docstring for the three- and four-field layouts).

    Blank lines, ``#`` comments and the MLF lines ``#!MLF!#`` and ``.`` are skipped.

    Parameters
    ----------
    text : str
    fps : float
        Frame rate of the utterance's grid.
    id : str
    where : str
        The file, for messages.
    n_frames : int, optional
        Force the last boundary to this frame (e.g. the video's length).

    Returns
    -------
    Utterance
        Its ``text`` is the words joined by spaces.

    Raises
    ------
    LabelFormatError
        On a malformed line, a score as fourth field, a phone that belongs to no word, or no lines at all.

    Examples
    --------
    >>> utt = parse_htk("0 100000 sil\\n100000 200000 HH\\n200000 300000 AY1\\n", 100, "u")  # no words: named by phones
    >>> [(p.label, p.start, p.end) for p in utt.phones], [w.label for w in utt.words]
    ([('sil', 0, 1), ('hh', 1, 2), ('ay', 2, 3)], ['hh_ay'])
    """
    phones, words = [], []
    open_word = None
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields or line.lstrip().startswith("#") or fields[0] in ("#!MLF!#", "."):
            continue
        if len(fields) not in (3, 4):
            raise LabelFormatError(f"expected 'start end phone [word]', found {len(fields)} fields", where, lineno)
        try:
            a, b = int(fields[0]), int(fields[1])
        except ValueError:
            raise LabelFormatError(f"times must be integers in 100 ns units, found {fields[0]!r} {fields[1]!r}",
                                   where, lineno) from None
        if len(fields) == 4:
            try:
                float(fields[3])
            except ValueError:
                pass
            else:
                raise LabelFormatError(f"fourth field {fields[3]!r} looks like a score; vsynth reads "
                                       f"'start end phone [word]'", where, lineno)
        rows.append((a / UNITS_PER_SECOND, b / UNITS_PER_SECOND, fields[2],
                     fields[3] if len(fields) == 4 else None, lineno))
    if not rows:
        raise LabelFormatError("no label lines", where)
    has_words = any(r[3] for r in rows)
    for s, e, lab, word, lineno in rows:
        ph, _ = phone_label(lab, where, lineno)
        phones.append((s, e, lab, lineno))
        if ph in PAUSES:
            if open_word is not None:
                words.append(open_word)
                open_word = None
            continue
        starts_word = word is not None if has_words else open_word is None
        if starts_word:
            if open_word is not None:
                words.append(open_word)
            open_word = [s, e, word if has_words else ph, lineno]
        elif open_word is None:
            raise LabelFormatError(f"phone {lab!r} belongs to no word: the first phone after a pause must "
                                   f"carry the word", where, lineno)
        else:
            open_word[1] = e
            if not has_words:
                open_word[2] += "_" + ph
    if open_word is not None:
        words.append(open_word)
    return utterance_from_times(id, fps, phones, [tuple(w) for w in words], where,
                                text=" ".join(w[2] for w in words), n_frames=n_frames)


def load_htk(path, fps: float, id: str | None = None, n_frames: int | None = None) -> Utterance:
    """:func:`parse_htk` of the file at ``path``.

    Parameters
    ----------
    path : str or Path
    fps : float
    id : str, optional
        Defaults to the file's stem.
    n_frames : int, optional
        As :func:`parse_htk`.

    Returns
    -------
    Utterance

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> utt = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_htk(utt, pathlib.Path(d, "u.lab"))
    ...     back = load_htk(pathlib.Path(d, "u.lab"), 100)
    >>> back.id, back.phones == utt.phones, back.words == utt.words
    ('u', True, True)
    """
    return parse_htk(read_text(path), fps, id or Path(path).stem, str(path), n_frames=n_frames)
