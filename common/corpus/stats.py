"""Descriptive statistics of a corpus: durations, mouth opening by phone, what ``vsynth corpus info`` prints."""

from __future__ import annotations

import numpy as np

from ..lips import lip_aperture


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
