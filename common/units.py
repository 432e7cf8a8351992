"""Speech unit types: which tiers of an utterance are a system's units, and their label inventories.

``ph`` phonemes, ``sv`` static visemes (one per phone, mapped by a :class:`~common.phones.VisemeMap`, unless
the corpus has its own tier), ``dv`` dynamic visemes (the ``dvs`` tier a :class:`~common.visemes.dynamic.DynamicVisemes`
labelling gives), and the combinations ``ph+sv`` / ``ph+dv``. The linguistic features
(:mod:`common.features.linguistic`) and the HSMM's context labels (:mod:`hsmm.context`) both read units through here.
"""

from __future__ import annotations

from common.visemes.tiers import static_viseme_tier

from .errors import VsynthError
from .phones import DEFAULT_VISEME_MAP, PHONES

UNITS = ("ph", "sv", "dv", "ph+sv", "ph+dv")
UNIT_VERSIONS = {"ph": 1, "sv": 2, "dv": 1}
"""What each unit type's units are, versioned: raised when a change makes models of that type stale (cached
models are keyed by it, see :func:`reports.experiments.report.model_key`). sv 2: one static viseme per phone (1 merged
neighbouring phones of one viseme class)."""


def unit_kinds(units: str) -> tuple[str, ...]:
    """The unit types of ``units`` (``"ph+dv"`` -> ``("ph", "dv")``), refused if it is not one of :data:`UNITS`.

    Parameters
    ----------
    units : str
        One of :data:`UNITS`.

    Returns
    -------
    tuple of str
        The unit types, primary first.

    Raises
    ------
    VsynthError
        For any other ``units``.

    Examples
    --------
    >>> unit_kinds("ph+dv")
    ('ph', 'dv')
    """
    if units not in UNITS:
        raise VsynthError(f"units must be one of {UNITS}, got {units!r}")
    return tuple(units.split("+"))



def unit_tier(utt, kind: str, viseme_map=None):
    """The intervals of one unit type of ``utt``: its phones, its static visemes (the corpus's own tier, else
    one per phone by ``viseme_map``) or its ``dvs`` tier.

    Parameters
    ----------
    utt : Utterance
    kind : {"ph", "sv", "dv"}
        ``"dv"`` on an utterance without a ``dvs`` tier raises :class:`VsynthError`.
    viseme_map : VisemeMap, optional
        Used for ``"sv"`` when ``utt`` has no ``visemes`` tier (default :data:`common.phones.DEFAULT_VISEME_MAP`).

    Returns
    -------
    tuple of Interval

    Examples
    --------
    >>> from common.text.frontend import FrontEnd
    >>> [iv.label for iv in unit_tier(FrontEnd(fps=25.0)("the cat", id="u0"), "sv")]
    ['V_sil', 'V_thdh', 'V_aa', 'V_kg', 'V_ae', 'V_td', 'V_sil']
    """
    if kind == "ph":
        return utt.phones
    if kind == "sv":
        return utt.visemes if utt.visemes is not None else static_viseme_tier(utt, viseme_map or DEFAULT_VISEME_MAP)
    if utt.dvs is None:
        raise VsynthError(f"utterance {utt.id}: has no dynamic-viseme tier; label it first (a DVLabeller step, or "
                          f"DynamicVisemes.label(utt, track))")
    return utt.dvs



def unit_inventories(kinds, X, viseme_map=None) -> dict[str, tuple[str, ...]]:
    """The label inventory of each unit type: the phone set, the viseme map's classes, or the dynamic visemes
    that occur in the utterances ``X``.

    Parameters
    ----------
    kinds : iterable of {"ph", "sv", "dv"}
    X : list of Utterance
        Read only for ``"dv"``: each must have a ``dvs`` tier (else :class:`VsynthError`).
    viseme_map : VisemeMap, optional
        The static visemes' classes (default :data:`common.phones.DEFAULT_VISEME_MAP`).

    Returns
    -------
    dict of str to tuple of str
        Unit type -> its labels (the dynamic visemes sorted).

    Examples
    --------
    >>> {k: len(v) for k, v in unit_inventories(("ph", "sv"), []).items()}
    {'ph': 41, 'sv': 24}
    """
    vmap = viseme_map or DEFAULT_VISEME_MAP
    return {kind: tuple(PHONES) if kind == "ph" else tuple(vmap.visemes) if kind == "sv" else
            tuple(sorted({iv.label for u in X for iv in unit_tier(u, "dv")})) for kind in kinds}
