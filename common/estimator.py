"""The one interface of every vsynth mapper from utterances to AAM tracks: :class:`SequenceRegressor`.

Every cell of the results tables is one of these, alone or at the end of a Pipeline: the HSMM
(:class:`hsmm.HSMMRegressor`), the DNN and LSTM mappers (:class:`dnn.DNNRegressor`,
:class:`dnn.LSTMRegressor`), the frame-wise ridge (:class:`common.framewise.FramewiseRidge`) and the
two-stage predicted-DV system (:class:`common.visemes.labelling.PredictedDVs`). The base holds what they share:

- **input checks** (:meth:`SequenceRegressor._check_sequences`): X a list of per-utterance inputs, y a list of
  ``(n_frames, n_dims)`` tracks, one per utterance, of one ``n_dims``, finite, each as long as its input (the
  subclass says what an input must be and how many frames it covers);
- **score**: the paper's Corr (Eq. 9) per utterance on the first ``min(SCORE_DIMS, n_dims)`` coefficients,
  averaged over utterances, weighted by ``sample_weight`` (one weight per utterance) where given;
- **fitted or not**: scikit-learn's ``check_is_fitted`` through ``__sklearn_is_fitted__`` (the attribute
  :attr:`SequenceRegressor._fitted_attr` that fit sets), one message for every class;
- **tags** (``__sklearn_tags__``): a regressor that needs y, with multi-output targets;
- **state** for :mod:`common.persist`: the fitted attributes named in ``_state_attrs`` (saved under their
  names without the trailing underscore); a subclass adds what needs converting.

:func:`init_from` writes an ``__init__`` from one declaration of the parameters (scikit-learn reads them from
its signature), so estimators that share parameters declare them once.

>>> import numpy as np
>>> from common.framewise import FramewiseRidge
>>> X = [np.eye(6, 3, dtype=np.float32), np.eye(4, 3, k=1, dtype=np.float32)]
>>> y = [x @ np.ones((3, 5)) + np.arange(5) for x in X]
>>> model = FramewiseRidge(alpha=1e-6).fit(X, y)
>>> [p.shape for p in model.predict(X)]
[(6, 5), (4, 5)]
>>> round(model.score(X, y), 6)
1.0
"""

from __future__ import annotations

import inspect

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin

from .errors import VsynthError
from .persist import Persistent

SCORE_DIMS = 5  # the paper's D: Corr, NRMSE and GV are reported on the first five AAM coefficients


def paired(X, y, what: str = "inputs"):
    """``(list(X), list(y))``, one track per utterance, at least one.

    Parameters
    ----------
    X : iterable
        The utterances' inputs (``what`` names them in the message).
    y : iterable
        Their tracks, in the same order.
    what : str
        What ``X`` holds, for the message.

    Returns
    -------
    tuple of two lists

    Raises
    ------
    VsynthError
        When there are no inputs, or not as many tracks as inputs.

    Examples
    --------
    >>> paired(iter("ab"), [1, 2])
    (['a', 'b'], [1, 2])
    >>> try:
    ...     paired(["a", "b"], [1], "utterances")
    ... except VsynthError as exc:
    ...     print(exc)
    need one track per utterance: 2 utterances, 1 tracks
    """
    X, y = list(X), list(y)
    if len(X) != len(y) or not X:
        raise VsynthError(f"need one track per utterance: {len(X)} {what}, {len(y)} tracks")
    return X, y


def init_from(params: dict):
    """An ``__init__`` that stores each of ``params`` (name -> default, in signature order) as an attribute,
    with a real signature, so that scikit-learn's ``get_params`` and ``clone`` see the parameters.

    Parameters
    ----------
    params : dict
        ``{name: default}``, in the order of the signature.

    Returns
    -------
    function
        The ``__init__``; it takes the parameters by position or keyword and raises ``TypeError`` naming the
        class for any other argument.

    Examples
    --------
    >>> class Model(BaseEstimator):
    ...     __init__ = init_from({"alpha": 1.0, "seed": 0})
    >>> Model(2.0).get_params()
    {'alpha': 2.0, 'seed': 0}
    """
    P = inspect.Parameter
    sig = inspect.Signature([P("self", P.POSITIONAL_OR_KEYWORD)]
                            + [P(k, P.POSITIONAL_OR_KEYWORD, default=v) for k, v in params.items()])

    def __init__(self, *args, **kwargs):
        try:
            bound = sig.bind(self, *args, **kwargs)
        except TypeError as exc:
            raise TypeError(f"{type(self).__name__}(): {exc}") from None
        bound.apply_defaults()
        for name, value in bound.arguments.items():
            if name != "self":
                setattr(self, name, value)

    __init__.__signature__ = sig
    return __init__


def params_of(cls, names=None) -> dict:
    """``cls``'s constructor parameters and defaults: all of them in signature order, or those of ``names`` in
    that order.

    Parameters
    ----------
    cls : type
    names : list of str, optional
        The parameters wanted (each must be one of ``cls``'s).

    Returns
    -------
    dict
        ``{name: default}``.

    Examples
    --------
    >>> class Model(BaseEstimator):
    ...     __init__ = init_from({"alpha": 1.0, "seed": 0})
    >>> params_of(Model), params_of(Model, ["seed"])
    ({'alpha': 1.0, 'seed': 0}, {'seed': 0})
    """
    ps = {p.name: p.default for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"}
    return ps if names is None else {k: ps[k] for k in names}


class SequenceRegressor(Persistent, RegressorMixin, BaseEstimator):
    """Base of the estimators that map utterances to AAM tracks (see the module docstring).

    A subclass sets ``_fitted_attr`` (an attribute its ``fit`` sets) and ``_state_attrs``, and may override
    ``_check_input(x, name)`` (raise if ``x`` is not the input it takes) and ``_n_frames(x)`` (the frames an
    input covers; ``len(x)`` by default; None: not checked against the track). It has no parameters of its
    own: each subclass declares its own (:func:`init_from`).

    Attributes
    ----------
    _fitted_attr : str
        Class attribute: the fitted attribute whose presence means "fitted" (``"n_dims_"`` by default).
    _state_attrs : tuple of str
        Class attribute: the fitted attributes (without their trailing ``_``) that the saved state holds.

    Examples
    --------
    >>> import numpy as np
    >>> from common.framewise import FramewiseRidge
    >>> X = [np.eye(6, 3, dtype=np.float32), np.eye(4, 3, k=1, dtype=np.float32)]
    >>> model = FramewiseRidge()
    >>> try:
    ...     model.predict(X)
    ... except ValueError as exc:                   # sklearn's NotFittedError
    ...     print(exc)
    this FramewiseRidge is not fitted: call fit() or load()
    >>> try:
    ...     model.fit(X, [np.zeros((6, 5)), np.zeros((3, 5))])
    ... except ValueError as exc:
    ...     print(exc)
    utterance 1: its input covers 4 frames but its track has 3
    """

    _fitted_attr = "n_dims_"
    _state_attrs: tuple = ()
    _covers = "its input covers"   # the check's words for what an input spans ("labels cover" for the HSMM)

    # --- fitted or not --------------------------------------------------------------------------------------
    def __sklearn_is_fitted__(self) -> bool:
        return self._fitted_attr in self.__dict__

    def _check_fitted(self) -> None:
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, msg=f"this {type(self).__name__} is not fitted: call fit() or load()")

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags

    # --- input checks ---------------------------------------------------------------------------------------
    def _check_input(self, x, name: str) -> None:
        """Raise a :class:`~common.errors.VsynthError` naming utterance ``name`` if ``x`` is not an input of
        this estimator."""

    def _n_frames(self, x):
        return len(x)

    @staticmethod
    def _name(x, k: int) -> str:
        uid = getattr(x, "id", None)
        return str(uid) if uid is not None else str(k)

    def _check_sequences(self, X, y, dtype=np.float32):
        """``(list(X), tracks as dtype arrays)``, or a :class:`~common.errors.VsynthError` that names the
        utterance (its id where the input has one, else its position)."""
        if y is None:
            raise VsynthError(f"{type(self).__name__} requires y to be passed, but the target y is None: fit(X, y) "
                              f"takes the utterances' AAM tracks")
        X, y = paired(X, y)
        tracks, dims = [], set()
        for k, (x, t) in enumerate(zip(X, y)):
            name = self._name(x, k)
            self._check_input(x, name)
            t = np.asarray(t, dtype=dtype)
            if t.ndim != 2:
                raise VsynthError(f"utterance {name}: its track must be (n_frames, n_dims), got shape {t.shape}")
            n = self._n_frames(x)
            if n is not None and n != len(t):
                raise VsynthError(f"utterance {name}: {self._covers} {n} frames but its track has {len(t)}")
            if not np.isfinite(t).all():
                bad = int(np.flatnonzero(~np.isfinite(t).all(1))[0])
                raise VsynthError(f"utterance {name}: track frame {bad} is not finite")
            dims.add(t.shape[1])
            tracks.append(t)
        if len(dims) != 1:
            raise VsynthError(f"tracks must all have one n_dims, got {sorted(dims)}")
        return X, tracks

    # --- score ----------------------------------------------------------------------------------------------
    def score(self, X, y, sample_weight=None) -> float:
        """Mean over utterances of the paper's Corr (Eq. 9) between ``y`` and the prediction of ``X`` on the
        first ``min(SCORE_DIMS, n_dims)`` coefficients; ``sample_weight`` weighs the utterances.

        Parameters
        ----------
        X : list
            The utterances, as ``predict`` takes them.
        y : list of arrays ``(n_frames_i, n_dims)``
            Their reference tracks.
        sample_weight : array ``(n_utterances,)``, optional
            Non-negative weights, not all 0.

        Returns
        -------
        float
            The (weighted) mean Corr (see the module docstring for an example).
        """
        from .metrics import evaluate

        self._check_fitted()
        y = [np.asarray(t) for t in y]
        if any(t.ndim != 2 for t in y):
            raise VsynthError("score needs tracks (n_frames, n_dims), one per utterance")
        pred = self.predict(X)
        dims = min(SCORE_DIMS, y[0].shape[1]) if y else SCORE_DIMS
        corr = evaluate(y, pred, dims=dims)["corr"]
        if sample_weight is not None:
            sample_weight = np.asarray(sample_weight, dtype=np.float64)
            if sample_weight.shape != (len(corr),) or not sample_weight.sum() > 0 or (sample_weight < 0).any():
                raise VsynthError(f"sample_weight needs one non-negative weight per utterance ({len(corr)}), "
                                  f"not all zero; got shape {sample_weight.shape}, sum {sample_weight.sum():g}")
        return float(np.average(corr, weights=sample_weight))

    # --- persistence (common.persist) -----------------------------------------------------------------------
    def _get_state(self) -> dict:
        return {name: getattr(self, name + "_") for name in self._state_attrs}

    def _set_state(self, state: dict) -> None:
        for name in self._state_attrs:
            setattr(self, name + "_", state[name])
