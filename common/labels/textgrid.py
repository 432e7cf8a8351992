"""Praat TextGrid files (long and short text formats, UTF-8 or UTF-16), as the Montreal Forced Aligner
writes them: a ``words`` and a ``phones`` interval tier, silence as empty intervals.

Reading is token based, as Praat's own reader is: quoted strings, numbers and ``<exists>`` in order,
with the ``name =`` keys and ``[n]`` indices of the long format skipped, so both layouts parse alike.
We write the long format: tiers ``words`` (empty text in pauses), ``phones`` (CMUdict symbols with stress,
``sil`` and ``sp`` for pauses) and, where the utterance has them, ``visemes`` and ``dvs``.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field

from ..errors import LabelFormatError
from ..phones import is_vowel
from .build import read_text, utterance_from_times
from .model import Utterance

_TOKEN = re.compile(r'"((?:[^"]|"")*)"|\[\s*\d*\s*\]|[A-Za-z_]+\s*\?|(<exists>|<absent>)'
                    r'|(-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(?![\w.])')


@dataclass
class Tier:
    """One tier: ``intervals`` holds ``(xmin, xmax, text, line)``; a point tier holds ``(t, t, mark, line)``.

    Parameters
    ----------
    name : str
    kind : str
        ``"IntervalTier"`` or ``"TextTier"`` (a point tier).
    xmin, xmax : float
        The tier's span in seconds.
    intervals : list of (float, float, str, int)
        ``line`` is the line of the file the interval starts on.

    Examples
    --------
    >>> Tier("words", "IntervalTier", 0.0, 1.0, [(0.0, 1.0, "hi", 12)]).intervals[0][2]
    'hi'
    """

    name: str
    kind: str
    xmin: float
    xmax: float
    intervals: list = field(default_factory=list)


@dataclass
class TextGrid:
    """A parsed TextGrid file.

    Parameters
    ----------
    xmin, xmax : float
        The file's span in seconds.
    tiers : list of Tier
        In the file's order.

    Examples
    --------
    >>> tg = TextGrid(0.0, 1.0, [Tier("Words", "IntervalTier", 0.0, 1.0), Tier("phones", "IntervalTier", 0.0, 1.0)])
    >>> tg.tier("word", "words").name, tg.tier("visemes")
    ('Words', None)
    """

    xmin: float
    xmax: float
    tiers: list[Tier]

    def tier(self, *names: str) -> Tier | None:
        """The first tier whose name (case-insensitive) is one of ``names``, tried in order.

        Parameters
        ----------
        *names : str
            Lower-case names.

        Returns
        -------
        Tier or None
            None when no tier has any of the names.
        """
        for n in names:
            for t in self.tiers:
                if t.name.lower() == n:
                    return t
        return None


def parse_textgrid(text: str, where: str = "<string>") -> TextGrid:
    """Parse TextGrid text (long or short format); errors name ``where`` and the line.

    Parameters
    ----------
    text : str
        The file's text.
    where : str
        The file, for messages.

    Returns
    -------
    TextGrid
        Interval and point tiers as read; no check that intervals are contiguous (that is
        :func:`textgrid_to_utterance`'s).

    Raises
    ------
    LabelFormatError
        If the text is not a TextGrid, ends early, or holds a token of the wrong kind.

    Examples
    --------
    >>> tg = parse_textgrid('''File type = "ooTextFile"  Object class = "TextGrid"
    ... 0 1 <exists> 1 "IntervalTier" "words" 0 1 2  0 0.4 ""  0.4 1 "hi"''')   # the short format
    >>> tg.tiers[0].name, tg.tiers[0].intervals
    ('words', [(0.0, 0.4, '', 2), (0.4, 1.0, 'hi', 2)])
    """
    tokens: list[tuple[object, int]] = []
    newlines = [m.start() for m in re.finditer("\n", text)]
    for m in _TOKEN.finditer(text):
        if m.group(1) is None and m.group(2) is None and m.group(3) is None:
            continue  # a "[n]" index or a "tiers?" key
        lineno = bisect.bisect_left(newlines, m.start()) + 1
        if m.group(1) is not None:
            tokens.append((m.group(1).replace('""', '"'), lineno))
        elif m.group(2) is not None:
            tokens.append((m.group(2), lineno))
        else:
            tokens.append((float(m.group(3)), lineno))
    pos = 0

    def take(kind, what):
        nonlocal pos
        if pos >= len(tokens):
            last = tokens[-1][1] if tokens else 1
            raise LabelFormatError(f"file ends early: expected {what}", where, last)
        value, line = tokens[pos]
        if kind is float and not isinstance(value, float):
            raise LabelFormatError(f"expected {what} (a number), found {value!r}", where, line)
        if kind is str and not isinstance(value, str):
            raise LabelFormatError(f"expected {what} (a quoted string), found {value!r}", where, line)
        pos += 1
        return value, line

    if not tokens or tokens[0][0] != "ooTextFile":
        raise LabelFormatError('not a TextGrid: expected File type = "ooTextFile" at the start', where, 1)
    head, line = take(str, '"ooTextFile"')
    if head != "ooTextFile":
        raise LabelFormatError(f'not a TextGrid: expected File type = "ooTextFile", found {head!r}', where, line)
    cls, line = take(str, '"TextGrid"')
    if cls != "TextGrid":
        raise LabelFormatError(f'not a TextGrid: object class is {cls!r}', where, line)
    xmin, _ = take(float, "xmin")
    xmax, _ = take(float, "xmax")
    flag, line = take(str, "<exists>")
    if flag == "<absent>":
        return TextGrid(xmin, xmax, [])
    if flag != "<exists>":
        raise LabelFormatError(f"expected <exists>, found {flag!r}", where, line)
    n_tiers, line = take(float, "the number of tiers")
    if n_tiers != int(n_tiers) or n_tiers < 0:
        raise LabelFormatError(f"number of tiers {n_tiers} is not a count", where, line)
    tiers = []
    for _ in range(int(n_tiers)):
        kind, line = take(str, "tier class")
        if kind not in ("IntervalTier", "TextTier"):
            raise LabelFormatError(f"unknown tier class {kind!r}", where, line)
        name, _ = take(str, "tier name")
        t0, _ = take(float, "tier xmin")
        t1, _ = take(float, "tier xmax")
        n, line = take(float, "the number of intervals")
        if n != int(n) or n < 0 or n > len(tokens):
            raise LabelFormatError(f"interval count {n} is not a valid count", where, line)
        tier = Tier(name, kind, t0, t1)
        for _ in range(int(n)):
            if kind == "IntervalTier":
                a, line = take(float, "interval xmin")
                b, _ = take(float, "interval xmax")
                lab, _ = take(str, "interval text")
                if b < a:
                    raise LabelFormatError(f"interval ends ({b}) before it starts ({a})", where, line)
                tier.intervals.append((a, b, lab, line))
            else:
                a, line = take(float, "point time")
                lab, _ = take(str, "point mark")
                tier.intervals.append((a, a, lab, line))
        tiers.append(tier)
    return TextGrid(xmin, xmax, tiers)


def read_textgrid(path) -> TextGrid:
    """:func:`parse_textgrid` of the file at ``path`` (UTF-8 or UTF-16).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    TextGrid

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = pathlib.Path(d, "a.TextGrid")
    ...     _ = p.write_text('"ooTextFile" "TextGrid" 0 1 <exists> 1 "IntervalTier" "phones" 0 1 1 0 1 "sil"')
    ...     [t.name for t in read_textgrid(p).tiers]
    ['phones']
    """
    return parse_textgrid(read_text(path), str(path))


def load_textgrid(path, fps: float, id: str | None = None, text: str = "",
                  n_frames: int | None = None) -> Utterance:
    """Read a TextGrid with ``words`` and ``phones`` tiers into an :class:`Utterance` at ``fps``.

    Parameters
    ----------
    path : str or Path
    fps : float
        Frame rate of the utterance's grid.
    id : str, optional
        Defaults to the file's stem.
    text, n_frames
        As :func:`textgrid_to_utterance`.

    Returns
    -------
    Utterance

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> utt = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_textgrid(utt, pathlib.Path(d, "u.TextGrid"))
    ...     back = load_textgrid(pathlib.Path(d, "u.TextGrid"), 100)
    >>> back.phones == utt.phones, back.words == utt.words, back.text
    (True, True, 'hi')
    """
    from pathlib import Path

    tg = read_textgrid(path)
    return textgrid_to_utterance(tg, fps, id or Path(path).stem, str(path), text=text, n_frames=n_frames)


def textgrid_to_utterance(tg: TextGrid, fps: float, id: str, where: str, text: str = "",
                          n_frames: int | None = None) -> Utterance:
    """A parsed TextGrid -> :class:`Utterance`, from its ``phones`` (or ``phone``) and ``words`` (or ``word``)
    tiers, with ``visemes`` and ``dvs`` tiers where it has them.

    Parameters
    ----------
    tg : TextGrid
    fps : float
        Frame rate of the utterance's grid.
    id : str
    where : str
        The file, for messages.
    text : str
        The transcript; defaults to the non-empty words joined by spaces.
    n_frames : int, optional
        Force the last boundary to this frame (e.g. the video's length).

    Returns
    -------
    Utterance
        Built by :func:`~common.labels.utterance_from_times` (pauses by :data:`~common.labels.PAUSE_LABELS`).

    Raises
    ------
    LabelFormatError
        If either tier is missing, or the tiers do not make an utterance.

    Examples
    --------
    >>> tg = TextGrid(0, 0.3, [Tier("words", "IntervalTier", 0, 0.3, [(0, 0.1, "", 1), (0.1, 0.3, "hi", 2)]),
    ...                        Tier("phones", "IntervalTier", 0, 0.3, [(0, 0.1, "", 3), (0.1, 0.2, "HH", 4),
    ...                                                                (0.2, 0.3, "AY1", 5)])])
    >>> utt = textgrid_to_utterance(tg, 100, "u", "<example>")
    >>> [(p.label, p.start, p.stress) for p in utt.phones], utt.text
    ([('sil', 0, None), ('hh', 10, None), ('ay', 20, 1)], 'hi')
    """
    phones = tg.tier("phones", "phone")
    words = tg.tier("words", "word")
    if phones is None or words is None:
        raise LabelFormatError(f"needs tiers 'words' and 'phones', found {[t.name for t in tg.tiers]}", where)
    extra = {}
    for name in ("visemes", "dvs"):
        t = tg.tier(name)
        if t is not None:
            extra[name] = t.intervals
    if not text:
        text = " ".join(iv[2].strip() for iv in words.intervals if iv[2].strip())
    return utterance_from_times(id, fps, phones.intervals, words.intervals, where, text=text,
                                n_frames=n_frames, extra_tiers=extra)


def _q(s: str) -> str:
    return '"' + s.replace('"', '""') + '"'


def format_textgrid(utt: Utterance) -> str:
    """The utterance as a long-format TextGrid.

    Parameters
    ----------
    utt : Utterance

    Returns
    -------
    str
        Tiers ``words`` (empty text in pauses), ``phones`` (upper case, vowels with their stress digit;
        ``sil``, ``sp``), then ``visemes`` and ``dvs`` where ``utt`` has them; times are ``repr`` of seconds.

    Examples
    --------
    >>> from common.labels import Interval as I, Utterance
    >>> utt = Utterance.from_alignment("u", 100, [I("hi", 1, 3)], [I("sil", 0, 1), I("hh", 1, 2), I("ay", 2, 3, 1)])
    >>> [line.strip() for line in format_textgrid(utt).splitlines() if "text =" in line]
    ['text = ""', 'text = "hi"', 'text = "sil"', 'text = "HH"', 'text = "AY1"']
    """
    sec = lambda f: repr(f / utt.fps)  # noqa: E731 - exact round trip through repr
    total = sec(utt.n_frames)
    tiers = []
    word_iv, t = [], 0
    for w in utt.words:
        if w.start > t:
            word_iv.append((t, w.start, ""))
        word_iv.append((w.start, w.end, w.label))
        t = w.end
    if t < utt.n_frames:
        word_iv.append((t, utt.n_frames, ""))
    tiers.append(("words", word_iv))
    tiers.append(("phones", [(p.start, p.end, p.label.upper() + (str(p.stress) if is_vowel(p.label) else "")
                              if p.label not in ("sil", "sp") else p.label) for p in utt.phones]))
    for name in ("visemes", "dvs"):
        tier = getattr(utt, name)
        if tier is not None:
            tiers.append((name, [(iv.start, iv.end, iv.label) for iv in tier]))
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {total}",
           "tiers? <exists>", f"size = {len(tiers)}", "item []:"]
    for k, (name, ivs) in enumerate(tiers, 1):
        out += [f"    item [{k}]:", '        class = "IntervalTier"', f"        name = {_q(name)}",
                "        xmin = 0", f"        xmax = {total}", f"        intervals: size = {len(ivs)}"]
        for j, (a, b, lab) in enumerate(ivs, 1):
            out += [f"        intervals [{j}]:", f"            xmin = {sec(a)}", f"            xmax = {sec(b)}",
                    f"            text = {_q(lab)}"]
    return "\n".join(out) + "\n"


def write_textgrid(utt: Utterance, path) -> None:
    """Write :func:`format_textgrid` of ``utt`` to ``path`` (UTF-8), through a temporary file renamed into place.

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
    ...     write_textgrid(utt, pathlib.Path(d, "tg", "u.TextGrid"))
    ...     tg = read_textgrid(pathlib.Path(d, "tg", "u.TextGrid"))
    >>> [(t.name, [iv[2] for iv in t.intervals]) for t in tg.tiers]
    [('words', ['', 'hi']), ('phones', ['sil', 'HH', 'AY1'])]

    :func:`load_textgrid` reads it back as an :class:`Utterance`.
    """
    from .io import atomic_write_text

    atomic_write_text(path, format_textgrid(utt))
