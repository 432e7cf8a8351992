"""Learning the mouth shape of each frame from a real face's tracked lips: :class:`LipShapes`, a multinomial
logistic regression (scikit-learn's) from each frame's predicted AAM vector and geometry
(:func:`common.lipsync.classifier.lip_features`) to the Rhubarb shape its speaker's tracked lips make; what it
learns runs without scikit-learn as :class:`common.lipsync.classifier.LipShapeModel` (see that module)."""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from common.errors import VsynthError
from common.lipsync.classifier import LipShapeModel, lip_features  # noqa: F401  (the examples use it)


class LipShapes(LipShapeModel, ClassifierMixin, BaseEstimator):
    """Per-frame Rhubarb shapes from per-frame features (see the module docstring).

    Parameters
    ----------
    C : float, default 1.0
        Inverse strength of the logistic regression's L2 penalty (on standardised features).
    max_iter : int, default 3000
        Iterations of its solver.

    Attributes
    ----------
    classes_ : array of str, the shapes seen in training
    mean_, scale_ : arrays ``(n_features,)``, the standardisation of the features
    coef_ : array ``(n_classes, n_features)``, intercept_ : array ``(n_classes,)``, the linear scores
    n_features_in_ : int
    train_agreement_ : float, the share of training frames whose shape it predicts

    Examples
    --------
    >>> X = [np.array([[0.0], [0.1], [0.2], [0.3]])]
    >>> y = [np.array(["A", "A", "C", "C"])]
    >>> clf = LipShapes().fit(X, y)
    >>> [str(s) for s in clf.predict([np.array([[0.02], [0.28]])])[0]]
    ['A', 'C']
    >>> LipShapes.from_dict(clf.to_dict()).predict([np.array([[0.02]])])[0].tolist()
    ['A']
    """

    def __init__(self, C: float = 1.0, max_iter: int = 3000):
        self.C = C
        self.max_iter = max_iter

    def fit(self, X, y):
        """Learn the shapes ``y`` (one array of shape letters per utterance) from the features ``X`` (one
        array ``(n_frames, n_features)`` per utterance, :func:`lip_features`); returns ``self``."""
        from sklearn.linear_model import LogisticRegression

        if isinstance(self.C, bool) or not (isinstance(self.C, numbers.Real) and self.C > 0):
            raise VsynthError(f"LipShapes: C must be a positive number, not {self.C!r}")
        if isinstance(self.max_iter, bool) or not (isinstance(self.max_iter, numbers.Integral) and self.max_iter >= 1):
            raise VsynthError(f"LipShapes: max_iter must be a positive integer, not {self.max_iter!r}")
        X, y = list(X), list(y)
        if not X or len(X) != len(y):
            raise VsynthError(f"need one array of shapes per utterance: {len(X)} inputs, {len(y)} shape arrays")
        for i, (a, b) in enumerate(zip(X, y)):
            if np.ndim(a) != 2 or len(a) != len(b):
                raise VsynthError(f"utterance {i}: features of shape {np.shape(a)} for {len(b)} shapes; expected "
                                  f"(n_frames, n_features) with one shape per frame")
            bad = np.flatnonzero(~np.isfinite(np.asarray(a, np.float64)).all(1))
            if bad.size:
                raise VsynthError(f"utterance {i}, frame {bad[0]}: the features hold NaN or infinite values")
        Xa, ya = np.vstack(X).astype(np.float64), np.concatenate([np.asarray(b, str) for b in y])
        if len(set(ya)) < 2:
            raise VsynthError(f"the training frames hold one shape only ({ya[0]}); nothing to learn")
        mean, scale = Xa.mean(0), np.where(Xa.std(0) > 0, Xa.std(0), 1.0)     # set only once all is learnt
        lr = LogisticRegression(C=self.C, max_iter=self.max_iter).fit((Xa - mean) / scale, ya)
        coef, icpt = lr.coef_, lr.intercept_
        if len(lr.classes_) == 2:              # scikit-learn keeps one row for two classes: the second's score
            coef, icpt = np.vstack([-coef / 2, coef / 2]), np.array([-icpt[0] / 2, icpt[0] / 2])
        self.mean_, self.scale_, self.classes_ = mean, scale, lr.classes_.astype(str)
        self.coef_, self.intercept_ = coef, icpt
        self.n_features_in_ = Xa.shape[1]
        self.train_agreement_ = float(np.mean(self._decide(Xa) == ya))
        return self

    def score(self, X, y, sample_weight=None) -> float:
        """The share of frames (over all utterances) whose shape it predicts; ``sample_weight`` one per frame."""
        pred = np.concatenate(self.predict(X))
        true = np.concatenate([np.asarray(b, str) for b in y])
        if len(pred) != len(true):
            raise VsynthError(f"{len(pred)} frames of features for {len(true)} shapes")
        return float(np.average(pred == true, weights=sample_weight))


THRESHOLDS = tuple(np.round(np.arange(0.1, 0.91, 0.05), 2))
"""The closure probabilities a detector's threshold is chosen among."""
MAX_FALSE_CLOSURES = 0.015
"""The share of speech frames away from any bilabial (more than 40 ms) a chosen threshold may close."""


def fit_closures(train, val, analysis: dict, left: int = 7, right: int = 7, C: float = 0.1, hidden: int = 0,
                 epochs: int = 4, seed: int = 0) -> dict:
    """A closure detector's state (:class:`common.lipsync.closures.ClosureDetector`): from each 10 ms frame's
    window of standardised log-mel frames to whether it lies inside an m, b or p, fitted on ``train``: a
    logistic regression (``hidden=0``), or one over ``hidden`` rectified units (trained with torch: Adam, batches
    of 1024 frames, ``epochs`` passes, the pass kept whose validation hits are most); its threshold the lowest of
    :data:`THRESHOLDS` whose false closures on ``val`` stay within :data:`MAX_FALSE_CLOSURES`.

    Parameters
    ----------
    train, val : lists of ``(samples, phones)``, each recording's 16 kHz samples and its phones ``(label,
        start s, end s)`` (from forced alignment)
    analysis : dict, ``n_mels``, ``fmin``, ``fmax``, ``mean``, ``std`` (and ``prior`` for a running mean): the
        sound model's log-mel analysis
    left, right : int, mel frames of context
    C : float, the inverse strength of the logistic regression's L2 penalty (``hidden=0``)
    hidden, epochs, seed : the hidden layer's units, its training passes and the seed of its initialisation
        and order

    Returns
    -------
    dict, the detector's state, with what it was chosen on (``val_hits``, ``val_false``)
    """
    from common.lipsync.closures import BILABIALS, ClosureDetector, context, mel_frames

    def frames_of(data):
        X, y, times = [], [], []
        for samples, phones in data:
            mel = mel_frames(samples, analysis["n_mels"], analysis["fmin"], analysis["fmax"], analysis["mean"],
                             analysis["std"], analysis.get("prior"))
            t = (np.arange(len(mel)) * 160 + 200) / 16000
            lab = np.zeros(len(t), bool)
            for p, a, b in phones:
                if p in BILABIALS:
                    lab |= (t >= a) & (t < b)
            X.append(context(mel, left, right))
            y.append(lab)
            times.append(t)
        return X, y, times
    X, y, _ = frames_of(train)
    if not X or np.concatenate(y).all() or not np.concatenate(y).any():
        raise VsynthError("fitting a closure detector needs recordings with and without bilabials")
    Xv, _, tv = frames_of(val)
    if hidden:
        states = _fit_hidden(np.concatenate(X), np.concatenate(y), hidden, epochs, seed)
    else:
        from sklearn.linear_model import LogisticRegression

        lr = LogisticRegression(C=C, max_iter=1000).fit(np.concatenate(X), np.concatenate(y))
        states = [{"coef": lr.coef_[0].tolist(), "intercept": float(lr.intercept_[0])}]
    best, best_hits = None, -1.0
    for fitted in states:
        state = dict(analysis, left=left, right=right, threshold=0.5, **fitted)
        chosen = _threshold([ClosureDetector(**state).probability(x) for x in Xv], tv, val)
        hits = chosen[1] if np.isfinite(chosen[1]) else -0.5          # (none within the limit: the last resort)
        if hits > best_hits:
            best, best_hits = (state, chosen), hits
    state, chosen = best
    state.update(threshold=chosen[0], val_hits=round(chosen[1], 4), val_false=round(chosen[2], 4))
    return state


def _fit_hidden(X: np.ndarray, y: np.ndarray, hidden: int, epochs: int, seed: int) -> list[dict]:
    """The states (``hidden``, ``hidden_bias``, ``coef``, ``intercept``) of a one-hidden-layer network after each
    pass over ``X`` (float32 windows) against ``y`` (bool), binary cross-entropy, Adam at 1e-3."""
    import torch

    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[1], hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, 1))
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-5)
    Xt, yt = torch.from_numpy(np.ascontiguousarray(X, np.float32)), torch.from_numpy(y.astype(np.float32))
    out = []
    for _ in range(epochs):
        order = torch.randperm(len(Xt), generator=g)
        for i in range(0, len(Xt), 1024):
            idx = order[i:i + 1024]
            loss = torch.nn.functional.binary_cross_entropy_with_logits(net(Xt[idx])[:, 0], yt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        def plain(t):          # six decimals (a float32's digits at these sizes), short in system.json
            return t.detach().numpy().astype(np.float64).round(6).tolist()
        out.append({"hidden": plain(net[0].weight.T), "hidden_bias": plain(net[0].bias),
                    "coef": plain(net[2].weight[0]), "intercept": float(net[2].bias.item())})
    return out


def _threshold(probs, tv, val) -> tuple[float, float, float]:
    """``(threshold, hits, false)``: the lowest of :data:`THRESHOLDS` whose frames above it on the validation
    recordings close at most :data:`MAX_FALSE_CLOSURES` of the speech frames more than 40 ms from an m, b or p,
    with the share of those phones it closes (20 ms either side) and that false share; the highest threshold
    and NaNs where none does."""
    from common.lipsync.closures import BILABIALS

    for tau in THRESHOLDS:
        hit = total = false = far = 0
        for p, t, (_, phones) in zip(probs, tv, val):
            on = p > tau
            near, speech = np.zeros(len(t), bool), np.zeros(len(t), bool)
            for lab, a, b in phones:
                if lab in BILABIALS:
                    total += 1
                    hit += bool(on[(t >= a - 0.02) & (t < b + 0.02)].any())
                    near |= (t >= a - 0.04) & (t < b + 0.04)
                if lab not in ("sil", "sp"):
                    speech |= (t >= a) & (t < b)
            false += int(on[speech & ~near].sum())
            far += int((speech & ~near).sum())
        if false / max(far, 1) <= MAX_FALSE_CLOSURES:
            return float(tau), hit / max(total, 1), false / max(far, 1)
    return float(THRESHOLDS[-1]), float("nan"), float("nan")
