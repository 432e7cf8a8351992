"""Import of GRID clips (the layout of ``shared/data/grid_s1/README.md``) into the corpus format.

Per clip:

1. GRID's word alignment (``align/ID.align``) gives the words and their boundaries; letters are spoken as
   letter names.
2. Phone timing: pocketsphinx force-aligns the clip's audio to the words (:func:`common.speech.align.force_align`,
   pronunciations from vsynth's lexicon), then each word's phones are mapped onto GRID's own word interval,
   keeping the aligner's relative phone durations. GRID's word boundaries are reliable and the aligner's are
   not (it swallows the leading breath into the first word), so the aligner only decides how a word is
   divided. If the aligner fails, the word is divided by the Klatt durations of its phones, and the log says
   so. The aligner's own word boundaries are kept in the import log to measure its error.
3. Landmarks (``landmarks.npz``): runs of NaN frames up to ``max_gap`` frames are linearly interpolated
   (or held, at the clip's ends); a clip with a longer run is excluded with the reason logged.
4. The video is copied as is (25 fps, audio inside); labels, landmarks and transcript are written in the
   corpus format. Landmark groups come from ``landmarks.json``.

``import_log.json`` in the output lists the excluded clips with reasons, the clips whose phones came from the
fallback, and per clip the aligner's word starts and ends against GRID's.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from common.workers import process_pool

from ..errors import VsynthError
from ..labels import atomic_write_text, read_grid_align, utterance_from_times
from ..labels.grid import GRID_LETTERS, transcript
from .store import CorpusError, CorpusInfo, CorpusWriter

_GROUP_NAMES = {"lips_outer": "outer_lip", "lips_inner": "inner_lip", "jaw": "jaw", "reference": "reference"}


def interpolate_gaps(lm: np.ndarray, max_gap: int, uid: str) -> np.ndarray:
    """Fill runs of NaN frames of ``(n_frames, P, 2)`` landmarks no longer than ``max_gap``.

    A frame with any non-finite value is filled whole, each coordinate linearly interpolated between the
    nearest good frames, or held from the nearest one at the clip's ends.

    Parameters
    ----------
    lm : array ``(n_frames, P, 2)``
    max_gap : int
        The longest run of bad frames that is filled.
    uid : str
        The utterance, for the error messages.

    Returns
    -------
    array ``(n_frames, P, 2)``
        A filled copy; ``lm`` itself when every frame is finite.

    Raises
    ------
    CorpusError
        If no frame is finite, or a run of bad frames is longer than ``max_gap``.

    Examples
    --------
    >>> import numpy as np
    >>> lm = np.arange(12.0).reshape(6, 1, 2)
    >>> lm[1:3] = lm[5] = np.nan
    >>> interpolate_gaps(lm, 2, "u0")[:, 0].tolist()
    [[0.0, 1.0], [2.0, 3.0], [4.0, 5.0], [6.0, 7.0], [8.0, 9.0], [8.0, 9.0]]
    >>> interpolate_gaps(lm, 1, "u0")
    Traceback (most recent call last):
        ...
    common.corpus.store.CorpusError: utterance u0: frames 1-2 (2 frames) have no landmarks, more than --max-gap 1
    """
    bad = ~np.isfinite(lm).all(axis=(1, 2))
    if not bad.any():
        return lm
    if bad.all():
        raise CorpusError(f"utterance {uid}: no frame has landmarks")
    runs = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    for a, b in zip(runs[::2], runs[1::2]):
        if b - a > max_gap:
            raise CorpusError(f"utterance {uid}: frames {a}-{b - 1} ({b - a} frames) have no landmarks, more "
                              f"than --max-gap {max_gap}")
    good = np.flatnonzero(~bad)
    out = lm.copy()
    flat = out.reshape(len(out), -1)
    for j in range(flat.shape[1]):
        flat[bad, j] = np.interp(np.flatnonzero(bad), good, flat[good, j])
    return out


def _word_items(words, lexicon):
    from common.text.normalise import Word

    items = []
    for w in words:
        if w.is_pause:
            continue
        pron = lexicon.lookup(Word(w.word, spell=w.word in GRID_LETTERS and len(w.word) == 1))
        items.append((w, pron))
    return items


def import_clip(src: Path, uid: str, landmarks: np.ndarray, lexicon, max_gap: int = 5):
    """One clip -> (Utterance, landmarks, transcript, log entry). Raises :class:`VsynthError` to exclude it.

    Steps 1-3 of the module docstring for ``video/ID.mp4`` and ``align/ID.align`` under ``src``.

    Parameters
    ----------
    src : Path
        The GRID folder.
    uid : str
        The clip's id.
    landmarks : array ``(n_frames, P, 2)``
        The clip's landmarks, one frame per video frame.
    lexicon : Lexicon
        Pronounces the words (letters as letter names).
    max_gap : int
        See :func:`interpolate_gaps`.

    Returns
    -------
    utt : Utterance
        At 25 fps, on the video's frames.
    landmarks : array ``(n_frames, P, 2)``
        Gaps filled.
    transcript : str
    log : dict
        ``id``; ``aligner_words`` and ``grid_words`` (``[start, end]`` seconds per word) when the aligner
        worked, else ``fallback`` (why not).

    Raises
    ------
    VsynthError
        To exclude the clip: a :class:`CorpusError` for a video that is not 25 fps, landmarks of another length
        than the video, labels that end after it, or a landmark gap longer than ``max_gap``; or an error
        reading the labels or the video.

    Examples
    --------
    It reads a GRID clip's video and runs the aligner, so it is not run here (``grid_s1/`` stands for a GRID
    folder):

    >>> from common.text.lexicon import Lexicon
    >>> lms = np.load("grid_s1/landmarks.npz")                                         # doctest: +SKIP
    >>> utt, lm, text, log = import_clip(Path("grid_s1/"), "bbaf2n", lms["bbaf2n"], Lexicon())  # doctest: +SKIP
    >>> utt.fps, utt.n_frames, lm.shape, text, sorted(log)                              # doctest: +SKIP
    (25.0, 75, (75, 67, 2), 'bin blue at f two now', ['aligner_words', 'grid_words', 'id'])
    """
    from common.speech.align import AlignmentError, force_align
    from common.text.durations import KLATT_TABLE

    from ..audio import read_audio
    from ..video import video_info

    video = src / "video" / f"{uid}.mp4"
    words = read_grid_align(src / "align" / f"{uid}.align")
    info = video_info(video)
    if abs(info["fps"] - 25.0) > 0.01:
        raise CorpusError(f"utterance {uid}: video is {info['fps']:g} fps, GRID clips are 25 fps")
    n_frames = info["n_frames"]
    if landmarks.shape[0] != n_frames:
        raise CorpusError(f"utterance {uid}: {landmarks.shape[0]} landmark frames but the video has {n_frames}")
    if words[-1].end * 25 > n_frames + 1:
        raise CorpusError(f"utterance {uid}: labels end at {words[-1].end:.3f} s but the video has {n_frames} "
                          f"frames ({n_frames / 25:.2f} s)")
    lm = interpolate_gaps(landmarks, max_gap, uid)
    items = _word_items(words, lexicon)
    log = {"id": uid}
    try:
        audio = read_audio(video)
        aligned = force_align(audio, [(w.word, [p for p, _ in pron.phones]) for w, pron in items], where=uid)
        log["aligner_words"] = [[a.start, a.end] for a in aligned]
        log["grid_words"] = [[w.start, w.end] for w, _ in items]
        shares = []
        for a in aligned:
            d = np.array([p.end - p.start for p in a.phones], dtype=float)
            shares.append(d / d.sum() if d.sum() > 0 else np.full(len(d), 1 / len(d)))
    except (AlignmentError, VsynthError) as exc:
        log["fallback"] = str(exc)
        shares = []
        for _, pron in items:
            d = np.array([KLATT_TABLE[p][0] for p, _ in pron.phones], dtype=float)
            shares.append(d / d.sum())
    phones, word_iv = [], []
    k = 0
    for w in words:
        if w.is_pause:
            phones.append((w.start, w.end, w.word, w.line))
            continue
        _, pron = items[k]
        edges = w.start + np.concatenate([[0], np.cumsum(shares[k])]) * (w.end - w.start)
        for (ph, st), a, b in zip(pron.phones, edges[:-1], edges[1:]):
            phones.append((a, b, ph + (str(st) if st is not None else ""), w.line))
        word_iv.append((w.start, w.end, w.word, w.line))
        k += 1
    text = transcript(words)
    utt = utterance_from_times(uid, 25.0, phones, word_iv, str(src / "align" / f"{uid}.align"), text=text,
                               n_frames=n_frames)
    return utt, lm, text, log


def _groups(src: Path) -> dict:
    meta = json.loads((src / "landmarks.json").read_text())
    return {_GROUP_NAMES.get(k, k): list(v) for k, v in meta["point_groups"].items()}


def _work(args):
    src, out, ids, max_gap, skip_bad = args
    from common.text.lexicon import Lexicon

    src, lexicon = Path(src), Lexicon()
    lms = np.load(src / "landmarks.npz")
    writer = CorpusWriter(out, _info(src))
    logs, excluded = [], []
    for uid in ids:
        try:
            if uid not in lms.files:
                raise CorpusError(f"utterance {uid}: no landmarks in {src / 'landmarks.npz'}")
            utt, lm, text, log = import_clip(src, uid, lms[uid], lexicon, max_gap)
            writer.add(utt, lm, text, video_src=src / "video" / f"{uid}.mp4")
            logs.append(log)
        except VsynthError as exc:
            if not skip_bad:
                raise
            excluded.append({"id": uid, "reason": str(exc)})
    return logs, excluded


def _info(src: Path) -> CorpusInfo:
    return CorpusInfo(
        name="grid_s1", fps=25.0, n_points=67, landmark_groups=_groups(src), image_size=(360, 288), channels=3,
        audio="video",
        provenance=f"GRID corpus speaker s1 (Cooke, Barker, Cunningham and Shao 2006, JASA 120(5):2421-2424), "
                   f"imported by vsynth from {src}; landmarks: MediaPipe FaceMesh; phones: pocketsphinx forced "
                   f"alignment within GRID's word boundaries",
        licence="CC BY 4.0 (doi:10.5281/zenodo.3625687)")


def import_grid(src, out, jobs: int = 2, max_gap: int = 5, skip_bad: bool = True, limit: int | None = None,
                ids: list[str] | None = None):
    """Import GRID clips from ``src`` into a corpus at ``out`` (see the module docstring).

    Parameters
    ----------
    src : path
        A GRID folder with ``utterances.txt``, ``align/``, ``video/``, ``landmarks.npz`` and ``landmarks.json``.
    out : path
        The corpus directory.
    jobs : int
        Worker processes (1: none).
    max_gap : int
        See :func:`interpolate_gaps`.
    skip_bad : bool
        Exclude a clip that fails (logged with its reason) rather than raise.
    limit : int, optional
        Import only the first ``limit`` clips.
    ids : list of str, optional
        The clips to import, instead of ``utterances.txt``'s.

    Returns
    -------
    corpus : Corpus
        Splits by :func:`~common.corpus.assign_splits` over the imported clips.
    report : dict
        :func:`summarise`'s summary (also in ``info.stats``, without ``clips``); the full log, with the
        excluded clips and each clip's entry, is written to ``import_log.json``.

    Raises
    ------
    CorpusError
        If ``jobs`` is under 1 or ``src`` lacks one of the files above; with ``skip_bad=False``, a clip's
        :class:`VsynthError`.

    Examples
    --------
    A folder that is not GRID's is refused before anything is written; an import needs GRID's videos, so it
    is not run here (``grid_s1/`` stands for a GRID folder):

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     try:
    ...         import_grid(d, Path(d, "corpus"))
    ...     except CorpusError as exc:
    ...         print(str(exc).replace(d, "SRC"))
    SRC: not a GRID folder (utterances.txt is missing); see shared/data/grid_s1/README.md
    >>> with tempfile.TemporaryDirectory() as d:                                            # doctest: +SKIP
    ...     corpus, report = import_grid("grid_s1/", Path(d, "corpus"), jobs=1, limit=2)
    ...     len(corpus), report["imported"], report["excluded"], sorted(corpus.info.landmark_groups)
    (2, 2, 0, ['inner_lip', 'jaw', 'outer_lip', 'reference'])
    """
    src = Path(src)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise CorpusError(f"jobs must be a whole number of worker processes, 1 or more; got {jobs!r}")
    for need in ("utterances.txt", "align", "video", "landmarks.npz", "landmarks.json"):
        if not (src / need).exists():
            raise CorpusError(f"{src}: not a GRID folder ({need} is missing); see shared/data/grid_s1/README.md")
    t0 = time.perf_counter()
    all_ids = ids or [l.strip() for l in (src / "utterances.txt").read_text().split() if l.strip()]
    if limit:
        all_ids = all_ids[:limit]
    CorpusWriter(out, _info(src))
    chunks = [(str(src), str(out), all_ids[j::jobs], max_gap, skip_bad) for j in range(jobs)]
    logs, excluded = [], []
    if jobs == 1:
        results = list(map(_work, chunks))
    else:
        with process_pool(jobs) as pool:            # shut down on a worker's error too
            results = list(pool.map(_work, chunks))
    for lg, ex in results:
        logs += lg
        excluded += ex
    ok = {lg["id"] for lg in logs}
    info = _info(src)
    from .store import assign_splits

    corpus = CorpusWriter(out, info).finish(assign_splits(sorted(ok)))
    report = summarise(logs, excluded, time.perf_counter() - t0)
    info.stats.update({k: v for k, v in report.items() if k != "clips"})
    CorpusWriter(out, info).finish(corpus.splits)
    atomic_write_text(Path(out) / "import_log.json", json.dumps(
        {"summary": report, "excluded": excluded, "clips": logs}, indent=1) + "\n")
    return corpus, report


def summarise(logs, excluded, seconds: float) -> dict:
    """Import statistics: counts, time, and the aligner's word-boundary error against GRID's (ms).

    Parameters
    ----------
    logs : list of dict
        :func:`import_clip`'s log entries.
    excluded : list of dict
        The excluded clips.
    seconds : float
        The import's duration.

    Returns
    -------
    dict
        ``imported``, ``excluded``, ``fallback`` (counts), ``seconds``, and the median and 95th percentile of
        ``first_word_start_error_ms`` (the first word's start) and ``other_boundary_error_ms`` (every other
        word start and end); None where no clip was aligned.

    Examples
    --------
    >>> logs = [{"id": "a", "aligner_words": [[0.1, 0.5], [0.5, 0.9]], "grid_words": [[0.2, 0.5], [0.52, 0.9]]},
    ...         {"id": "b", "fallback": "no audio"}]
    >>> r = summarise(logs, [{"id": "c", "reason": "too short"}], 12.34)
    >>> r["imported"], r["excluded"], r["fallback"], r["seconds"]
    (2, 1, 1, 12.3)
    >>> r["first_word_start_error_ms"], r["other_boundary_error_ms"]
    ({'median': 100.0, 'p95': 100.0}, {'median': 0.0, 'p95': 18.0})
    """
    first, rest = [], []
    for lg in logs:
        if "aligner_words" not in lg:
            continue
        for k, (a, g) in enumerate(zip(lg["aligner_words"], lg["grid_words"])):
            errs = [abs(a[0] - g[0]) * 1000, abs(a[1] - g[1]) * 1000]
            (first if k == 0 else rest).append(errs[0])
            rest.append(errs[1])
    pct = lambda x, q: round(float(np.percentile(x, q)), 1) if x else None  # noqa: E731
    return {"imported": len(logs), "excluded": len(excluded),
            "fallback": sum("fallback" in lg for lg in logs), "seconds": round(seconds, 1),
            "first_word_start_error_ms": {"median": pct(first, 50), "p95": pct(first, 95)},
            "other_boundary_error_ms": {"median": pct(rest, 50), "p95": pct(rest, 95)}}
