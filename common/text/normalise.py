"""Text normalisation: raw text -> phrases of speakable words.

What it does, in order:

1. Unicode: NFKC (full-width digits and ligatures become ASCII), accents stripped (``café`` -> ``cafe``),
   a few letters transliterated (``ß æ œ ø ł``), typographic quotes and dashes made plain, control and
   format characters (tabs, zero-width spaces, ...) read as spaces.
2. Tokens: currency amounts (``$3.50`` -> three dollars and fifty cents; ``£ € ¥`` too), percentages,
   ordinals (``21st``), decades (``1990s``), years (a bare integer 1100-2099 without thousands separators is
   read as a year: ``1999`` -> nineteen ninety nine), times (``10:30``), decimals, negative numbers,
   cardinals up to 10^15 - 1 (longer digit strings are read digit by digit), numeric ranges (``1990-1995``
   -> ... to ...), common abbreviations (``Dr. Mr. Mrs. St. etc. e.g. a.m.`` ... see :data:`ABBREVIATIONS`),
   dotted initialisms (``U.S.A.`` is spelled), symbols ``& + = @ %``.
3. Words: lower-cased; apostrophes inside words kept (``don't``, ``john's``: the lexicon knows
   contractions and possessives); hyphens split compounds (``well-known`` -> well known).
4. Phrases: ``, ; : ( ) [ ] — –`` end a minor phrase, ``. ! ? …`` end a sentence (a major phrase); the
   text's end is always a major break.

Documented results for odd input: characters that cannot be spoken (emoji, symbols, letters of other
scripts) are dropped with one :class:`~common.errors.FrontendWarning` that lists them with their offsets;
text that is empty, only whitespace, or left with no speakable word raises
:class:`~common.errors.FrontendError`. Length is not limited: the work is linear in the text.
"""

from __future__ import annotations

import re
import unicodedata
import warnings
from dataclasses import dataclass, field

from common.errors import FrontendError, FrontendWarning
from common.text import numbers

MINOR_BREAK = 1
MAJOR_BREAK = 2


@dataclass(frozen=True)
class Word:
    """One speakable word.

    Parameters
    ----------
    text : str
        Lower-case letters and inner apostrophes, e.g. ``"don't"``.
    spell : bool
        Read letter by letter (initialisms such as ``U.S.A.``).
    caps : bool
        Written in capitals in the source (the front end spells unknown capitalised words).
    offset : int
        Offset of the source token in the (Unicode-normalised) text.

    Attributes
    ----------
    text, spell, caps, offset
        The parameters (the dataclass is frozen).

    Examples
    --------
    >>> normalise("The BBC.")[0].words[1]
    Word(text='bbc', spell=False, caps=True, offset=4)
    """

    text: str
    spell: bool = False
    caps: bool = False
    offset: int = 0


@dataclass
class Phrase:
    """A run of words ended by a break (:data:`MINOR_BREAK` or :data:`MAJOR_BREAK`).

    Parameters
    ----------
    words : list of Word
    break_after : int
        :data:`MINOR_BREAK` or :data:`MAJOR_BREAK` (the default).

    Attributes
    ----------
    words, break_after
        The parameters.

    Examples
    --------
    >>> [([w.text for w in p.words], p.break_after) for p in normalise("Yes, no.")]
    [(['yes'], 1), (['no'], 2)]
    """

    words: list[Word] = field(default_factory=list)
    break_after: int = MAJOR_BREAK


ABBREVIATIONS = {
    "mr": "mister", "mrs": "missus", "ms": "miz", "dr": "doctor", "prof": "professor", "jr": "junior",
    "sr": "senior", "st": "saint", "mt": "mount", "ave": "avenue", "rd": "road", "blvd": "boulevard",
    "etc": "et cetera", "vs": "versus", "approx": "approximately", "dept": "department", "govt": "government",
    "inc": "incorporated", "ltd": "limited", "co": "company", "corp": "corporation", "no": "number",
    "jan": "january", "feb": "february", "mar": "march", "apr": "april", "jun": "june", "jul": "july",
    "aug": "august", "sep": "september", "sept": "september", "oct": "october", "nov": "november",
    "dec": "december", "mon": "monday", "tue": "tuesday", "wed": "wednesday", "thu": "thursday",
    "fri": "friday", "sat": "saturday", "sun": "sunday", "km": "kilometres", "kg": "kilograms",
    "cm": "centimetres", "mm": "millimetres", "ft": "feet", "lb": "pounds", "lbs": "pounds", "oz": "ounces",
}
"""Abbreviations written with a final period (``Dr.``); the period then ends no sentence. ``No.`` is
"number" only before a digit, ``St.`` is "street" after a capitalised word and "saint" otherwise."""
_DOTTED = {"e.g.": "for example", "i.e.": "that is", "a.m.": "a m", "p.m.": "p m"}
_SYMBOLS = {"&": "and", "+": "plus", "=": "equals", "@": "at"}
_TRANSLIT = str.maketrans({"ß": "ss", "æ": "ae", "Æ": "AE", "œ": "oe", "Œ": "OE", "ø": "o", "Ø": "O",
                           "ł": "l", "Ł": "L", "đ": "d", "Đ": "D", "ð": "th", "þ": "th", "ı": "i",
                           "‘": "'", "’": "'", "ʼ": "'", "`": "'", "´": "'", "“": '"', "”": '"',
                           "–": " — ", "‐": "-", "‑": "-", "−": "-"})

_TOKEN = re.compile(r"""
    (?P<currency>[$£€¥]\s?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?)
  | (?P<time>\b\d{1,2}:\d{2}\b)
  | (?P<range>\d+(?:\.\d+)?-\d+(?:\.\d+)?)
  | (?P<number>-?(?:(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?|\.\d+)(?P<suffix>st|nd|rd|th|'?s|%)?)
  | (?P<dotted>(?:[A-Za-z]\.){2,})
  | (?P<word>[A-Za-z]+(?:'[A-Za-z]+)*'?\.?)
  | (?P<minor>[,;:()\[\]{}—]|--+)
  | (?P<major>[.!?…]+)
  | (?P<symbol>[&+=@])
  | (?P<ignored>["'\-_/\\*~^|<>#])
  | (?P<space>\s+)
""", re.VERBOSE)


def clean_unicode(text: str) -> str:
    """Step 1 of the module docstring: one string of ASCII letters, digits, punctuation and spaces, except
    for characters that cannot be spoken, which are left for the tokeniser to report.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        NFKC, transliterated, accents stripped; control, format and separator characters each one space.

    Examples
    --------
    >>> clean_unicode("Café\\tstraße – “naïve”")
    'Cafe strasse  —  "naive"'
    """
    text = unicodedata.normalize("NFKC", text).translate(_TRANSLIT)
    out = []
    for ch in unicodedata.normalize("NFKD", text):
        cat = unicodedata.category(ch)
        if cat == "Mn":
            continue
        if cat in ("Cc", "Cf", "Zl", "Zp", "Zs"):
            out.append(" ")
        else:
            out.append(ch)
    return "".join(out)


def _ordinal_or_plain(body: str, suffix: str) -> list[str]:
    value = int(body.replace(",", "")) if "." not in body else None
    if suffix in ("st", "nd", "rd", "th") and value is not None:
        return numbers.ordinal(value)
    if suffix == "%":
        return numbers.decimal(body.replace(",", "")) + ["percent"]
    if suffix in ("s", "'s") and value is not None:
        return numbers.plural(_integer_words(body))
    return numbers.decimal(body.replace(",", "")) if "." in body else _integer_words(body)


def _integer_words(body: str) -> list[str]:
    if "," not in body and len(body) == 4 and 1100 <= int(body) <= 2099:
        return numbers.year(int(body))
    if "," not in body and len(body) > 1 and body.startswith("0"):
        return numbers.digits(body)
    return numbers.cardinal(int(body.replace(",", "")))


def _number_words(body: str) -> list[str]:
    negative = body.startswith("-")
    body = body.lstrip("-")
    words = numbers.decimal(body.replace(",", "")) if "." in body else _integer_words(body)
    return (["minus"] if negative else []) + words


def normalise(text: str) -> list[Phrase]:
    """Turn ``text`` into phrases of speakable :class:`Word` objects (see the module docstring).

    Parameters
    ----------
    text : str

    Returns
    -------
    list of Phrase
        At least one, none empty; the last ends with :data:`MAJOR_BREAK`.

    Raises
    ------
    FrontendError
        If ``text`` is not a string, is empty, or holds no speakable word.

    Warns
    -----
    FrontendWarning
        Once, listing (up to ten of) the characters dropped as unspeakable, with their offsets.

    Examples
    --------
    >>> phrases = normalise("Dr. Smith paid $3.50 at 10:30, in 1999. U.S.A.!")
    >>> [([w.text for w in p.words], p.break_after) for p in phrases]    # doctest: +NORMALIZE_WHITESPACE
    [(['doctor', 'smith', 'paid', 'three', 'dollars', 'and', 'fifty', 'cents', 'at', 'ten', 'thirty'], 1),
     (['in', 'nineteen', 'ninety', 'nine'], 2), (['u', 's', 'a'], 2)]
    >>> phrases[-1].words[0].spell
    True
    """
    if not isinstance(text, str):
        raise FrontendError(f"text must be a str, got {type(text).__name__}")
    if not text.strip():
        raise FrontendError("text is empty: give at least one word to speak")
    clean = clean_unicode(text)
    phrases: list[Phrase] = [Phrase()]
    dropped: list[tuple[int, str]] = []
    tokens = list(_TOKEN.finditer(clean))

    def add(words, offset, spell=False, caps=False):
        for w in words:
            phrases[-1].words.append(Word(w, spell=spell, caps=caps, offset=offset))

    def brk(kind):
        if phrases[-1].words:
            phrases[-1].break_after = kind
            phrases.append(Phrase())
        elif kind > phrases[-1].break_after and len(phrases) > 1:
            phrases[-2].break_after = kind

    pos = 0
    for i, m in enumerate(tokens):
        if m.start() > pos:
            dropped.extend((j, clean[j]) for j in range(pos, m.start()))
        pos = m.end()
        kind, tok, off = m.lastgroup, m.group(), m.start()
        if kind == "suffix":
            kind = "number"
        if kind == "currency":
            add(numbers.currency(tok[0], tok[1:].strip()), off)
        elif kind == "time":
            hours, minutes = (int(x) for x in tok.split(":"))
            words = numbers.cardinal(hours)
            if minutes:
                words += (["oh"] if minutes < 10 else []) + numbers.cardinal(minutes)
            add(words, off)
        elif kind == "range":
            lo, hi = tok.split("-")
            add(_number_words(lo) + ["to"] + _number_words(hi), off)
        elif kind == "number":
            suffix = m.group("suffix") or ""
            body = tok[: len(tok) - len(suffix)] if suffix else tok
            if body.startswith("-") and off > 0 and not clean[off - 1].isspace():
                body = body[1:]  # "pages 3 -4" keeps the minus, "x-4" is a hyphen
            add(_number_words(body) if not suffix else
                (["minus"] if body.startswith("-") else []) + _ordinal_or_plain(body.lstrip("-"), suffix), off)
        elif kind == "dotted":
            low = tok.lower()
            if low in _DOTTED:
                add(_DOTTED[low].split(), off, spell=len(_DOTTED[low]) == 3)
            else:
                add([c for c in low if c.isalpha()], off, spell=True, caps=True)
        elif kind == "word":
            _add_word(tok, off, tokens, i, clean, add, brk)
        elif kind == "minor":
            brk(MINOR_BREAK)
        elif kind == "major":
            brk(MAJOR_BREAK)
        elif kind == "symbol":
            add([_SYMBOLS[tok]], off)
    if pos < len(clean):
        dropped.extend((j, clean[j]) for j in range(pos, len(clean)))
    if not phrases[-1].words:
        phrases.pop()
    if phrases:
        phrases[-1].break_after = MAJOR_BREAK
    if dropped:
        shown = ", ".join(f"{c!r} at {j}" for j, c in dropped[:10])
        more = f" and {len(dropped) - 10} more" if len(dropped) > 10 else ""
        warnings.warn(f"dropped {len(dropped)} character(s) that cannot be spoken: {shown}{more}",
                      FrontendWarning, stacklevel=2)
    if not phrases:
        raise FrontendError(f"no speakable words in text {text[:60]!r}"
                            f"{'...' if len(text) > 60 else ''}: it holds only punctuation, symbols or "
                            f"characters outside the Latin alphabet")
    return phrases


def _add_word(tok, off, tokens, i, clean, add, brk):
    has_period = tok.endswith(".")
    core = tok[:-1] if has_period else tok
    core = core.strip("'")
    low = core.lower()
    if has_period and low in ABBREVIATIONS:
        nxt = tokens[i + 1 : i + 3]
        following = next((t for t in nxt if t.lastgroup != "space"), None)
        if low == "no" and not (following and following.lastgroup in ("number", "suffix")):
            add([low], off)
            brk(MAJOR_BREAK)
            return
        if low == "st":
            prev = clean[:off].rstrip().split(" ")[-1] if off else ""
            add(["street" if prev[:1].isupper() else "saint"], off)
            return
        add(ABBREVIATIONS[low].split(), off)
        if following is None:
            brk(MAJOR_BREAK)
        return
    if not low:
        if has_period:
            brk(MAJOR_BREAK)
        return
    caps = core.isupper() and len(core) > 1
    add([low], off, caps=caps)
    if has_period:
        brk(MAJOR_BREAK)
