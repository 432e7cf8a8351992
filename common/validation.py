"""Fitting with a held-out validation set: early stopping on a corpus's own validation split.

The paper tunes and stops its networks on a validation set kept apart from training (254 of KB-2k's 2,543
sentences). :func:`fit_validated` fits any vsynth estimator on the training utterances and, where its final
model watches a validation set (the DNN and LSTM mappers' ``fit(X, y, validation=(X_val, y_val))``), hands it
the validation utterances, transformed by the pipeline's own fitted steps (the DV labelling, the features).
Estimators that do not stop early (the HSMM) are fitted as usual.

>>> from common.validation import fit_validated
>>> model = fit_validated(estimator, X_train, y_train, validation=(X_val, y_val))   # doctest: +SKIP
"""

from __future__ import annotations

import inspect


def takes_validation(est) -> bool:
    """Whether ``est.fit`` accepts a ``validation`` argument.

    Parameters
    ----------
    est : object
        An estimator (anything else answers False).

    Returns
    -------
    bool

    Examples
    --------
    >>> class Stopper:
    ...     def fit(self, X, y, validation=None):
    ...         return self
    >>> takes_validation(Stopper()), takes_validation(object())
    (True, False)
    """
    fit = getattr(est, "fit", None)
    return fit is not None and "validation" in inspect.signature(fit).parameters


def fit_validated(est, X, y, validation=None):
    """``est`` fitted on ``(X, y)``, early-stopping on ``validation = (X_val, y_val)`` where its model can (see
    the module docstring).

    Parameters
    ----------
    est : estimator or sklearn Pipeline
        Fitted in place. In a Pipeline whose last step takes ``validation``, the steps before it are fitted on
        ``(X, y)`` and transform ``X_val`` for it.
    X, y : lists
        The training utterances and their tracks ``(n_frames_i, n_dims)``.
    validation : (X_val, y_val), optional
        The validation utterances and tracks; None fits as ``est.fit(X, y)``, as does a model that does not
        take them.

    Returns
    -------
    estimator
        What ``est.fit`` returns (``est`` itself for a Pipeline whose model takes ``validation``).

    Examples
    --------
    >>> class Stopper:
    ...     def fit(self, X, y, validation=None):
    ...         self.seen_ = None if validation is None else len(validation[0])
    ...         return self
    >>> fit_validated(Stopper(), [1, 2, 3], [1, 2, 3], validation=([4], [4])).seen_
    1
    """
    from sklearn.pipeline import Pipeline

    if validation is None:
        return est.fit(X, y)
    if isinstance(est, Pipeline):
        final = est.steps[-1][1]
        if not takes_validation(final):
            return est.fit(X, y)
        X, y = list(X), list(y)
        Xv, yv = validation
        Xv = list(Xv)
        if len(est.steps) > 1:
            # the steps before the model, ended by a passthrough so that a Pipeline memory caches every one of
            # them (a Pipeline never caches its last step); the fitted steps go back into ``est``
            head = Pipeline(est.steps[:-1] + [("end", "passthrough")], memory=est.memory)
            X = head.fit_transform(X, y)
            est.steps[:-1] = head.steps[:-1]
            Xv = head.transform(Xv)
        final.fit(X, y, validation=(Xv, list(yv)))
        return est
    if takes_validation(est):
        return est.fit(X, y, validation=validation)
    return est.fit(X, y)
