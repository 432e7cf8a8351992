"""The numbers behind the linguistic features (:mod:`common.features.linguistic`, the paper's Table 1), with
NumPy alone: :class:`FeatureSequence` (one utterance's features, one-hot blocks as indices) and
:class:`LinguisticColumns`, the fitted transform, which the estimator adds ``fit`` to. What each column is:
the estimator's module docstring."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.errors import VsynthError
from common.phones import DEFAULT_VISEME_MAP, PHONE_INDEX, PHONES, QUESTIONS
from common.units import unit_kinds, unit_tier
from common.visemes.tiers import phones_spanned

GROUPS = ("context", "position", "duration", "span", "acoustic", "segment", "syllable", "word", "phrase",
          "utterance")
SHARED = ("word", "phrase", "utterance")
POSITIONS = ("start", "middle", "end", "single", "none")
_NOT_FITTED = "LinguisticFeatures is not fitted: call fit() first"
_ACOUSTIC = np.array([[p in members for members in QUESTIONS.values()] for p in PHONES], dtype=np.float32)


@dataclass
class FeatureSequence:
    """Features of one utterance: one-hot blocks as column indices plus numeric columns.

    Parameters
    ----------
    indices : int32 array ``(n_frames, n_blocks)``
        Column of the 1 in each one-hot block, offset into ``[0, n_onehot)``.
    numeric : float32 array ``(n_frames, n_numeric)``
    n_onehot : int
        Width of the one-hot part of the dense vector; ``n_features`` (property) is the whole width.

    Examples
    --------
    >>> fs = FeatureSequence(np.array([[0, 3], [1, 2]], np.int32), np.array([[0.5], [1.0]], np.float32), 4)
    >>> len(fs), fs.n_features, fs.toarray().tolist()
    (2, 5, [[1.0, 0.0, 0.0, 1.0, 0.5], [0.0, 1.0, 1.0, 0.0, 1.0]])
    """

    indices: np.ndarray
    numeric: np.ndarray
    n_onehot: int

    def __len__(self) -> int:
        return len(self.numeric)

    @property
    def n_features(self) -> int:
        """Width of the dense matrix: ``n_onehot + n_numeric`` (int)."""
        return self.n_onehot + self.numeric.shape[1]

    def toarray(self) -> np.ndarray:
        """The dense ``(n_frames, n_onehot + n_numeric)`` float32 matrix."""
        out = np.zeros((len(self), self.n_features), dtype=np.float32)
        rows = np.repeat(np.arange(len(self)), self.indices.shape[1])
        out[rows, self.indices.ravel()] = 1.0
        out[:, self.n_onehot:] = self.numeric
        return out


def _tier(utt, kind: str, viseme_map):
    """Intervals ``(labels, starts, ends)`` of a unit type over the whole utterance."""
    ivs = unit_tier(utt, kind, viseme_map)
    return [iv.label for iv in ivs], np.array([iv.start for iv in ivs]), np.array([iv.end for iv in ivs])


class LinguisticColumns:
    """The inference of :class:`~common.features.linguistic.LinguisticFeatures` with NumPy alone: a fitted
    instance's parameters and state (``inventories_``, ``groups_``, ``n_onehot_``, ``n_features_``, ``mean_``,
    ``std_``, ``scale_mask_``) turn utterances into their features. The estimator is this plus ``fit`` and
    scikit-learn's contract; :mod:`reports.lipsync.runtime` builds one of these from a saved model folder."""

    @property
    def _kinds(self):
        return unit_kinds(self.units)

    def _copies(self) -> int:
        return self.context if self.framing == "concatenated" else 1

    def transform(self, X) -> list[FeatureSequence]:
        """The features of each utterance, numeric columns standardised as fitted.

        Parameters
        ----------
        X : list of Utterance

        Returns
        -------
        list of FeatureSequence
            One per utterance of ``X``, dense ``(n_frames_i, n_features_)``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before :meth:`fit`.
        VsynthError
            For a unit not in the fitted inventory, or a ``dv`` utterance without a ``dvs`` tier.
        """
        _require_fitted(self)
        out = []
        for u in X:
            idx, num, n_onehot = self._raw(u)
            num = (num - self.mean_) / self.std_
            if self.framing == "concatenated":
                idx, num, n_onehot = _concatenate(idx, num.astype(np.float32), n_onehot, self.context)
            out.append(FeatureSequence(idx.astype(np.int32), num.astype(np.float32), n_onehot))
        return out

    # --- the features of one utterance ------------------------------------------------------------------
    def _raw(self, utt):
        """``(one-hot indices (n, blocks), numeric columns (n, k), one-hot width)`` of one utterance."""
        cols = _Columns(values=True)
        self._columns(cols, utt)
        n = utt.n_frames
        offsets = np.concatenate([[0], np.cumsum(cols.sizes)])[:-1]
        idx = (np.stack(cols.blocks, 1) + offsets) if cols.blocks else np.zeros((n, 0), np.int64)
        num = np.concatenate(cols.nums, 1) if cols.nums else np.zeros((n, 0), np.float32)
        return idx, num, int(np.sum(cols.sizes)) if cols.sizes else 0

    def _columns(self, cols, utt=None) -> None:
        """Every feature block of Table 1 in its order, into ``cols``: with ``utt`` their values and names,
        without only their names (:meth:`feature_names`), so the two cannot disagree."""
        anchor = None      # the frame whose syllable, word and phrase the shared levels describe
        for kind in self._kinds:
            a = self._unit_columns(cols, kind, utt)
            anchor = a if anchor is None else anchor
        names = {"word": [("syllable_in_word", "syllables_in_word")],
                 "phrase": [("syllable_in_phrase", "syllables_in_phrase"), ("word_in_phrase", "words_in_phrase")],
                 "utterance": [("syllable_in_utterance", None), ("word_in_utterance", None),
                               ("phrase_in_utterance", None)]}
        for level in (k for k in SHARED if k in self.groups_):
            values = _levels(utt, level) if utt is not None else [(None, None)] * len(names[level])
            for (pos_name, count_name), (pos, count) in zip(names[level], values):
                cols.onehot([f"{pos_name}={p}" for p in POSITIONS], lambda pos=pos: pos[anchor])
                if count_name is not None:
                    cols.numeric([count_name], lambda count=count: count[anchor][:, None])

    def _unit_columns(self, cols, kind, utt):
        """The blocks of one unit type (``ph``, ``sv``, ``dv``); returns the anchor frames of each frame (the
        frame itself for phonemes, its unit's middle frame otherwise; None without ``utt``)."""
        g, inv = self.groups_, self.inventories_[kind]
        M = self.context if self.framing == "wide" else 1
        anchor = None
        if utt is not None:
            n = utt.n_frames
            t = np.arange(n)
            lookup = {lab: i for i, lab in enumerate(inv)}
            labels, starts, ends = _tier(utt, kind, self.viseme_map or DEFAULT_VISEME_MAP)
            try:
                ids = np.array([lookup[lab] for lab in labels], dtype=np.int64)
            except KeyError as exc:
                raise VsynthError(f"utterance {utt.id}: {kind} unit {exc.args[0]!r} is not in the inventory "
                                  f"the features were fitted on") from None
            fi = np.searchsorted(starts, t, side="right") - 1
            anchor = t if kind == "ph" else ((starts + ends - 1) // 2)[fi]
        if "context" in g:
            for d in range(-(M // 2), M // 2 + 1):
                cols.onehot([f"{kind}[{d:+d}]={lab}" for lab in inv], lambda d=d: ids[fi[np.clip(t + d, 0, n - 1)]])
        if "position" in g:
            cols.onehot([f"{kind}_position={p}" for p in ("start", "middle", "end")],
                        lambda: np.where(t == starts[fi], 0, np.where(t == ends[fi] - 1, 2, 1)))
        if "duration" in g:
            cols.numeric([f"{kind}_frames"], lambda: (ends - starts)[fi][:, None].astype(np.float32))
        if "span" in g:
            cols.numeric([f"{kind}_forward_span"], lambda: (ends[fi] - 1 - t)[:, None].astype(np.float32))
        if "acoustic" in g and kind == "ph":
            cols.numeric([f"C-{q}" for q in QUESTIONS],
                         lambda: _ACOUSTIC[np.array([PHONE_INDEX[p.label] for p in utt.phones])[utt.phone_at_frame]])
        if "segment" in g:
            padded = np.concatenate([[len(inv)] * 2, ids, [len(inv)] * 2]) if utt is not None else None
            for d in range(5):
                cols.onehot([f"{kind}_quin[{d - 2:+d}]={lab}" for lab in inv + ("none",)], lambda d=d: padded[fi + d])
            if kind != "ph":
                cols.numeric([f"{kind}_phones_in_unit"],
                             lambda: phones_spanned(utt, starts, ends)[fi][:, None].astype(np.float32))
        if "syllable" in g:
            pos, count = _units_in_syllables(utt, starts, ends, kind) if utt is not None else (None, None)
            cols.onehot([f"{kind}_in_syllable={p}" for p in POSITIONS], lambda: pos[fi])
            cols.numeric([f"{kind}_units_in_syllable"], lambda: count[fi][:, None])
        return anchor

    # --- persistence (common.persist) ---------------------------------------------------------------------
    def _get_state(self) -> dict:
        return {"groups": list(self.groups_), "inventories": {k: list(v) for k, v in self.inventories_.items()},
                "n_onehot": self.n_onehot_, "n_features": self.n_features_, "mean": self.mean_, "std": self.std_,
                "scale_mask": self.scale_mask_}

    def _set_state(self, st: dict) -> None:
        self.groups_ = tuple(st["groups"])
        self.inventories_ = {k: tuple(v) for k, v in st["inventories"].items()}
        self.n_onehot_, self.n_features_ = st["n_onehot"], st["n_features"]
        self.mean_, self.std_, self.scale_mask_ = st["mean"], st["std"], st["scale_mask"]

    def feature_names(self) -> list[str]:
        """Names of the dense columns of the *narrow/wide* vector (before concatenated framing); needs ``fit``.

        Returns
        -------
        list of str
            One-hot columns, then numeric: ``n_features_`` names (``n_features_ / context`` if concatenated).
        """
        _require_fitted(self)
        cols = _Columns(values=False)
        self._columns(cols)
        return cols.names + cols.num_names

def _require_fitted(est) -> None:
    """scikit-learn's NotFittedError before ``fit`` (imported only then: the fitted path needs no scikit-learn)."""
    if "inventories_" not in est.__dict__:
        from sklearn.exceptions import NotFittedError

        raise NotFittedError(_NOT_FITTED)


class _Columns:
    """What one pass over the feature blocks collects: each one-hot block's size, names and (with
    ``values``) per-frame indices, each numeric block's names and (with ``values``) columns. A block's values
    are given as a function, called only when values are wanted."""

    def __init__(self, values: bool):
        self.values = values
        self.blocks, self.sizes, self.nums, self.names, self.num_names = [], [], [], [], []

    def onehot(self, names, value) -> None:
        self.names += names
        self.sizes.append(len(names))
        if self.values:
            self.blocks.append(value())

    def numeric(self, names, value) -> None:
        self.num_names += names
        if self.values:
            self.nums.append(value())

def _position(i: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Index into :data:`POSITIONS` of member ``i`` of ``n`` (``n`` 0: none)."""
    return np.where(n <= 0, 4, np.where(n == 1, 3, np.where(i == 0, 0, np.where(i == n - 1, 2, 1))))


def _members(parent_of: np.ndarray, n_parents: int):
    """For items with parents ``parent_of`` (-1: none, in order), each item's index among its parent's
    items and its parent's number of items."""
    if n_parents == 0:                  # e.g. an utterance that is one pause: no syllables, words, phrases
        none = np.zeros(len(parent_of), dtype=np.int64)
        return none, none
    counts = np.bincount(parent_of[parent_of >= 0], minlength=n_parents)
    first = np.concatenate([[0], np.cumsum(counts)])[:-1]
    i = np.where(parent_of >= 0, np.arange(len(parent_of)) - np.cumsum(parent_of < 0)
                 - first[np.maximum(parent_of, 0)], 0)
    n = np.where(parent_of >= 0, counts[np.maximum(parent_of, 0)], 0)
    return i, n


def _at(values: np.ndarray, at: np.ndarray, fill) -> np.ndarray:
    """``values[at]`` where ``at >= 0``, ``fill`` elsewhere (``values`` may be empty where no ``at`` is)."""
    out = np.full(len(at), fill, dtype=np.asarray(values).dtype if len(values) else np.int64)
    ok = at >= 0
    out[ok] = np.asarray(values)[at[ok]]
    return out


def _units_in_syllables(utt, starts, ends, kind):
    """Per unit: position among the units of its syllable (one-hot index) and their number. A phoneme
    belongs to its syllable; a viseme to the syllable holding its middle frame."""
    syl_of_frame = utt.frame_index("syllables")
    anchor = starts if kind == "ph" else (starts + ends - 1) // 2
    parent = syl_of_frame[anchor]
    i, n = _members(parent, len(utt.syllables))
    return _position(i, n), n.astype(np.float32)


def _levels(utt, name):
    """Per frame, ``(position one-hot index, count or None)`` pairs of a shared level (see the module
    docstring): the frame's syllable (or word, phrase) and where it sits."""
    syl = utt.frame_index("syllables")
    out = []
    if name in ("word", "phrase"):
        for unit, parent_tier in (("syllables", name + "s"), ("words", "phrases")):
            if name == "word" and unit == "words":
                continue
            ivs = getattr(utt, unit)
            parents = getattr(utt, parent_tier)
            p_start = np.array([p.start for p in parents])
            parent = np.searchsorted(p_start, [iv.start for iv in ivs], side="right") - 1
            i, n = _members(parent, len(parents))
            at = syl if unit == "syllables" else utt.frame_index("words")
            pos, count = _at(_position(i, n), at, 4), _at(n, at, 0).astype(np.float32)
            out.append((pos, count))
    else:
        for unit in ("syllables", "words", "phrases"):
            n_units = len(getattr(utt, unit))
            at = utt.frame_index(unit)
            pos = np.where(at >= 0, _position(np.maximum(at, 0), np.full(len(at), n_units)), 4)
            out.append((pos, None))
    return out


def _concatenate(idx, num, n_onehot, K):
    """Eq. 6: the narrow vectors of the K frames centred on each frame, side by side."""
    n = len(idx)
    half = K // 2
    parts_i, parts_n = [], []
    for k, d in enumerate(range(-half, half + 1)):
        src = np.clip(np.arange(n) + d, 0, n - 1)
        parts_i.append(idx[src] + k * n_onehot)
        parts_n.append(num[src])
    return np.concatenate(parts_i, 1), np.concatenate(parts_n, 1), n_onehot * K
