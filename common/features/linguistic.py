"""Linguistic features per frame (the paper's Table 1) as a scikit-learn transformer.

For each unit type in ``units`` (``ph`` phonemes, ``sv`` static visemes, ``dv`` dynamic visemes, or
``ph+sv`` / ``ph+dv`` for both) every frame ``t`` gets Table 1's column of that unit type: the PH column for
phonemes, the V column for visemes (static or dynamic). By group:

``context``   the unit labels of the ``context`` (M, odd) frames centred on ``t``: M one-hot blocks over the
              unit inventory (frames beyond the utterance repeat its edge frame);
``position``  position of ``t`` in its unit: start, middle or end (one-hot; a one-frame unit is "start");
``duration``  frames in the unit;
``span``      forward span: frames of the unit after ``t``;
``acoustic``  the 57 acoustic-class questions of the current phoneme (``ph`` only; 0/1);
``segment``   the quin-unit (two units before, the unit, two after: 5 one-hot blocks, with an extra
              "none" symbol beyond the utterance; for phonemes the quinphone) and, for viseme units, the
              number of phonemes the unit spans;
``syllable``  position of the unit in its syllable (start, middle, end, single: one-hot, with "none" in
              pauses) and the number of such units in the syllable;

and, once, the levels "no longer unique to phonemes or visemes":

``word``      position of the syllable in its word, syllables in the word;
``phrase``    position of the syllable in its phrase, syllables in the phrase, position of the word in its
              phrase, words in the phrase;
``utterance`` position of the syllable, of the word and of the phrase in the utterance;

positions are one-hots over start, middle, end, single (the paper's {s, m, e, single}; we read "single" as
"the only one": the paper's wording, "only one frame in the syllable", would make it a frame count) and
none (pauses); counts are numbers.

Which syllable a frame's unit belongs to: for a phoneme, the syllable of the phoneme; for a viseme, the
syllable that holds the viseme's middle frame, and the visemes "in" a syllable are those whose middle frames
it holds. So a viseme-only system's features are constant over each viseme and do not change when phone
boundaries inside a viseme move: no phone timing leaks into them beyond which syllable holds the viseme's
middle. With phonemes and visemes together the shared levels follow the frame's phoneme.

``groups`` picks groups (the systems of the paper's Table 2 are combinations of them: see
:mod:`reports.systems`).

``framing="wide"`` uses an M-frame context block; ``framing="concatenated"`` builds narrow vectors (context
of one frame) and concatenates those of the M frames centred on ``t`` (the paper's Eq. 6).

Representation: :class:`FeatureSequence` keeps each one-hot block as one column index per frame (already
offset into the one-hot part of the dense vector) and the numeric features as float32; ``toarray()`` gives
the dense matrix. Numeric features that are not 0/1 are standardised with means and deviations fitted on
the training utterances.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from common.errors import VsynthError
from common.features.columns import GROUPS, FeatureSequence, LinguisticColumns  # noqa: F401  (users import them here)
from common.persist import Persistent
from common.units import unit_inventories, unit_kinds


class LinguisticFeatures(LinguisticColumns, Persistent, TransformerMixin, BaseEstimator):
    """Utterances -> per-frame linguistic features (see the module docstring).

    Parameters
    ----------
    units : {"ph", "sv", "dv", "ph+sv", "ph+dv"}
    context : int
        M, odd: frames of unit context (``wide``) or of concatenated narrow vectors (``concatenated``).
    framing : {"wide", "concatenated"}
    groups : tuple of str or None
        Feature groups (:data:`GROUPS`); None means all.
    viseme_map : VisemeMap or None
        Static viseme map (default: the 24-class map of :mod:`common.phones`).
    normalise : bool
        Standardise the non-binary numeric features with statistics of the training utterances.

    Attributes
    ----------
    inventories_ : dict
        Unit type -> tuple of unit labels.
    groups_ : tuple of str
        The groups in use: ``groups``, or all of :data:`GROUPS`.
    n_onehot_ : int
        One-hot width of the narrow/wide vector (before concatenated framing).
    n_features_ : int
        Width of the dense feature vector.
    mean_, std_, scale_mask_ : arrays ``(n_numeric,)``
        Float32 normaliser of the narrow/wide vector's numeric columns (0 and 1 where not standardised); the
        bool mask of the standardised ones (not 0/1 over the training frames; none if not ``normalise``).

    Examples
    --------
    >>> from common.text.frontend import FrontEnd
    >>> utts = [FrontEnd(fps=25.0)("the cat sat on the mat", id="u0")]
    >>> lf = LinguisticFeatures(context=3).fit(utts)
    >>> feats = lf.transform(utts)
    >>> len(feats[0]) == utts[0].n_frames, feats[0].toarray().shape[1] == lf.n_features_ == len(lf.feature_names())
    (True, True)
    """

    def __init__(self, units: str = "ph", context: int = 11, framing: str = "wide", groups=None,
                 viseme_map=None, normalise: bool = True):
        self.units = units
        self.context = context
        self.framing = framing
        self.groups = groups
        self.viseme_map = viseme_map
        self.normalise = normalise

    # --- validation -----------------------------------------------------------------------------------
    def _check_params(self):
        unit_kinds(self.units)
        if not isinstance(self.context, (int, np.integer)) or self.context < 1 or self.context % 2 == 0:
            raise VsynthError(f"context must be a positive odd number of frames, got {self.context!r}")
        if self.framing not in ("wide", "concatenated"):
            raise VsynthError(f"framing must be 'wide' or 'concatenated', got {self.framing!r}")
        groups = tuple(GROUPS if self.groups is None else self.groups)
        unknown = [g for g in groups if g not in GROUPS]
        if unknown:
            raise VsynthError(f"unknown feature groups {unknown}; choose from {GROUPS}")
        return groups

    # --- fit / transform --------------------------------------------------------------------------------
    def fit(self, X, y=None):
        """Learn the unit inventories from utterances ``X`` and the normaliser of the numeric features.

        Parameters
        ----------
        X : list of Utterance
        y : ignored

        Returns
        -------
        self

        Raises
        ------
        VsynthError
            For a bad parameter (checked first, before any work), or a ``dv`` utterance without a ``dvs`` tier.
        """
        groups = self._check_params()
        self.inventories_ = unit_inventories(self._kinds, X, self.viseme_map)
        self.groups_ = groups
        raw = [self._raw(u) for u in X]
        num = np.concatenate([r[1] for r in raw]) if raw else np.zeros((0, 0), np.float32)
        binary = np.all((num == 0) | (num == 1), axis=0) if len(num) else np.zeros(0, bool)
        self.scale_mask_ = ~binary if self.normalise else np.zeros(num.shape[1], bool)
        self.mean_ = np.where(self.scale_mask_, num.mean(0), 0.0).astype(np.float32) if len(num) else num[:0]
        sd = num.std(0) if len(num) else np.zeros(0)
        self.std_ = np.where(self.scale_mask_ & (sd > 1e-8), sd, 1.0).astype(np.float32)
        self.n_onehot_ = raw[0][2] if raw else 0
        self.n_features_ = self.n_onehot_ * self._copies() + num.shape[1] * self._copies() if raw else 0
        return self
