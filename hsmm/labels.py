"""The HSMM's featurizer: utterances -> full-context unit sequences, with the questions about them.

``ContextLabels(units=...)`` is to the HSMM what :class:`common.features.linguistic.LinguisticFeatures` is to the deep
mappers, with the same ``units`` (phonemes, static visemes, dynamic visemes, or phonemes with either), so
``Pipeline([("features", ContextLabels(units="ph")), ("model", HSMMRegressor())])`` is HMM_PH and
``GridSearchCV(..., {"features__units": ["ph", "sv"]})`` searches the HSMM's units as it does the others'.
``fit`` learns the unit inventory (the static viseme map, the dynamic visemes seen in training) and from it
the question set (:func:`hsmm.context.default_questions`, or a user's HTS question file for phones);
``transform`` gives one :class:`UnitSequence` per utterance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from common.errors import VsynthError
from common.units import unit_inventories
from common.labels.hts_questions import Question, read_questions
from common.persist import Persistent

from .context import default_questions, kinds, layout, unit_contexts


@dataclass
class UnitSequence:
    """The full-context units of one utterance; its length (``len``) is its number of frames.

    Parameters
    ----------
    id, fps, n_frames, labels, starts, ends, contexts, layout, questions
        The attributes below, in this order.

    Attributes
    ----------
    id : str
    fps : float
    n_frames : int
    labels : list of str
        Each unit's name (its monophone model).
    starts, ends : int arrays
        Each unit's frames ``[start, end)`` at ``fps``.
    contexts : list of dict
        Each unit's context fields (:mod:`hsmm.context`).
    layout : tuple
        How the fields are laid out as a label string.
    questions : tuple of Question
        The questions the trees may ask (shared by the sequences of one featurizer).

    Examples
    --------
    >>> import numpy as np
    >>> seq = UnitSequence("u", 25.0, 6, ["sil"], np.array([0]), np.array([6]), [{}], (), ())
    >>> len(seq), seq.labels
    (6, ['sil'])
    """

    id: str
    fps: float
    n_frames: int
    labels: list
    starts: np.ndarray
    ends: np.ndarray
    contexts: list
    layout: tuple
    questions: tuple

    def __len__(self) -> int:
        return self.n_frames


class ContextLabels(Persistent, TransformerMixin, BaseEstimator):
    """Utterances -> :class:`UnitSequence` (see the module docstring).

    Parameters
    ----------
    units : {"ph", "sv", "dv", "ph+sv", "ph+dv"}
    viseme_map : VisemeMap or None
        Static viseme map (default: the 24-class map of :mod:`common.phones`).
    question_file : str or None
        An HTS question file for the phone part; None: vsynth's own questions.

    Attributes
    ----------
    inventories_ : dict
        Unit type -> tuple of unit labels.
    questions_ : list of Question
    layout_ : tuple

    Examples
    --------
    >>> from common.examples import toy_data
    >>> utts, _ = toy_data()
    >>> seq = ContextLabels().fit(utts).transform(utts[:1])[0]
    >>> seq.labels[:3], len(seq.contexts) == len(seq.labels), seq.n_frames == utts[0].n_frames
    (['sil', 'dh', 'ah'], True, True)
    """

    def __init__(self, units: str = "ph", viseme_map=None, question_file: str | None = None):
        self.units = units
        self.viseme_map = viseme_map
        self.question_file = question_file

    def fit(self, X, y=None):
        """Learn the unit inventory of ``X`` and the question set.

        Parameters
        ----------
        X : list of Utterance
        y : ignored

        Returns
        -------
        ContextLabels
            ``self``.

        Raises
        ------
        VsynthError
            If ``question_file`` is given for units without phones, or ``units`` is not one of the five.
        """
        k = kinds(self.units)
        if self.question_file and k[0] != "ph":
            raise VsynthError(f"question_file holds questions about phones; units={self.units!r} has none")
        self.inventories_ = unit_inventories(k, X, self.viseme_map)
        phone_qs = read_questions(self.question_file) if self.question_file else None
        self.layout_ = layout(self.units)
        self.questions_ = default_questions(self.units, self.inventories_, phone_qs)
        return self

    def transform(self, X) -> list[UnitSequence]:
        """The full-context unit sequence of each utterance.

        Parameters
        ----------
        X : list of Utterance

        Returns
        -------
        list of UnitSequence
            One per utterance, all sharing ``questions_``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            If the featurizer is not fitted.
        """
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "questions_", msg="ContextLabels is not fitted: call fit() first")
        qs = tuple(self.questions_)
        out = []
        for u in X:
            tier, ctx = unit_contexts(u, self.units, self.viseme_map)
            out.append(UnitSequence(u.id, float(u.fps), u.n_frames, [iv.label for iv in tier],
                                    np.array([iv.start for iv in tier], dtype=np.int64),
                                    np.array([iv.end for iv in tier], dtype=np.int64), ctx, self.layout_, qs))
        return out

    def _get_state(self) -> dict:
        return {"inventories": {k: list(v) for k, v in self.inventories_.items()},
                "questions": [[q.name, list(q.patterns)] for q in self.questions_]}

    def _set_state(self, st: dict) -> None:
        self.inventories_ = {k: tuple(v) for k, v in st["inventories"].items()}
        self.layout_ = layout(self.units)
        self.questions_ = [Question(n, tuple(p)) for n, p in st["questions"]]
