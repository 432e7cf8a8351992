"""Festival-style guessed part of speech for the HTS labels' word fields (``d1``, ``e1``, ``f1``).

A closed list of function words in eight classes; every other word is ``content``. Content words carry the
labels' accents (:mod:`common.labels.hts`) and the content-word counts ``e5``-``e8``.
"""

from __future__ import annotations

_GPOS = {
    "det": "a an the this that these those some any no every each",
    "in": "of in on at by for with from into onto upon about above across after against along among around "
          "before behind below beneath beside between beyond during except inside near off out outside over "
          "since through throughout till toward towards under underneath until up within without",
    "to": "to",
    "md": "can could may might must shall should will would",
    "cc": "and but or nor yet so",
    "wp": "who whom whose what which when where why how",
    "pps": "i me my mine you your yours he him his she her hers it its we us our ours they them their theirs",
    "aux": "am is are was were be been being have has had do does did",
}
_POS_OF = {w: pos for pos, words in _GPOS.items() for w in words.split()}
POS_CLASSES = tuple(_GPOS)
"""The function-word classes :func:`guess_pos` gives (besides ``content``), in order."""


def guess_pos(word: str) -> str:
    """Festival-style guessed part of speech: a function-word class from a closed list, else ``content``.

    Parameters
    ----------
    word : str
        Any case.

    Returns
    -------
    str
        One of :data:`POS_CLASSES`, or ``"content"``.

    Examples
    --------
    >>> guess_pos("The"), guess_pos("coins")
    ('det', 'content')
    """
    return _POS_OF.get(word.lower(), "content")
