"""Numbers as English words: cardinals, ordinals, years, decimals, currency amounts."""

from __future__ import annotations

_ONES = ("zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen "
         "sixteen seventeen eighteen nineteen").split()
_TENS = "_ _ twenty thirty forty fifty sixty seventy eighty ninety".split()
_SCALES = ((10**12, "trillion"), (10**9, "billion"), (10**6, "million"), (10**3, "thousand"))
_ORDINAL_IRREGULAR = {"one": "first", "two": "second", "three": "third", "five": "fifth", "eight": "eighth",
                      "nine": "ninth", "twelve": "twelfth"}
MAX_CARDINAL = 10**15 - 1
"""Larger integers are read digit by digit."""


def _below_thousand(n: int) -> list[str]:
    words: list[str] = []
    hundreds, rest = divmod(n, 100)
    if hundreds:
        words += [_ONES[hundreds], "hundred"]
    if rest >= 20:
        tens, ones = divmod(rest, 10)
        words.append(_TENS[tens])
        if ones:
            words.append(_ONES[ones])
    elif rest or not words:
        words.append(_ONES[rest])
    return words


def cardinal(n: int) -> list[str]:
    """``123`` -> ``["one", "hundred", "twenty", "three"]``; negatives start with ``"minus"``.

    Parameters
    ----------
    n : int
        Above :data:`MAX_CARDINAL` it is read digit by digit.

    Returns
    -------
    list of str

    Examples
    --------
    >>> cardinal(123), cardinal(-7), cardinal(2_000_019)
    (['one', 'hundred', 'twenty', 'three'], ['minus', 'seven'], ['two', 'million', 'nineteen'])
    """
    if n < 0:
        return ["minus"] + cardinal(-n)
    if n > MAX_CARDINAL:
        return digits(str(n))
    words: list[str] = []
    for value, name in _SCALES:
        if n >= value:
            count, n = divmod(n, value)
            words += _below_thousand(count) + [name]
    if n or not words:
        words += _below_thousand(n)
    return words


def ordinal(n: int) -> list[str]:
    """``21`` -> ``["twenty", "first"]``: :func:`cardinal` with its last word made ordinal.

    Parameters
    ----------
    n : int

    Returns
    -------
    list of str

    Examples
    --------
    >>> ordinal(21), ordinal(12), ordinal(40)
    (['twenty', 'first'], ['twelfth'], ['fortieth'])
    """
    words = cardinal(n)
    last = words[-1]
    if last in _ORDINAL_IRREGULAR:
        words[-1] = _ORDINAL_IRREGULAR[last]
    elif last.endswith("y"):
        words[-1] = last[:-1] + "ieth"
    else:
        words[-1] = last + "th"
    return words


def digits(text: str) -> list[str]:
    """Read a string of digits one by one: ``"407"`` -> ``["four", "zero", "seven"]``.

    Parameters
    ----------
    text : str
        Characters that are not digits are skipped.

    Returns
    -------
    list of str

    Examples
    --------
    >>> digits("4-07")
    ['four', 'zero', 'seven']
    """
    return [_ONES[int(c)] for c in text if c.isdigit()]


def year(n: int) -> list[str]:
    """Read a year as English speakers do: 1999 -> nineteen ninety nine, 1905 -> nineteen oh five,
    1900 -> nineteen hundred, 2000 -> two thousand, 2007 -> two thousand seven, 2019 -> twenty nineteen.

    Parameters
    ----------
    n : int
        Outside 1000-9999 it is read as :func:`cardinal`.

    Returns
    -------
    list of str

    Examples
    --------
    >>> year(1905), year(2007), year(850)
    (['nineteen', 'oh', 'five'], ['two', 'thousand', 'seven'], ['eight', 'hundred', 'fifty'])
    """
    if not 1000 <= n <= 9999:
        return cardinal(n)
    century, rest = divmod(n, 100)
    if n % 1000 == 0 or (2000 <= n < 2010):
        return cardinal(n)
    if rest == 0:
        return cardinal(century) + ["hundred"]
    if rest < 10:
        return cardinal(century) + ["oh", _ONES[rest]]
    return cardinal(century) + cardinal(rest)


def plural(words: list[str]) -> list[str]:
    """The plural of a number word (for "1990s", "the 80s"): ninety -> nineties, six -> sixes.

    Parameters
    ----------
    words : list of str
        A number in words; only the last is made plural (the list is not changed).

    Returns
    -------
    list of str

    Examples
    --------
    >>> plural(year(1990)), plural(["six"])
    (['nineteen', 'nineties'], ['sixes'])
    """
    words = list(words)
    last = words[-1]
    if last.endswith("y"):
        words[-1] = last[:-1] + "ies"
    elif last.endswith(("s", "x")):
        words[-1] = last + "es"
    else:
        words[-1] = last + "s"
    return words


def decimal(text: str) -> list[str]:
    """``"3.14"`` -> three point one four; ``".5"`` -> zero point five.

    Parameters
    ----------
    text : str
        Digits with at most one ``.``; the part after it is read digit by digit.

    Returns
    -------
    list of str

    Examples
    --------
    >>> decimal("3.14"), decimal(".5")
    (['three', 'point', 'one', 'four'], ['zero', 'point', 'five'])
    """
    whole, _, frac = text.partition(".")
    words = cardinal(int(whole)) if whole else ["zero"]
    if frac:
        words += ["point"] + digits(frac)
    return words


_CURRENCIES = {"$": ("dollar", "dollars", "cent", "cents"), "£": ("pound", "pounds", "penny", "pence"),
               "€": ("euro", "euros", "cent", "cents"), "¥": ("yen", "yen", "sen", "sen")}
CURRENCY_SYMBOLS = "".join(_CURRENCIES)


def currency(symbol: str, amount: str) -> list[str]:
    """``("$", "3.50")`` -> three dollars and fifty cents; ``("£", "1")`` -> one pound.

    Two decimals are read as the currency's subunit (cents, pence, ...); any other number of decimals as a
    decimal number of units (``"2.5"`` -> two point five dollars).

    Parameters
    ----------
    symbol : str
        One of :data:`CURRENCY_SYMBOLS` (``$ £ € ¥``).
    amount : str
        Digits, optionally with thousands commas and a decimal part.

    Returns
    -------
    list of str

    Examples
    --------
    >>> currency("$", "3.50"), currency("£", "1"), currency("€", "1,000"), currency("$", "0.01")
    (['three', 'dollars', 'and', 'fifty', 'cents'], ['one', 'pound'], ['one', 'thousand', 'euros'], ['one', 'cent'])
    >>> currency("$", "0.00")
    ['zero', 'dollars']
    """
    one, many, sub_one, sub_many = _CURRENCIES[symbol]
    whole, _, frac = amount.replace(",", "").partition(".")
    units = int(whole) if whole else 0
    words: list[str] = []
    if units or not frac:
        words += cardinal(units) + [one if units == 1 else many]
    if frac:
        if len(frac) == 2:
            cents = int(frac)
            if cents:
                if words:
                    words.append("and")
                words += cardinal(cents) + [sub_one if cents == 1 else sub_many]
        else:
            words = decimal(f"{units}.{frac}") + [many]
    return words or cardinal(0) + [many]              # "$0.00": nothing before and no cents after
