"""Import of a user's own recordings: videos + TextGrids + landmark files, into the corpus format.

A source folder holds, per utterance ``ID``:

- ``ID.mp4`` (or ``.mov``, ``.avi``, ``.mkv``): the video; every video must have the same frame rate;
- ``ID.TextGrid``: ``words`` and ``phones`` tiers, e.g. from the Montreal Forced Aligner;
- landmarks as ``ID.npy`` / ``ID.npz`` (an array ``(n_frames, n_points, 2)``; in an npz the array named
  ``landmarks``, or the only one) or ``ID.csv`` (one row per frame: ``x0,y0,x1,y1,...``; a header line is
  skipped); with ``track=True`` a video without landmarks is tracked by MediaPipe FaceMesh (the optional
  extra ``pip install 'vsynth[track]'``: mediapipe 0.10.14, the release GRID's landmarks were made with,
  whose wheel ships the face-mesh model, so nothing is downloaded at run time; 0.10.30 and later have no
  ``mp.solutions``), giving the 67 points of the GRID layout and their depth (``depth.npy``);
- optionally ``ID.txt``, the transcript (else the TextGrid's words).

Landmark groups are given as ``{"outer_lip": [0, 20], ...}`` (point index ranges); by default all points are
one group ``"all"``. Short NaN runs in landmarks are interpolated as for GRID.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from ..errors import VsynthError
from ..labels import load_textgrid
from .grid import interpolate_gaps
from .store import CorpusError, CorpusInfo, CorpusWriter

VIDEO_EXTS = (".mp4", ".mov", ".avi", ".mkv")

# MediaPipe FaceMesh indices of the 67 points of the GRID layout (outer lip 20, inner lip 20, jaw 21,
# reference 6), as listed in shared/data/grid_s1/landmarks.json.
MEDIAPIPE_67 = (61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
                78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95,
                234, 93, 132, 58, 172, 136, 150, 149, 176, 148, 152, 377, 400, 378, 379, 365, 397, 288, 361,
                323, 454, 1, 4, 6, 168, 33, 263)
MEDIAPIPE_GROUPS = {"outer_lip": [0, 20], "inner_lip": [20, 40], "jaw": [40, 61], "reference": [61, 67]}


def read_landmark_file(path: Path, uid: str) -> np.ndarray:
    """``(n_frames, n_points, 2)`` float32 from ``.npy``, ``.npz`` or ``.csv``.

    Parameters
    ----------
    path : Path
        An ``.npy``, an ``.npz`` (the array ``landmarks``, or its only one) or a CSV (one row
        ``x0,y0,x1,y1,...`` per frame; a first line that does not start with a number is a header). Any other
        suffix is read as CSV.
    uid : str
        The utterance, for the error messages.

    Returns
    -------
    float32 array ``(n_frames, n_points, 2)``

    Raises
    ------
    CorpusError
        If the file is missing, truncated or unreadable, a CSV row is not numbers or not as long as the first,
        an npz holds several arrays none named ``landmarks``, or the array is not ``(n_frames, n_points, 2)``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = Path(d, "u0.csv").write_text("x0,y0,x1,y1\\n1,2,3,4\\n5,6,7,8\\n")
    ...     read_landmark_file(Path(d, "u0.csv"), "u0").tolist()
    [[[1.0, 2.0], [3.0, 4.0]], [[5.0, 6.0], [7.0, 8.0]]]
    """
    try:
        if path.suffix == ".npy":
            arr = np.load(path, allow_pickle=False)
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                key = "landmarks" if "landmarks" in z.files else (z.files[0] if len(z.files) == 1 else None)
                if key is None:
                    raise CorpusError(f"utterance {uid}: {path} holds {z.files}; name the array 'landmarks'")
                arr = z[key]
        else:
            rows = []
            with open(path, newline="") as f:
                for lineno, row in enumerate(csv.reader(f), 1):
                    if not row or (lineno == 1 and not _numeric(row[0])):
                        continue
                    try:
                        rows.append([float(x) for x in row])
                    except ValueError:
                        raise CorpusError(f"{path}:{lineno}: utterance {uid}: landmark row has a value that "
                                          f"is not a number") from None
                    if len(rows[-1]) % 2 or len(rows[-1]) != len(rows[0]):
                        raise CorpusError(f"{path}:{lineno}: utterance {uid}: expected {len(rows[0])} values "
                                          f"(x,y pairs) per row, found {len(rows[-1])}")
            if not rows:
                raise CorpusError(f"utterance {uid}: {path} holds no landmark rows")
            arr = np.array(rows).reshape(len(rows), -1, 2)
    except CorpusError:
        raise
    except (OSError, ValueError, EOFError) as exc:
        raise CorpusError(f"utterance {uid}: cannot read landmarks {path} ({exc}); the file is missing or "
                          f"truncated") from None
    arr = np.asarray(arr, dtype=np.float32)
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise CorpusError(f"utterance {uid}: landmarks in {path} have shape {arr.shape}, expected "
                          f"(n_frames, n_points, 2)")
    return arr


def _numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def track_mediapipe(frames: np.ndarray, where: str = "video") -> tuple[np.ndarray, np.ndarray]:
    """67 GRID-layout landmarks ``(n, 67, 2)`` per frame with MediaPipe FaceMesh (tracking mode, as GRID's were
    made) and their depth ``(n, 67)`` in the same pixel units, larger towards the camera; NaN where no face.

    Parameters
    ----------
    frames : uint8 array ``(n, h, w, 3)`` (RGB) or ``(n, h, w)`` (gray)
    where : str
        What the error message names.

    Returns
    -------
    landmarks : float32 array ``(n, 67, 2)``
        Pixels, in the order of :data:`MEDIAPIPE_67` (groups :data:`MEDIAPIPE_GROUPS`).
    depth : float32 array ``(n, 67)``

    Raises
    ------
    CorpusError
        If MediaPipe, or its ``mp.solutions.face_mesh``, is not installed (``pip install 'vsynth[track]'``).

    Examples
    --------
    MediaPipe is an optional extra, so the tracking is not run here; blank frames have no face:

    >>> len(MEDIAPIPE_67), MEDIAPIPE_GROUPS["outer_lip"]
    (67, [0, 20])
    >>> lm, depth = track_mediapipe(np.zeros((2, 64, 64), np.uint8))      # doctest: +SKIP
    >>> lm.shape, depth.shape, bool(np.isnan(lm).all())                    # doctest: +SKIP
    ((2, 67, 2), (2, 67), True)
    """
    try:
        import mediapipe as mp

        face_mesh = mp.solutions.face_mesh
    except (ImportError, AttributeError):
        raise CorpusError(f"{where}: landmark tracking needs MediaPipe with its face-mesh solution: "
                          f"pip install 'vsynth[track]' (mediapipe 0.10.14)") from None
    h, w = frames.shape[1:3]
    out = np.full((len(frames), len(MEDIAPIPE_67), 2), np.nan, dtype=np.float32)
    depth = np.full((len(frames), len(MEDIAPIPE_67)), np.nan, dtype=np.float32)
    import warnings

    with warnings.catch_warnings(), face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1) as mesh:
        # mediapipe 0.10.14 calls a protobuf API that newer protobuf releases deprecate, once per frame
        warnings.filterwarnings("ignore", message="SymbolDatabase.GetPrototype", category=UserWarning)
        for i, frame in enumerate(frames):
            rgb = frame if frame.ndim == 3 else np.repeat(frame[..., None], 3, axis=2)
            res = mesh.process(np.ascontiguousarray(rgb))
            if res.multi_face_landmarks:
                lm = res.multi_face_landmarks[0].landmark
                out[i] = [(lm[k].x * w, lm[k].y * h) for k in MEDIAPIPE_67]
                depth[i] = [-lm[k].z * w for k in MEDIAPIPE_67]
    return out, depth


def import_folder(src, out, name: str | None = None, groups: dict | None = None, skip_bad: bool = False,
                  track: bool = False, max_gap: int = 5, licence: str = "", provenance: str = ""):
    """Import ``src`` (see the module docstring) into a corpus at ``out``.

    Parameters
    ----------
    src : path
        The source folder.
    out : path
        The corpus directory.
    name : str, optional
        The corpus's name; default the folder's name.
    groups : dict of str -> [int, int], optional
        Landmark groups (point index ranges); default ``{"all": [0, n_points]}``, or :data:`MEDIAPIPE_GROUPS`
        if an utterance was tracked by the time the first one is written.
    skip_bad : bool
        Skip an utterance that fails (reported with its reason) rather than raise.
    track : bool
        Track the videos that have no landmark file with :func:`track_mediapipe`.
    max_gap : int
        See :func:`common.corpus.grid.interpolate_gaps`.
    licence, provenance : str
        Stored in ``corpus.json`` (``provenance`` defaults to "imported by vsynth from SRC").

    Returns
    -------
    corpus : Corpus
        Splits by :func:`~common.corpus.assign_splits`.
    report : dict
        ``imported`` (the corpus's utterances), ``skipped`` (``[{"id", "reason"}]``), ``seconds``.

    Raises
    ------
    CorpusError
        If ``src`` is not a folder or holds no video or TextGrid, or every utterance was skipped; with
        ``skip_bad=False``, the first utterance's error (no video, labels or landmarks, another frame rate or
        number of points than the first, landmarks not as long as the video, labels that do not fit it).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from common.labels import Interval, Utterance, write_textgrid
    >>> from common.video import write_video
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("hi", 1, 3)],
    ...     [Interval("sil", 0, 1), Interval("hh", 1, 2), Interval("ay", 2, 3, 1), Interval("sil", 3, 4)])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     src = Path(d, "src")
    ...     src.mkdir()
    ...     write_textgrid(utt, src / "u0.TextGrid")
    ...     _ = write_video(src / "u0.mp4", np.zeros((4, 32, 32, 3), np.uint8), 25.0)
    ...     np.save(src / "u0.npy", np.ones((4, 5, 2)))
    ...     _ = (src / "u1.TextGrid").write_text("labels without a video")
    ...     corpus, report = import_folder(src, Path(d, "out"), skip_bad=True)
    ...     len(corpus), corpus.info.landmark_groups, corpus.landmarks("u0").shape, report["skipped"][0]["id"]
    (1, {'all': [0, 5]}, (4, 5, 2), 'u1')
    """
    from ..video import read_video, video_info

    src = Path(src)
    if not src.is_dir():
        raise CorpusError(f"{src}: source folder not found")
    t0 = time.perf_counter()
    ids = sorted({p.stem for p in src.iterdir() if p.suffix in VIDEO_EXTS + (".TextGrid",)})
    if not ids:
        raise CorpusError(f"{src}: no videos or TextGrids found")
    skipped, writer, info, fps_seen = [], None, None, None
    for uid in ids:
        try:
            video = next((src / f"{uid}{e}" for e in VIDEO_EXTS if (src / f"{uid}{e}").is_file()), None)
            if video is None:
                raise CorpusError(f"utterance {uid}: no video ({'/'.join(VIDEO_EXTS)}) beside {uid}.TextGrid; "
                                  f"add it or remove the labels")
            tg = src / f"{uid}.TextGrid"
            if not tg.is_file():
                raise CorpusError(f"utterance {uid}: labels {tg} are missing; align the audio (e.g. with the "
                                  f"Montreal Forced Aligner) first")
            vi = video_info(video)
            if fps_seen is None:
                fps_seen = vi["fps"]
            elif abs(vi["fps"] - fps_seen) > 0.01:
                raise CorpusError(f"utterance {uid}: video is {vi['fps']:g} fps but earlier videos are "
                                  f"{fps_seen:g} fps; re-encode it to {fps_seen:g} fps")
            lm_path = next((src / f"{uid}{e}" for e in (".npy", ".npz", ".csv") if (src / f"{uid}{e}").is_file()),
                           None)
            depth = None
            if lm_path is not None:
                lm = read_landmark_file(lm_path, uid)
            elif track:
                lm, depth = track_mediapipe(read_video(video, gray=False), where=f"utterance {uid}")
                groups = groups or MEDIAPIPE_GROUPS
            else:
                raise CorpusError(f"utterance {uid}: no landmarks ({uid}.npy/.npz/.csv); add them or use --track")
            if lm.shape[0] != vi["n_frames"]:
                raise CorpusError(f"utterance {uid}: {lm.shape[0]} landmark frames but the video has "
                                  f"{vi['n_frames']} frames")
            lm = interpolate_gaps(lm, max_gap, uid)
            if depth is not None:
                depth = interpolate_gaps(depth[..., None], max_gap, uid)[..., 0]
            text_file = src / f"{uid}.txt"
            text = text_file.read_text().strip() if text_file.is_file() else ""
            try:
                utt = load_textgrid(tg, vi["fps"], id=uid, text=text, n_frames=vi["n_frames"])
            except VsynthError as exc:
                raise CorpusError(f"utterance {uid}: {exc} (labels may end after the video's "
                                  f"{vi['n_frames']} frames)") from None
            if writer is None:
                info = CorpusInfo(name=name or src.name, fps=vi["fps"], n_points=lm.shape[1],
                                  landmark_groups=groups or {"all": [0, lm.shape[1]]},
                                  image_size=(vi["width"], vi["height"]), channels=3, audio="video",
                                  provenance=provenance or f"imported by vsynth from {src}", licence=licence)
                writer = CorpusWriter(out, info)
            if lm.shape[1] != info.n_points:
                raise CorpusError(f"utterance {uid}: {lm.shape[1]} landmarks per frame, earlier utterances have "
                                  f"{info.n_points}")
            if video.suffix == ".mp4":
                writer.add(utt, lm, text or utt.text, video_src=video, depth=depth)
            else:
                writer.add(utt, lm, text or utt.text, frames=read_video(video, gray=False), depth=depth)
        except VsynthError as exc:
            if not skip_bad:
                raise
            skipped.append({"id": uid, "reason": str(exc)})
    if writer is None:
        raise CorpusError(f"{src}: every utterance was skipped: " + "; ".join(s["reason"] for s in skipped[:3]))
    corpus = writer.finish()
    return corpus, {"imported": len(corpus), "skipped": skipped, "seconds": round(time.perf_counter() - t0, 1)}
