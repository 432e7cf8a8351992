"""Measuring an AAM on a corpus split: dimensions, shape and appearance reconstruction, what its leading
dimensions follow (speech or pose), landmark-free fitting; and the original | reconstruction video."""

from __future__ import annotations

import time

import numpy as np

from .fitting import AAMFitter
from .render import _match_channels


def evaluate(aam, corpus, split: str = "test", max_utterances: int | None = None, fit_utterances: int = 0) -> dict:
    """Shape reconstruction RMS error (image pixels), appearance PSNR (dB, template pixels, luminance),
    projection speed, what the first five AAM dimensions correlate with (:func:`leading_dimensions`), and,
    for ``fit_utterances`` clips, the landmark error and speed of fitting without landmarks.

    Parameters
    ----------
    aam : AAM
        A built model.
    corpus : Corpus
        One that matches the model (:meth:`AAM.check_corpus <common.aam.AAM.check_corpus>`).
    split : str
        The split measured.
    max_utterances : int, optional
        Only the first this many of the split.
    fit_utterances : int
        How many of them are also fitted without landmarks (:class:`~common.aam.fitting.AAMFitter`), each
        started from its first frame's landmarks.

    Returns
    -------
    dict
        ``dims``, ``utterances``, ``frames``, ``shape_rms_px``, ``appearance_psnr_db`` (mean over
        utterances), ``project_fps``, ``explained``, ``pose``, ``photometric``, what
        :func:`leading_dimensions` returns, and with ``fit_utterances`` ``fit_rms_px``, ``fit_fps``,
        ``fit_frames``.

    Examples
    --------
    >>> import tempfile
    >>> from common.examples import toy_aam, toy_corpus
    >>> aam, frames, lm = toy_aam()                      # an AAM of 12 frames of the virtual face
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus = toy_corpus(d.name + "/toy", n_frames=12)   # one utterance over those frames
    >>> res = evaluate(aam, corpus, "train", fit_utterances=1)
    >>> res["utterances"], res["frames"], bool(res["shape_rms_px"] < 1), bool(res["appearance_psnr_db"] > 30)
    (1, 12, True, True)
    >>> res["fit_frames"], len(res["between_clip"])
    (12, 5)
    >>> d.cleanup()
    """
    aam.check_corpus(corpus)
    ids = corpus.split(split)[:max_utterances] if max_utterances else corpus.split(split)
    sq, se, n, t_proj = 0.0, 0.0, 0, 0.0
    psnr, tracks = [], []
    for uid in ids:
        lm, frames = corpus.landmarks(uid), corpus.frames(uid)
        t0 = time.perf_counter()
        v = aam.project(frames, lm, where=f"utterance {uid}")
        t_proj += time.perf_counter() - t0
        tracks.append(v)
        pose = aam.pose(lm)
        rec = aam.shapes_in_image(v, pose)
        sq += ((rec - lm[:, aam.modelled_]) ** 2).sum(-1).sum()
        se += rec.shape[0] * rec.shape[1]
        app, rapp = aam.reconstruct_appearance(frames, lm, v, pose, aam.light(frames, lm, f"utterance {uid}"))
        mse = float(((app - rapp) ** 2).mean())
        psnr.append(10 * np.log10(255.0 ** 2 / max(mse, 1e-12)))
        n += len(frames)
    out = {"dims": dict(aam.dims_), "utterances": len(ids), "frames": n,
           "shape_rms_px": float(np.sqrt(sq / se)), "appearance_psnr_db": float(np.mean(psnr)),
           "project_fps": n / t_proj if t_proj else None, "explained": dict(aam.explained_),
           "pose": aam.head_pose_, "photometric": aam.photometric_}
    out.update(leading_dimensions(aam, corpus, ids, tracks))
    if fit_utterances:
        fitter = AAMFitter(aam)
        errs, nf, t0 = [], 0, time.perf_counter()
        for uid in ids[:fit_utterances]:
            lm = corpus.landmarks(uid)[:, aam.modelled_]
            fit = fitter.track(corpus.frames(uid), lm[0])
            errs.append(((fit - lm) ** 2).sum(-1).ravel())
            nf += len(lm)
        dt = time.perf_counter() - t0
        e = np.concatenate(errs)
        out.update({"fit_rms_px": float(np.sqrt(e.mean())), "fit_fps": nf / dt, "fit_frames": nf})
    return out


def between_clip_share(tracks, k: int = 5) -> list[float]:
    """For each of the first ``k`` dimensions, the share of its variance over all frames that lies between
    clips: the variance of the per-clip means (weighted by frames) over the total. A dimension of speech has a
    small share; one that is mostly a constant per clip (the light, the session) a large one.

    Parameters
    ----------
    tracks : list of arrays ``(n_frames_i, n_dims)``
    k : int

    Returns
    -------
    list of float
        ``min(k, n_dims)`` shares in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> tracks = [rng.normal(size=(30, 3)) + [c, 0, 0] for c in range(4)]     # dimension 0 shifts per clip
    >>> [round(x, 2) for x in between_clip_share(tracks, k=3)]
    [0.53, 0.02, 0.06]
    """
    v = [np.asarray(t, dtype=np.float64)[:, :k] for t in tracks]
    allv = np.concatenate(v)
    mean = allv.mean(0)
    between = sum(len(t) * (t.mean(0) - mean) ** 2 for t in v) / len(allv)
    total = np.maximum(allv.var(0), 1e-300)
    return [float(x) for x in between / total]


def leading_dimensions(aam, corpus, ids, tracks, k: int = 5) -> dict:
    """Pearson r of each of the first ``k`` AAM dimensions, over the frames of ``ids``, with lip aperture
    (:func:`common.lipsync.geometry.lip_aperture`) and, where the corpus has reference points, with the yaw,
    pitch and roll proxies of :func:`common.aam.pose.pose_proxies`: ``{"r_aperture": [...], "r_yaw": ...}``;
    and ``between_clip``, each dimension's :func:`between_clip_share`.

    Parameters
    ----------
    aam : AAM
        Not used: the tracks are given.
    corpus : Corpus
        For the landmarks of ``ids`` and the landmark groups.
    ids : list of str
    tracks : list of arrays ``(n_frames_i, n_components)``
        The AAM tracks of ``ids``, in order.
    k : int

    Returns
    -------
    dict
        ``r_aperture`` (where the corpus has ``outer_lip`` and ``inner_lip`` groups), ``r_yaw``,
        ``r_pitch``, ``r_roll`` (where it has a ``reference`` group of at least three points): lists of
        ``k`` floats (0.0 where a series is constant); ``between_clip``.

    Examples
    --------
    >>> import tempfile
    >>> from common.examples import toy_aam, toy_corpus
    >>> aam, frames, lm = toy_aam()                      # an AAM of 12 frames of the virtual face
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus = toy_corpus(d.name + "/toy", n_frames=12)   # one utterance over those frames
    >>> out = leading_dimensions(aam, corpus, ["u0"], aam.transform([(frames, lm)]))
    >>> sorted(out), len(out["r_aperture"])
    (['between_clip', 'r_aperture'], 5)
    >>> d.cleanup()
    """
    from common.lipsync.geometry import lip_aperture

    from .pose import pose_proxies

    groups = corpus.info.landmark_groups
    v = np.concatenate(tracks)[:, :k].astype(np.float64)
    lms = [corpus.landmarks(u) for u in ids]
    series = {}
    if "outer_lip" in groups and "inner_lip" in groups:
        series["aperture"] = np.concatenate([lip_aperture(lm, groups) for lm in lms])
    if "reference" in groups and groups["reference"][1] - groups["reference"][0] >= 3:
        prox = [pose_proxies(lm, list(range(*groups["reference"]))) for lm in lms]
        for name in ("yaw", "pitch", "roll"):
            series[name] = np.concatenate([p[name] for p in prox])

    def r(a, b):
        a, b = a - a.mean(), b - b.mean()
        den = np.sqrt((a * a).sum() * (b * b).sum())
        return float((a * b).sum() / den) if den > 0 else 0.0
    out = {f"r_{name}": [r(v[:, j], x) for j in range(v.shape[1])] for name, x in series.items()}
    out["between_clip"] = between_clip_share(tracks, k)
    return out


def side_by_side(aam, corpus, uid: str, background: str = "frame") -> np.ndarray:
    """Frames ``original | reconstruction`` (uint8, colour for a colour model): the reconstruction with the
    utterance's own pose and light, drawn into the original frame (``background="frame"``: the lower face replaced),
    onto the model's plate (``"plate"``) or onto flat gray (``"flat"``).

    Parameters
    ----------
    aam : AAM
    corpus : Corpus
    uid : str
    background : {"frame", "plate", "flat"}

    Returns
    -------
    uint8 array ``(n_frames, h, 2 w)`` or ``(n_frames, h, 2 w, 3)``
        Cropped to even sizes.

    Examples
    --------
    >>> import tempfile
    >>> from common.examples import toy_aam, toy_corpus
    >>> aam, frames, lm = toy_aam()                      # an AAM of 12 frames of the virtual face
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus = toy_corpus(d.name + "/toy", n_frames=12)   # one utterance over those frames
    >>> side_by_side(aam, corpus, "u0").shape
    (12, 112, 256)
    >>> d.cleanup()
    """
    aam.check_corpus(corpus)
    lm, frames = corpus.landmarks(uid), corpus.frames(uid)
    v = aam.project(frames, lm, where=f"utterance {uid}")
    bg = {"frame": frames, "plate": None, "flat": "flat"}[background]
    rec = aam.render_frames(v, pose=aam.pose(lm), background=bg, light=aam.light(frames, lm, f"utterance {uid}"))
    left = np.stack([_match_channels(f, aam.colour) for f in frames])
    pair = np.concatenate([np.asarray(left, dtype=np.uint8), rec], 2)
    return np.ascontiguousarray(pair[:, : pair.shape[1] // 2 * 2, : pair.shape[2] // 2 * 2])
