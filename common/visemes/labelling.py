"""Dynamic-viseme labels inside estimators: the labelling step of the systems on dynamic visemes, and the
paper's Figure 6 (predicted dynamic visemes) as one estimator.

:class:`DVLabeller` is a transformer from utterances to utterances with a ``dvs`` tier. ``fit(X, y)`` learns
the dynamic-viseme inventory (:class:`~common.visemes.dynamic.DynamicVisemes`) from the training tracks ``y``, so
nothing of held-out data goes into it; the training utterances are labelled from ``y``; any other
utterance is labelled from its ``reference`` track (:attr:`common.labels.Utterance.reference`). For a corpus
utterance that is its real video's AAM track (:func:`common.corpus.cache.corpus_data` attaches it): the
paper's "reference" DV systems of Sections 6 and 7, which are told the DV labels of the video they are
measured on. So a reference-DV system is ``Pipeline([("dvs", DVLabeller()), ("features", ...), ("model",
...)])`` and its ``predict`` needs utterances that carry their reference tracks.

:class:`PredictedDVs` is the practical system of Figure 6 (``*_PH_DV_PRED``): ``first`` (a phoneme-only
system) synthesises an AAM track from the utterance, the track is segmented and labelled with dynamic
visemes, and ``second`` (a phoneme + DV system, trained on the reference DVs of the training data as the
paper trains it) maps phonemes and those DVs to the output. Both stages are fitted by its ``fit``; its
``predict`` needs only the utterances (text or audio timing), no video.
"""

from __future__ import annotations

from sklearn.base import BaseEstimator, TransformerMixin, clone

from common.errors import VsynthError
from common.estimator import SequenceRegressor, init_from, params_of
from common.persist import Persistent
from common.visemes.dynamic import DynamicVisemes

#: the inventory parameters a DVLabeller exposes, with :class:`~common.visemes.dynamic.DynamicVisemes`' defaults
_LABELLER_PARAMS = ("n_classes", "n_dims", "sigma", "distance", "random_state")


class DVLabeller(Persistent, TransformerMixin, BaseEstimator):
    """Label utterances with dynamic visemes from AAM tracks (see the module docstring).

    Parameters
    ----------
    n_classes, n_dims, sigma, distance, random_state :
        Those of :class:`~common.visemes.dynamic.DynamicVisemes`, with its defaults (V = 160, the paper's); the
        others of its parameters keep their defaults.

    Attributes
    ----------
    inventory_ : DynamicVisemes

    Examples
    --------
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data(n_dims=8)
    >>> labelled = DVLabeller(n_classes=4).fit_transform(utts, tracks)   # training utterances: from y
    >>> sorted({iv.label for iv in labelled[0].dvs}) <= ['dv000', 'dv001', 'dv002', 'dv003']
    True
    """

    __init__ = init_from(params_of(DynamicVisemes, _LABELLER_PARAMS))

    def _inventory(self) -> DynamicVisemes:
        return DynamicVisemes(**self.get_params())

    def fit(self, X, y=None):
        if y is None:
            raise VsynthError("DVLabeller.fit needs the training tracks y: the inventory is learnt from them")
        X, y = list(X), list(y)
        if len(X) != len(y):
            raise VsynthError(f"{len(X)} utterances but {len(y)} tracks")
        self.inventory_ = self._inventory().fit(y)
        return self

    def fit_transform(self, X, y=None, **fit_params):
        """Fit on the training tracks and label the training utterances from them."""
        self.fit(X, y)
        return [self.inventory_.label(u, t) for u, t in zip(X, y)]

    def transform(self, X):
        """Each utterance labelled from its ``reference`` track."""
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "inventory_", msg="DVLabeller is not fitted: call fit(utterances, tracks) first")
        out = []
        for u in X:
            if u.reference is None:
                raise VsynthError(f"utterance {u.id}: no reference track to read dynamic visemes from; systems on "
                                  f"reference DVs are given the DV labels of the real video (utterances from "
                                  f"common.corpus.cache.corpus_data carry them; or utt.with_reference(track)); to "
                                  f"speak new text use a phoneme system or a _PRED system")
            out.append(self.inventory_.label(u, u.reference))
        return out

    def _get_state(self) -> dict:
        return {"inventory": self.inventory_}

    def _set_state(self, state: dict) -> None:
        self.inventory_ = state["inventory"]


class PredictedDVs(SequenceRegressor):
    """Figure 6: phonemes -> AAM (``first``) -> dynamic visemes -> phonemes + DVs -> AAM (``second``).

    Parameters
    ----------
    first : estimator
        Utterances -> tracks, without dynamic visemes (e.g. DNN_PH's Pipeline).
    second : Pipeline
        A reference-DV system whose first step is a :class:`DVLabeller` (e.g. DNN_PH_DV's Pipeline); at
        prediction it labels the first stage's track.

    Attributes
    ----------
    first_, second_ : the fitted stages

    Examples
    --------
    >>> from sklearn.pipeline import Pipeline
    >>> from common.examples import toy_data
    >>> from common.features.linguistic import LinguisticFeatures
    >>> from common.framewise import FramewiseRidge
    >>> utts, tracks = toy_data(n_dims=8)
    >>> first = Pipeline([("features", LinguisticFeatures()), ("model", FramewiseRidge())])
    >>> second = Pipeline([("dvs", DVLabeller(n_classes=4)), ("features", LinguisticFeatures(units="ph+dv")),
    ...                    ("model", FramewiseRidge())])
    >>> model = PredictedDVs(first=first, second=second).fit([u.with_reference(t) for u, t in zip(utts, tracks)],
    ...                                                      tracks)
    >>> [p.shape for p in model.predict(utts[:2])]             # no video needed to speak
    [(50, 8), (48, 8)]
    """

    _fitted_attr = "second_"
    _state_attrs = ("first", "second")

    def _check_input(self, u, name):
        if not hasattr(u, "n_frames") or not hasattr(u, "with_reference"):
            raise VsynthError(f"utterance {name}: PredictedDVs takes utterances (common.labels.Utterance), got "
                              f"{type(u).__name__}")

    def _n_frames(self, u):
        return u.n_frames

    def __init__(self, first=None, second=None):
        self.first = first
        self.second = second

    def _check(self):
        if self.first is None or self.second is None:
            raise VsynthError("PredictedDVs needs both stages: PredictedDVs(first=<phoneme system>, "
                              "second=<phoneme+DV system>)")
        steps = getattr(self.second, "steps", None)
        if not steps or not isinstance(steps[0][1], DVLabeller):
            raise VsynthError("the second stage of PredictedDVs must be a Pipeline whose first step is a "
                              "DVLabeller")

    def fit(self, X, y, validation=None):
        """Fit both stages on ``(X, y)``; ``validation = (X_val, y_val)``, where given, is what each stage's
        mapper stops early on (:func:`common.validation.fit_validated`)."""
        from common.validation import fit_validated

        X, y = list(X), list(y) if y is not None else None   # the tracks as given: each stage converts them
        self._check_sequences(X, y)                            # as it does when fitted alone
        self._check()
        self.first_ = fit_validated(clone(self.first), X, y, validation)
        self.second_ = fit_validated(clone(self.second), X, y, validation)
        return self

    @classmethod
    def from_stages(cls, first_fitted, second_fitted) -> "PredictedDVs":
        """The system of two stages already fitted on the same training data (what :meth:`fit` would give;
        the report uses it to share stages with the single-stage systems)."""
        est = cls(first=clone(first_fitted), second=clone(second_fitted))
        est._check()
        est.first_, est.second_ = first_fitted, second_fitted
        return est

    def predict(self, X):
        self._check_fitted()
        X = list(X)
        synthesised = self.first_.predict(X)
        return self.second_.predict([u.with_reference(t) for u, t in zip(X, synthesised)])
