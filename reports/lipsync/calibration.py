"""What a lip-sync system learns about its speaker after training, for the outputs animators read: the
motion scale (:func:`motion_scale`, from the validation split), the lip-shape classifier
(:func:`fit_lip_shapes`, from the training split, fitted to the shapes of the speaker's tracked lips,
:func:`tracked_shapes`) and, for a system on the sound alone, the closure detector (:func:`closure_detector`:
the lips shut for m, b, p, heard without a transcript). Both are kept in the model folder's ``system.json``
and applied by :class:`reports.lipsync.system.LipSyncSystem`; :mod:`reports.lipsync.build` calls them when it builds the
shipped models."""

from __future__ import annotations

import warnings

import numpy as np

from common.corpus.cache import corpus_tracks
from common.errors import VsynthError
from common.lipsync.classifier import lip_features
from common.lipsync.geometry import geometry
from common.lipsync.learning import LipShapes, fit_closures
from common.lipsync.shapes import frame_shapes
from common.speech.timing import align_transcript
from reports.lipsync.system import modelled_groups
from reports.lipsync.timing import TranscriptMismatch, time_sound

MOTION_SCALE_RANGE = (1.0, 3.0)
"""The motion scale widens a coefficient's deviations by the real face's spread over the prediction's, kept in
this range: never narrowed, at most tripled."""


def motion_scale(system, corpus, split: str = "val", log=print, cache=None) -> dict:
    """The motion scale of a lip-sync system (:meth:`reports.lipsync.system.LipSyncSystem.for_animation`),
    measured on ``split`` of its corpus (the validation split: the test split is not looked at): per AAM
    coefficient, the real tracks' mean and the ratio of their standard deviation to the predictions'
    (:data:`MOTION_SCALE_RANGE`), the recordings timed as lip-sync times them (with their transcripts for a
    system that reads phones, else from the sound)."""
    ids = corpus.split(split)
    if not ids:
        raise VsynthError(f"{corpus.info.name}: no {split} split to measure the motion scale on")
    real = corpus_tracks(corpus, system.aam, ids, log=log, cache=cache)
    pred, ref = [], []
    for uid in ids:
        text = corpus.utterance(uid).text if system.needs_phones else None
        timed = time_sound(corpus.audio(uid), system, text, uid, id=uid)
        p, r = system.predict([timed.utterance])[0], real[uid]
        m = min(len(p), len(r))
        pred.append(p[:m])
        ref.append(r[:m])
    pred, ref = np.concatenate(pred), np.concatenate(ref)
    ratio = np.clip(ref.std(0) / np.maximum(pred.std(0), 1e-9), *MOTION_SCALE_RANGE)
    return {"mean": [round(float(v), 5) for v in ref.mean(0)], "ratio": [round(float(v), 5) for v in ratio],
            "split": split, "utterances": len(ids), "frames": int(len(ref))}


def tracked_shapes(corpus, ids, aam) -> dict:
    """``{id: each frame's Rhubarb shape}`` of recordings' tracked lips (:func:`common.lipsync.shapes.frame_shapes` of
    their landmarks' geometry, in ``aam``'s lip and jaw groups, against the mean of those recordings' points,
    which are in image coordinates): what lip-sync's shapes are fitted to (:func:`fit_lip_shapes`)
    and measured against (``bench/lipsync_grid.py``)."""
    groups = modelled_groups(aam)
    lip_groups = {k: v for k, v in corpus.info.landmark_groups.items() if k in groups}
    points = {uid: corpus.landmarks(uid) for uid in ids}
    rest = np.mean([lm.mean(0) for lm in points.values()], 0)
    return {uid: frame_shapes(geometry(lm, lip_groups, rest)) for uid, lm in points.items()}


def fit_lip_shapes(system, corpus, split: str = "train", log=print) -> dict:
    """The lip-shape classifier of a lip-sync system (:class:`common.lipsync.classifier.LipShapes`, state as
    :meth:`~common.lipsync.classifier.LipShapes.to_dict` gives it, with what it was fitted on), fitted on ``split`` of
    its corpus: each recording timed as lip-sync times it (:func:`reports.lipsync.timing.time_sound`, with its
    transcript for a system that reads phones), predicted and shown as the outputs show it
    (:meth:`~reports.lipsync.system.LipSyncSystem.animate`: the motion scale must be in ``system.info`` first), its
    shapes named against what :func:`common.lipsync.shapes.frame_shapes` gives the recording's tracked lips. A
    recording the timing refuses is left out and counted."""
    ids = corpus.split(split)
    if not ids:
        raise VsynthError(f"{corpus.info.name}: no {split} split to fit the lip shapes on")
    tracked = tracked_shapes(corpus, ids, system.aam)
    X, y, refused = [], [], []
    log(f"fitting the lip shapes on {len(ids)} {split} recordings of {corpus.info.name} ...")
    for uid in ids:
        text = corpus.utterance(uid).text if system.needs_phones else None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")       # a recording's notes (e.g. its alignment's) are not the fit's
                timed = time_sound(corpus.audio(uid), system, text, uid, id=uid)
        except TranscriptMismatch:
            refused.append(uid)
            continue
        track = system.animate(timed.utterance)
        g = system.geometry(system.points(track))
        real = tracked[uid]
        m = min(len(track), len(real))
        X.append(lip_features(track[:m], g))
        y.append(np.array(real[:m]))
    if not X:
        raise VsynthError(f"{corpus.info.name}: the timing refused all {len(ids)} {split} recordings; no lip shapes "
                          f"to fit (first: {refused[0]})")
    clf = LipShapes().fit(X, y)
    log(f"  {100 * clf.train_agreement_:.1f}% of the training frames get the tracked lips' shape "
        f"({len(refused)} recordings refused by the timing)")
    return {**clf.to_dict(), "split": split, "utterances": len(X), "refused": refused,
            "frames": int(sum(len(a) for a in y))}


CLOSURE_HIDDEN = 64
"""The hidden units of the shipped closure detectors (:func:`common.lipsync.learning.fit_closures`): on the
validation clips of GRID s1 and the training voices, 60% of m, b, p closed by the logistic regression, 94% by
this (the same 1.5% of false closures; see the lab notebook)."""


def closure_detector(system, corpus, log=print, recipe=None, cache=None, hidden: int = CLOSURE_HIDDEN) -> dict:
    """The closure detector of a system on the sound alone (:class:`common.lipsync.closures.ClosureDetector`'s
    state, :func:`common.lipsync.learning.fit_closures`): fitted on ``corpus``'s training recordings against
    the m, b and p of our forced alignment of each to its transcript, its threshold chosen on the validation
    recordings (the test split is not looked at), on the log-mel analysis of the system's own features;
    with ``recipe`` (:class:`reports.lipsync.recipe.Recipe`) the recipe's clips of each split too; ``hidden``
    units in its hidden layer (0: a logistic regression on the frames)."""
    feats = system.model.steps[0][1]
    analysis = {"n_mels": int(feats.n_mels), "fmin": float(feats.fmin), "fmax": float(feats.fmax),
                "mean": np.asarray(feats.mean_).tolist(), "std": np.asarray(feats.std_).tolist()}
    if getattr(feats, "normalise", "corpus") == "running":
        analysis["prior"] = np.asarray(feats.prior_).tolist()

    def recordings(split):
        out = []
        for uid in corpus.split(split):
            samples = corpus.audio(uid)
            try:
                phones, _ = align_transcript(samples, corpus.utterance(uid).text, uid)
            except VsynthError:
                continue
            out.append((samples, [(lab.rstrip("012"), a, b) for a, b, lab, _ in phones]))
        return out
    def with_recipe(split):
        if recipe is None:
            return recordings(split)
        from reports.lipsync import recipe as rc

        X = [corpus.utterance(uid).with_audio(corpus.audio(uid)) for uid in corpus.split(split)]
        # the corpus's own from the alignment the recipe has cached (the same call), not aligned again
        return rc.speaker_recordings(X, cache) + rc.recordings(recipe, split, X, cache=cache, log=log)
    extra = " and the recipe's clips" if recipe is not None else ""
    log(f"fitting the closure detector on the {corpus.info.name} training recordings{extra} ...")
    train, val = with_recipe("train"), with_recipe("val")
    state = fit_closures(train, val, analysis, hidden=hidden)
    log(f"  threshold {state['threshold']}: on the validation recordings {100 * state['val_hits']:.1f}% of m, b, p "
        f"closed, {100 * state['val_false']:.1f}% of the speech frames away from them")
    return {**state, "train_utterances": len(train), "val_utterances": len(val)}
