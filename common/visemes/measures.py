"""Measures of a fitted dynamic-viseme inventory (:class:`common.visemes.dynamic.DynamicVisemes`): its statistics
over a corpus (:func:`stats`: gestures, their mean length against the phones', phones per gesture, classes
used), how well class means resynthesise the tracks (:func:`resynthesis_corr`), per-frame class labels
(:func:`frame_labels`), and how stable the labels are under landmark noise (:func:`noise_stability`)."""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError
from common.estimator import paired
from common.visemes.dynamic import DynamicVisemes
from common.visemes.tiers import phones_spanned


def stats(inventory: DynamicVisemes, utterances, tracks) -> dict:
    """Gesture counts and durations, phones spanned per DV, and class usage (see ``vsynth dv stats``).

    Parameters
    ----------
    inventory : DynamicVisemes
        Fitted (else ``NotFittedError``).
    utterances, tracks : lists of Utterance and of arrays ``(n_frames_i, n_dims)``
        At least one pair, in the same order, each track as long as its utterance. Each utterance's own
        ``fps`` turns its gestures' and its phones' lengths into ms.

    Returns
    -------
    dict
        ``gestures``, ``mean_dv_ms``, ``mean_phone_ms`` (phones other than ``sil``, ``sp``), ``phones_per_dv``
        (mean phones a gesture overlaps), ``classes_for_90pct`` (fewest classes labelling 90% of the
        gestures), ``classes_used``.

    Examples
    --------
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data(n_dims=8)
    >>> s = stats(DynamicVisemes(n_classes=4).fit(tracks), utts, tracks)
    >>> s["gestures"], round(s["mean_dv_ms"]), s["classes_used"], bool(s["phones_per_dv"] > 1)
    (98, 159, 4, True)
    """
    utterances, tracks = paired(utterances, tracks, "utterances")
    for utt, tr in zip(utterances, tracks):
        if len(tr) != utt.n_frames:
            raise VsynthError(f"utterance {utt.id}: its track has {len(tr)} frames, the utterance {utt.n_frames}")
    n_seg, dv_ms, spans, phone_ms, usage = 0, [], [], [], np.zeros(inventory.n_classes, int)
    for utt, tr in zip(utterances, tracks):
        b, labels = inventory.classify(tr)
        n_seg += len(labels)
        dv_ms += list(np.diff(b) / utt.fps * 1000)
        usage += np.bincount(labels, minlength=inventory.n_classes)
        spans += list(phones_spanned(utt, b[:-1], b[1:]))
        phone_ms += [p.n_frames / utt.fps * 1000 for p in utt.phones if p.label not in ("sil", "sp")]
    share = np.sort(usage)[::-1].cumsum() / max(usage.sum(), 1)
    return {"gestures": n_seg, "mean_dv_ms": float(np.mean(dv_ms)),
            "mean_phone_ms": float(np.mean(phone_ms)), "phones_per_dv": float(np.mean(spans)),
            "classes_for_90pct": int(np.searchsorted(share, 0.9) + 1), "classes_used": int((usage > 0).sum())}


def resynthesis_corr(inventory: DynamicVisemes, tracks, dims: int = 5) -> float:
    """Mean Corr (first ``dims`` AAM dimensions) between ``tracks`` and their resynthesis from the fitted
    ``inventory``'s class means (:meth:`DynamicVisemes.resynthesise`).

    Parameters
    ----------
    inventory : DynamicVisemes
        Fitted (else ``NotFittedError``).
    tracks : list of arrays ``(n_frames_i, n_dims)``
        At least one, each at least 2 frames and ``inventory.n_dims`` dimensions.
    dims : int
        How many leading coefficients :func:`common.metrics.corr` scores, at most ``inventory.n_dims``.

    Returns
    -------
    float
        The mean over ``tracks`` of each track's Corr.

    Raises
    ------
    VsynthError
        From :func:`common.metrics.corr`: a track of one frame, or ``dims`` over ``inventory.n_dims``.

    Examples
    --------
    >>> import numpy as np
    >>> tracks = [np.random.default_rng(0).normal(size=(60, 8))]
    >>> round(resynthesis_corr(DynamicVisemes(n_classes=3).fit(tracks), tracks), 3)
    0.518
    """
    from common.metrics import corr

    return float(np.mean([corr(np.asarray(t)[:, : inventory.n_dims], inventory.resynthesise(t), dims) for t in tracks]))


def frame_labels(inventory: DynamicVisemes, track) -> np.ndarray:
    """The class index (into ``inventory.classes_``) of every frame of a track ``(n_frames, n_dims)``.

    Parameters
    ----------
    inventory : DynamicVisemes
        Fitted (else ``NotFittedError``).
    track : array ``(n_frames, n_dims)``
        Segmented and labelled by :meth:`DynamicVisemes.classify`.

    Returns
    -------
    int array ``(n_frames,)``
        Each frame's gesture's class.

    Examples
    --------
    >>> import numpy as np
    >>> track = np.random.default_rng(0).normal(size=(60, 8))
    >>> frame_labels(DynamicVisemes(n_classes=3).fit([track]), track)[:12].tolist()
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1]
    """
    b, labels = inventory.classify(track)
    return np.repeat(labels, np.diff(b))


def noise_stability(inventory: DynamicVisemes, aam, corpus, ids, noise_px: float = 0.5, seed: int = 0) -> float:
    """Fraction of frames whose reference DV label is unchanged when the landmarks get N(0, noise_px) noise.

    Parameters
    ----------
    inventory, aam, corpus : fitted DynamicVisemes, :class:`common.aam.AAM`, :class:`common.corpus.Corpus`
        Or objects with ``aam.project(frames, landmarks) -> (n_frames, n_dims)``, ``corpus.frames(uid)`` and
        ``corpus.landmarks(uid) -> (n_frames, n_points, 2)``.
    ids : list of str
        The utterances, at least one (else :class:`~common.errors.VsynthError`).
    noise_px : float
        Standard deviation, pixels.
    seed : int
        Seed of the one generator that draws the noise of all ``ids`` in turn.

    Returns
    -------
    float
        Frames whose :func:`frame_labels` from the noisy landmarks equal those from the clean ones, over all
        frames of ``ids``, in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> lm = np.sin(np.arange(60.0)[:, None] / [3, 4, 5, 7])[:, :, None] * [10, 5]    # 60 frames, 4 points
    >>> class Corpus: frames = lambda self, uid: None; landmarks = lambda self, uid: lm
    >>> class AAM: project = lambda self, frames, landmarks: landmarks.reshape(len(landmarks), -1)
    >>> dv = DynamicVisemes(n_classes=3).fit([AAM().project(None, lm)])
    >>> noise_stability(dv, AAM(), Corpus(), ["u"]), round(noise_stability(dv, AAM(), Corpus(), ["u"], noise_px=5), 3)
    (1.0, 0.933)
    """
    if not len(ids):
        raise VsynthError("noise stability needs at least one utterance")
    rng = np.random.default_rng(seed)
    same, total = 0, 0
    for uid in ids:
        frames, lm = corpus.frames(uid), corpus.landmarks(uid)
        clean = frame_labels(inventory, aam.project(frames, lm))
        noisy = frame_labels(inventory, aam.project(frames, lm + rng.normal(0, noise_px, lm.shape)))
        same += int((clean == noisy).sum())
        total += len(clean)
    return same / total
