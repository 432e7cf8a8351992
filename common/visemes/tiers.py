"""Viseme tiers of an utterance that need nothing learnt: the static visemes of its phones, and how many phones
an interval of frames spans (what the features say of a dynamic viseme). NumPy only, so the features'
inference can run without scikit-learn."""

from __future__ import annotations

import numpy as np

from common.labels import Interval


def static_viseme_tier(utt, viseme_map) -> tuple[Interval, ...]:
    """Static visemes of an utterance's phones: one unit per phone, its viseme class, so neighbouring phones
    of one class stay two units (the paper, Section 4.1.2: for static visemes the number of phonemes in the
    viseme "is always 1").

    Parameters
    ----------
    utt : Utterance
    viseme_map : callable
        Phone label -> viseme name, e.g. :data:`common.phones.DEFAULT_VISEME_MAP`.

    Returns
    -------
    tuple of Interval

    Examples
    --------
    >>> from common.labels import Interval, Utterance
    >>> from common.phones import DEFAULT_VISEME_MAP
    >>> utt = Utterance.from_alignment("u", 25, [Interval("ebb", 1, 5)], [Interval("sil", 0, 1),
    ...     Interval("eh", 1, 3, 1), Interval("b", 3, 4), Interval("b", 4, 5), Interval("sil", 5, 6)])
    >>> [(v.label, v.start, v.end) for v in static_viseme_tier(utt, DEFAULT_VISEME_MAP)]
    [('V_sil', 0, 1), ('V_eh', 1, 3), ('V_pbm', 3, 4), ('V_pbm', 4, 5), ('V_sil', 5, 6)]
    """
    return tuple(Interval(viseme_map(p.label), p.start, p.end) for p in utt.phones)


def phones_spanned(utt, starts, ends) -> np.ndarray:
    """For intervals ``[starts, ends)`` of frames, how many of the utterance's phones each overlaps.

    Parameters
    ----------
    utt : Utterance
        Its phones in time order, not overlapping.
    starts, ends : int arrays ``(n_intervals,)``
        The intervals' first frames and their ends (exclusive).

    Returns
    -------
    int array ``(n_intervals,)``
        For each interval, the number of phones that start before its end and end after its start.

    Examples
    --------
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u", 25, [Interval("hi", 2, 6)],
    ...     [Interval("sil", 0, 2), Interval("hh", 2, 3), Interval("ay", 3, 6, 1), Interval("sil", 6, 8)])
    >>> phones_spanned(utt, [0, 2], [3, 8]).tolist()
    [2, 3]
    """
    pstarts = np.array([p.start for p in utt.phones])
    pends = np.array([p.end for p in utt.phones])
    return (np.searchsorted(pstarts, np.asarray(ends), side="left")
            - np.searchsorted(pends, np.asarray(starts), side="right"))
