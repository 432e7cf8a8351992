"""Descriptive statistics of a corpus: durations, mouth opening by phone, what ``vsynth corpus info`` prints."""

from __future__ import annotations

import numpy as np


def mouth_corners(landmarks: np.ndarray, groups: dict):
    """``(outer, inner, left, right)``: the outer and inner lip points ``(n, P, 2)`` (float64) and the mouth's
    corners ``(n, 2)``, its leftmost and rightmost outer-lip points in the image."""
    o0, o1 = groups["outer_lip"]
    i0, i1 = groups["inner_lip"]
    outer = landmarks[:, o0:o1].astype(np.float64)
    inner = landmarks[:, i0:i1].astype(np.float64)
    rows = np.arange(len(landmarks))
    return outer, inner, outer[rows, outer[..., 0].argmin(1)], outer[rows, outer[..., 0].argmax(1)]


def lip_aperture(landmarks: np.ndarray, groups: dict) -> np.ndarray:
    """Inner-lip gap over mouth width, per frame, ``(n_frames,)``.

    The mouth axis runs through the leftmost and rightmost outer-lip points; the gap is the spread, across
    that axis, of the inner-lip points within the middle 40% of the mouth's width. It needs only the
    ``outer_lip`` and ``inner_lip`` groups, not a particular point order, so it serves every corpus.
    """
    _, inner, left, right = mouth_corners(landmarks, groups)
    axis = right - left
    width = np.linalg.norm(axis, axis=1)
    u = axis / np.maximum(width, 1e-9)[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], 1)
    rel = inner - left[:, None]
    along = (rel * u[:, None]).sum(-1) / np.maximum(width, 1e-9)[:, None]
    across = (rel * v[:, None]).sum(-1)
    central = np.abs(along - 0.5) <= 0.2
    hi = np.where(central, across, -np.inf).max(1)
    lo = np.where(central, across, np.inf).min(1)
    gap = np.where(central.any(1), hi - lo, 0.0)
    return gap / np.maximum(width, 1e-9)


def describe(corpus, split: str = "all", max_utterances: int | None = None) -> dict:
    """Counts, durations and mouth-opening statistics (see ``vsynth corpus info``)."""
    ids = corpus.split(split)
    if max_utterances:
        ids = ids[:max_utterances]
    phone_ms, frames_total = [], 0
    ap_all, ap_by = [], {}
    for uid in ids:
        utt = corpus.utterance(uid)
        frames_total += utt.n_frames
        phone_ms += [p.n_frames / utt.fps * 1000 for p in utt.phones if p.label not in ("sil", "sp")]
        if "outer_lip" in corpus.info.landmark_groups and "inner_lip" in corpus.info.landmark_groups:
            ap = lip_aperture(corpus.landmarks(uid), corpus.info.landmark_groups)
            ap_all.append(ap)
            for p in utt.phones:
                ap_by.setdefault(p.label, []).append(ap[p.start:p.end])
    out = {"utterances": len(ids), "frames": frames_total, "hours": frames_total / corpus.info.fps / 3600,
           "fps": corpus.info.fps,
           "mean_phone_ms": float(np.mean(phone_ms)) if phone_ms else None,
           "splits": {k: len(v) for k, v in corpus.splits.items()}}
    if ap_all:
        a = np.concatenate(ap_all)
        cat = lambda ps: np.concatenate([x for p in ps for x in ap_by.get(p, [])] or [np.array([np.nan])])  # noqa
        out.update({"aperture_p5": float(np.percentile(a, 5)), "aperture_p95": float(np.percentile(a, 95)),
                    "aperture_aa": float(np.nanmean(cat(["aa"]))),
                    "aperture_pbm": float(np.nanmean(cat(["p", "b", "m"]))),
                    "aperture_pause": float(np.nanmean(cat(["sil"])))})
    return out
