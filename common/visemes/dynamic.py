"""Dynamic visemes (Taylor, Mahler, Theobald and Matthews 2012): segmentation, clustering, labelling; and
static visemes from phones.

Segmentation (:func:`segment`)
    Each of the first ``n_coef`` AAM coefficients (default 3, the dominant articulatory modes) is smoothed
    with a Gaussian of ``sigma`` frames and differentiated twice. Smoothing removes tracking jitter that
    would make the acceleration change sign every frame; the default 2.0 (67 ms at 29.97 fps) is the value
    whose mean gesture on the built-in corpus (170 ms, 2.4 phones) comes nearest the paper's 183 ms
    (sigma 1.0: 127 ms; 1.5: 148 ms). A frame is a gesture boundary where the
    acceleration of at least ``min_votes`` of those coefficients (default 2, a majority) changes sign within
    ``tolerance`` frames of it (default 1). Candidates are taken best-supported first (most votes, then the
    earlier frame), skipping any closer than ``min_length`` frames (default 3, 100 ms at 29.97 fps) to a
    boundary already taken or to the track's ends, so no gesture is shorter than ``min_length``. Gestures
    are contiguous, non-overlapping and cover the track.

Representation
    A gesture is its first ``n_dims`` AAM coefficients (default 8) resampled to ``resample`` points (default
    10) by linear interpolation, plus its duration in frames times ``duration_weight``: one vector, compared
    by Euclidean distance, as the paper does. ``distance="dtw"`` instead re-ranks the 20 Euclidean
    nearest neighbours by dynamic time warping of the raw (unresampled) gestures when labelling.

Clustering (:meth:`DynamicVisemes.fit`)
    k-means (k-means++ seeding, 4 restarts) into ``n_classes`` classes (default 160, the paper's V) over all
    training gestures. Why k-means: its cost is linear in the number of gestures, so it clusters every
    gesture of a corpus (tens of thousands) in seconds, where the graph-based clustering believed to be used
    by Taylor et al. needs the full pairwise-distance graph (quadratic in memory); with Euclidean distance on
    fixed-length vectors it minimises exactly the within-class spread that resynthesis from class means
    suffers. Classes are numbered by size (``dv000`` the most frequent).

Labelling (:meth:`DynamicVisemes.label`)
    Each segment of a new track takes the class of its nearest training gesture, giving a ``dvs`` tier whose
    boundaries are the track's own, independent of the phone boundaries. The same call labels a synthesised
    track (predicted dynamic visemes).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d
from sklearn.base import BaseEstimator

from common.errors import VsynthError
from common.labels import Interval
from common.persist import Persistent


def segment(track: np.ndarray, n_coef: int = 3, sigma: float = 2.0, min_votes: int = 2, tolerance: int = 1,
            min_length: int = 3) -> np.ndarray:
    """Gesture boundaries of an AAM track ``(n_frames, n_dims)``: frame indices ``[0, b1, ..., n_frames]``.

    Parameters
    ----------
    track : array ``(n_frames, n_dims)``
        At least ``n_coef`` dimensions, finite (else :class:`VsynthError`).
    n_coef, sigma, min_votes, tolerance, min_length : int, float, int, int, int
        See the module docstring (``sigma`` 0: no smoothing); a track shorter than ``2 * min_length`` is one
        gesture.

    Returns
    -------
    int array ``(n_gestures + 1,)``

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(40.0)
    >>> track = np.stack([np.sin(t / 3), np.cos(t / 4), np.sin(t / 5)], 1)
    >>> segment(track).tolist(), segment(track[:5]).tolist()
    ([0, 3, 18, 31, 40], [0, 5])
    """
    x = np.asarray(track, dtype=np.float64)
    n = len(x)
    if x.ndim != 2 or x.shape[1] < n_coef:
        raise VsynthError(f"track must be (n_frames, >= {n_coef}), got {x.shape}")
    if not np.isfinite(x).all():
        raise VsynthError(f"track has NaN or inf at frame {int(np.flatnonzero(~np.isfinite(x).all(1))[0])}")
    if n < 2 * min_length:
        return np.array([0, n])
    sm = gaussian_filter1d(x[:, :n_coef], sigma, axis=0, mode="nearest") if sigma > 0 else x[:, :n_coef]
    acc = np.diff(sm, 2, axis=0)                        # acceleration at frames 1..n-2
    sign = np.sign(acc)
    # an acceleration of exactly 0 takes the sign before it, so that a crossing through 0 still counts
    last = np.maximum.accumulate(np.where(sign != 0, np.arange(len(sign))[:, None], 0), axis=0)
    sign = np.take_along_axis(sign, last, axis=0)
    change = np.zeros((n, n_coef), dtype=bool)
    change[2:n - 1] = (sign[1:] * sign[:-1]) < 0        # sign flips between frames t-1 and t
    if tolerance:
        spread = change.copy()
        for d in range(1, tolerance + 1):
            spread[d:] |= change[:-d]
            spread[:-d] |= change[d:]
        change = spread
    votes = change.sum(1)
    # boundaries: the best-supported candidate frames first, none closer than min_length to another or to
    # the ends (non-maximum suppression); ties go to the earlier frame
    cand = np.flatnonzero(votes >= min(min_votes, n_coef))
    order = cand[np.lexsort((cand, -votes[cand]))]
    taken = np.zeros(n + 1, dtype=bool)
    taken[0] = taken[n] = True
    picked = []
    for b in order:
        lo, hi = max(0, b - min_length + 1), min(n, b + min_length - 1)
        if not taken[lo:hi + 1].any():
            taken[b] = True
            picked.append(int(b))
    return np.array([0] + sorted(picked) + [n])


def _resample(seg: np.ndarray, R: int) -> np.ndarray:
    n = len(seg)
    if n == 1:
        return np.repeat(seg, R, axis=0)
    src = np.linspace(0, n - 1, R)
    i0 = np.floor(src).astype(int)
    i1 = np.minimum(i0 + 1, n - 1)
    f = (src - i0)[:, None]
    return seg[i0] * (1 - f) + seg[i1] * f


def _dtw(a: np.ndarray, b: np.ndarray) -> float:
    n, m = len(a), len(b)
    cost = np.sqrt(((a[:, None] - b[None]) ** 2).sum(-1))
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            D[i, j] = cost[i - 1, j - 1] + min(D[i - 1, j], D[i, j - 1], D[i - 1, j - 1])
    return float(D[n, m] / (n + m))


class DynamicVisemes(Persistent, BaseEstimator):
    """A dynamic-viseme inventory (see the module docstring).

    Parameters
    ----------
    n_classes : int
        V, the number of dynamic visemes (the paper: 160).
    n_coef, sigma, min_votes, tolerance, min_length :
        Segmentation (:func:`segment`).
    n_dims : int
        AAM coefficients that describe a gesture.
    resample : int
        Points per resampled gesture.
    duration_weight : float
        Weight of the duration (frames) in the gesture vector.
    distance : {"euclidean", "dtw"}
        Distance for labelling.
    random_state : int

    Attributes
    ----------
    classes_ : list of str
        ``dv000``, ``dv001``, ... largest class first.
    centroids_ : array ``(n_classes, resample * n_dims + 1)``
        Class means of the gesture vectors (the last column the weighted duration).
    train_vectors_, train_labels_, train_segments_ : arrays
        ``(n_gestures, resample * n_dims + 1)``, ``(n_gestures,)``, ``(n_gestures, 3)``: the training gestures,
        their classes (for nearest-neighbour labels) and their track index, start and end frame.

    Examples
    --------
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data(n_dims=8)
    >>> dv = DynamicVisemes(n_classes=4).fit(tracks)
    >>> dv.classes_
    ['dv000', 'dv001', 'dv002', 'dv003']
    >>> tier = dv.label(utts[0], tracks[0]).dvs                # the utterance with a tier of dynamic visemes
    >>> tier[0].start, tier[-1].end == utts[0].n_frames
    (0, True)
    >>> dv.resynthesise(tracks[0]).shape, 0 <= dv.leave_one_out_agreement() <= 1
    ((50, 8), True)
    """

    def __init__(self, n_classes: int = 160, n_coef: int = 3, sigma: float = 2.0, min_votes: int = 2,
                 tolerance: int = 1, min_length: int = 3, n_dims: int = 8, resample: int = 10,
                 duration_weight: float = 1.0, distance: str = "euclidean", random_state: int = 0):
        self.n_classes = n_classes
        self.n_coef = n_coef
        self.sigma = sigma
        self.min_votes = min_votes
        self.tolerance = tolerance
        self.min_length = min_length
        self.n_dims = n_dims
        self.resample = resample
        self.duration_weight = duration_weight
        self.distance = distance
        self.random_state = random_state

    # --- gestures ----------------------------------------------------------------------------------------
    def segment(self, track) -> np.ndarray:
        """:func:`segment` with this inventory's parameters.

        Parameters
        ----------
        track : array ``(n_frames, n_dims)``

        Returns
        -------
        int array ``(n_gestures + 1,)``
            Gesture boundaries ``[0, b1, ..., n_frames]``.
        """
        return segment(track, self.n_coef, self.sigma, self.min_votes, self.tolerance, self.min_length)

    def _vectors(self, track, bounds) -> np.ndarray:
        x = np.asarray(track, dtype=np.float64)[:, : self.n_dims]
        out = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            v = _resample(x[a:b], self.resample).ravel()
            out.append(np.concatenate([v, [self.duration_weight * (b - a)]]))
        return np.array(out)

    # --- fitting -------------------------------------------------------------------------------------------
    def fit(self, X, y=None):
        """Cluster the gestures of training AAM tracks ``X`` (list of ``(n_frames, n_dims)``).

        Parameters
        ----------
        X : list of arrays ``(n_frames_i, n_dims)``
            At least ``max(n_dims, n_coef)`` dimensions and ``n_classes`` gestures (else :class:`VsynthError`, as
            for an unknown ``distance``).
        y : ignored

        Returns
        -------
        self
        """
        from sklearn.cluster import KMeans

        if self.distance not in ("euclidean", "dtw"):
            raise VsynthError(f"distance must be 'euclidean' or 'dtw', got {self.distance!r}")
        tracks = [np.asarray(t, dtype=np.float64) for t in X]
        if not tracks:
            raise VsynthError("no training tracks")
        if tracks[0].shape[1] < max(self.n_dims, self.n_coef):
            raise VsynthError(f"tracks have {tracks[0].shape[1]} dimensions; n_dims={self.n_dims} and "
                              f"n_coef={self.n_coef} need at least {max(self.n_dims, self.n_coef)}")
        vecs, segs = [], []
        for k, t in enumerate(tracks):
            b = self.segment(t)
            vecs.append(self._vectors(t, b))
            segs += [(k, int(a), int(c)) for a, c in zip(b[:-1], b[1:])]
        V = np.concatenate(vecs)
        if len(V) < self.n_classes:
            raise VsynthError(f"only {len(V)} gestures in the training tracks, fewer than n_classes="
                              f"{self.n_classes}; use fewer classes or more data")
        km = KMeans(self.n_classes, n_init=4, random_state=self.random_state).fit(V)
        sizes = np.bincount(km.labels_, minlength=self.n_classes)
        order = np.argsort(-sizes, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        self.centroids_ = km.cluster_centers_[order]
        self.train_vectors_ = V.astype(np.float32)
        self.train_labels_ = rank[km.labels_].astype(np.int32)
        self.classes_ = [f"dv{k:03d}" for k in range(self.n_classes)]
        self.train_segments_ = np.array(segs, dtype=np.int64)
        self._nn = None
        if self.distance == "dtw":
            self._train_raw = [tracks[k][a:c, : self.n_dims] for k, a, c in segs]
        return self

    def _require(self):
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "centroids_", msg="the dynamic-viseme inventory is not fitted: call fit() or load()")

    def _neighbours(self):
        if getattr(self, "_nn", None) is None:
            from sklearn.neighbors import NearestNeighbors

            self._nn = NearestNeighbors(n_neighbors=min(20, len(self.train_vectors_))).fit(self.train_vectors_)
        return self._nn

    # --- labelling ------------------------------------------------------------------------------------------
    def classify(self, track, bounds=None) -> tuple[np.ndarray, np.ndarray]:
        """Segment boundaries and the class index of each segment (nearest training gesture).

        Parameters
        ----------
        track : array ``(n_frames, n_dims)``
        bounds : int array ``(n_segments + 1,)``, optional
            Boundaries to use instead of :meth:`segment`'s.

        Returns
        -------
        bounds, labels : int arrays ``(n_segments + 1,)``, ``(n_segments,)``
            ``labels`` index ``classes_``; ``NotFittedError`` before :meth:`fit`.
        """
        self._require()
        t = np.asarray(track, dtype=np.float64)
        b = self.segment(t) if bounds is None else np.asarray(bounds)
        v = self._vectors(t, b)
        nn = self._neighbours()
        if self.distance == "dtw" and hasattr(self, "_train_raw"):
            _, idx = nn.kneighbors(v)
            labels = []
            for k, (a, c) in enumerate(zip(b[:-1], b[1:])):
                seg = t[a:c, : self.n_dims]
                best = min(idx[k], key=lambda j: _dtw(seg, self._train_raw[j]))
                labels.append(self.train_labels_[best])
            return b, np.array(labels, dtype=np.int32)
        _, idx = nn.kneighbors(v, n_neighbors=1)
        return b, self.train_labels_[idx[:, 0]]

    def label(self, utt, track):
        """The utterance with a ``dvs`` tier from ``track`` (reference or synthesised AAM).

        Parameters
        ----------
        utt : Utterance
        track : array ``(utt.n_frames, n_dims)``
            Of another length: :class:`VsynthError`.

        Returns
        -------
        Utterance
            A copy whose ``dvs`` tier holds one interval per segment, labelled with its class name.
        """
        if len(track) != utt.n_frames:
            raise VsynthError(f"utterance {utt.id}: track has {len(track)} frames, labels {utt.n_frames}")
        b, labels = self.classify(track)
        tier = [Interval(self.classes_[c], int(a), int(e)) for c, a, e in zip(labels, b[:-1], b[1:])]
        return utt.with_tier("dvs", tier)

    def resynthesise(self, track) -> np.ndarray:
        """Each segment of ``track`` replaced by its class mean, time-warped to the segment's length.

        Parameters
        ----------
        track : array ``(n_frames, n_dims)``
            Segmented and labelled by :meth:`classify`.

        Returns
        -------
        float64 array ``(n_frames, self.n_dims)``
            For each segment, its class centroid (less the duration) as ``resample`` frames, linearly
            resampled to the segment's frames; ``NotFittedError`` before :meth:`fit`.
        """
        b, labels = self.classify(track)
        out = np.empty((len(track), self.n_dims))
        R = self.resample
        for c, a, e in zip(labels, b[:-1], b[1:]):
            mean = self.centroids_[c][:-1].reshape(R, self.n_dims)
            out[a:e] = _resample(mean, e - a)
        return out

    def leave_one_out_agreement(self) -> float:
        """Fraction of training gestures whose nearest *other* training gesture is in the same class.

        Returns
        -------
        float
            In [0, 1]; neighbours by Euclidean distance between gesture vectors, whatever ``distance``.
            ``NotFittedError`` before :meth:`fit` (or :meth:`load`).
        """
        self._require()
        _, idx = self._neighbours().kneighbors(self.train_vectors_, n_neighbors=2)
        own = np.arange(len(idx))
        other = np.where(idx[:, 0] == own, idx[:, 1], idx[:, 0])
        return float(np.mean(self.train_labels_[other] == self.train_labels_))

    # --- persistence (common.persist) -----------------------------------------------------------------------
    def _get_state(self) -> dict:
        state = {"centroids": self.centroids_, "train_vectors": self.train_vectors_,
                 "train_labels": self.train_labels_, "train_segments": self.train_segments_}
        if self.distance == "dtw":       # the raw gestures DTW re-ranks against, one array and their lengths
            raw = self._train_raw
            state["train_raw"] = np.concatenate(raw).astype(np.float32)
            state["train_raw_lengths"] = np.array([len(r) for r in raw], dtype=np.int64)
        return state

    def _set_state(self, st: dict) -> None:
        self.centroids_, self.train_vectors_ = st["centroids"], st["train_vectors"]
        self.train_labels_, self.train_segments_ = st["train_labels"], st["train_segments"]
        self.classes_ = [f"dv{k:03d}" for k in range(self.n_classes)]
        self._nn = None
        if self.distance == "dtw":
            ends = np.cumsum(st["train_raw_lengths"])
            self._train_raw = np.split(st["train_raw"].astype(np.float64), ends[:-1])
