"""Descriptive statistics of a corpus: durations, mouth opening by phone, what ``vsynth corpus info`` prints."""

from __future__ import annotations

import numpy as np

from common.lipsync.geometry import lip_aperture


def describe(corpus, split: str = "all", max_utterances: int | None = None) -> dict:
    """Counts, durations and mouth-opening statistics (see ``vsynth corpus info``).

    Parameters
    ----------
    corpus : Corpus
    split : str
        ``train``, ``val``, ``test`` or ``all``.
    max_utterances : int, optional
        Only the first this many utterances of the split.

    Returns
    -------
    dict
        ``utterances``, ``frames``, ``hours``, ``fps``, ``mean_phone_ms`` (pauses left out; None without
        phones), ``splits`` (the size of each of the corpus's splits) and, where the corpus has ``outer_lip``
        and ``inner_lip`` groups, the lip aperture's 5th and 95th percentiles (``aperture_p5``,
        ``aperture_p95``) and its mean in /aa/, in /p b m/ and in ``sil`` (``aperture_aa``,
        ``aperture_pbm``, ``aperture_pause``; NaN where there is no such phone).

    Examples
    --------
    >>> import types
    >>> from common.corpus import articulation, face
    >>> import numpy as np
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("ba", 2, 10)], [Interval("sil", 0, 2),
    ...     Interval("b", 2, 4), Interval("aa", 4, 10, 1), Interval("sil", 10, 12)])
    >>> tracks = articulation.trajectories(12, 25, *articulation.segments(utt.phones, 25, np.random.default_rng(0),
    ...                                                                    1.0, 0.04))
    >>> info = types.SimpleNamespace(fps=25.0, landmark_groups=dict(face.GROUPS))
    >>> corpus = types.SimpleNamespace(info=info, splits={"train": ["u0"], "val": [], "test": []},
    ...     split=lambda name: ["u0"], utterance=lambda uid: utt, landmarks=lambda uid: face.landmarks(tracks))
    >>> d = describe(corpus)                                     # a stand-in for a one-utterance Corpus
    >>> d["utterances"], d["frames"], d["mean_phone_ms"], d["splits"]["train"]
    (1, 12, 160.0, 1)
    >>> bool(d["aperture_aa"] > d["aperture_pbm"])
    True
    """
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
