"""The on-disk corpus format, its writer and its loader.

Layout::

    CORPUS/
      corpus.json            name, fps, landmark count and groups, image size, audio, provenance, licence
      splits.json            {"train": [ids], "val": [ids], "test": [ids]}
      utterances/ID/
        transcript.txt       the words as spoken (one line)
        labels.TextGrid      words and phones tiers (Praat long format), optional visemes / dvs tiers
        landmarks.npy        float32 (n_frames, n_points, 2), pixels, x right, y down
        depth.npy            optional float32 (n_frames, n_points): the tracker's depth of each landmark, in
                             the same pixel units, larger towards the camera (MediaPipe's z, negated)
        video.mp4            H.264, n_frames frames at fps; audio inside it when corpus.json says
                             "audio": "video", as audio.wav beside it when "wav", none when "none"

``corpus.json`` keys: ``format`` ("vsynth-corpus"), ``format_version``, ``name``, ``fps``, ``n_points``,
``landmark_groups`` (name -> [first, end) point index range), ``image_size`` ([width, height]),
``channels`` (1 gray or 3 RGB), ``audio``, ``provenance``, ``licence``, and free-form ``stats``.

Every utterance directory is written under a temporary name and renamed when complete, so an interrupted
import or generation leaves only whole utterances (temporary ``.*.tmp`` directories are removed on the next
run). ``corpus.json`` and ``splits.json`` are written last, through a rename.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..audio import RATE
from ..errors import VsynthError
from ..files import atomic_dir
from ..labels import Utterance, atomic_write_text, load_textgrid, write_textgrid

FORMAT_VERSION = 1
SPLITS = ("train", "val", "test")


class CorpusError(VsynthError):
    """A corpus (or one utterance of it) that is missing or inconsistent.

    Examples
    --------
    >>> issubclass(CorpusError, VsynthError)
    True
    """


@dataclass
class CorpusInfo:
    """What ``corpus.json`` says (its keys, and these attributes, in the module docstring).

    Parameters
    ----------
    name : str
    fps : float
    n_points : int
    landmark_groups : dict
        Group name -> ``[first, end)`` point index range.
    image_size : tuple ``(width, height)``
    channels, audio, provenance, licence, stats
        1 or 3; ``"none"``, ``"video"`` or ``"wav"``; free text; free text; a free-form dict.

    Examples
    --------
    >>> info = CorpusInfo("toy", 25.0, 34, {"jaw": [0, 10]}, (128, 112))
    >>> CorpusInfo.from_json(info.to_json(), "corpus.json") == info
    True
    """
    name: str
    fps: float
    n_points: int
    landmark_groups: dict
    image_size: tuple[int, int]
    channels: int = 1
    audio: str = "none"
    provenance: str = ""
    licence: str = ""
    stats: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """The ``corpus.json`` dict (with ``format`` and ``format_version``).

        Returns
        -------
        dict
        """
        return {"format": "vsynth-corpus", "format_version": FORMAT_VERSION, "name": self.name, "fps": self.fps,
                "n_points": self.n_points, "landmark_groups": self.landmark_groups,
                "image_size": list(self.image_size), "channels": self.channels, "audio": self.audio,
                "provenance": self.provenance, "licence": self.licence, "stats": self.stats}

    @classmethod
    def from_json(cls, data: dict, where: str) -> "CorpusInfo":
        """Read a ``corpus.json`` dict (``where``: the file, for messages).

        Returns
        -------
        CorpusInfo

        Raises
        ------
        CorpusError
            Not a vsynth corpus description, another format version, or a field missing or mangled.
        """
        if data.get("format") != "vsynth-corpus":
            raise CorpusError(f"{where}: not a vsynth corpus description (format = {data.get('format')!r})")
        if data.get("format_version") != FORMAT_VERSION:
            raise CorpusError(f"{where}: corpus format version {data.get('format_version')}, this vsynth reads "
                              f"{FORMAT_VERSION}; re-import or regenerate the corpus")
        try:
            return cls(name=str(data["name"]), fps=float(data["fps"]), n_points=int(data["n_points"]),
                       landmark_groups={k: list(v) for k, v in data["landmark_groups"].items()},
                       image_size=tuple(int(x) for x in data["image_size"]), channels=int(data.get("channels", 1)),
                       audio=str(data.get("audio", "none")), provenance=str(data.get("provenance", "")),
                       licence=str(data.get("licence", "")), stats=dict(data.get("stats", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise CorpusError(f"{where}: corpus.json lacks or mangles a field ({exc})") from None


def assign_splits(ids, seed: int = 0, fractions=(0.8, 0.1, 0.1)) -> dict[str, list[str]]:
    """Deterministic train/val/test split by utterance id (a seeded hash order), 80:10:10 by default.

    Parameters
    ----------
    ids : iterable of str
    seed : int
    fractions : (train, val, test)
        Val and test sizes are rounded; train takes the rest.

    Returns
    -------
    dict
        ``train``, ``val``, ``test``: sorted lists of ids.

    Examples
    --------
    >>> splits = assign_splits([f"u{k}" for k in range(10)])
    >>> {k: len(v) for k, v in splits.items()}, splits["test"]
    ({'train': 8, 'val': 1, 'test': 1}, ['u9'])
    """
    ids = sorted(ids)
    key = lambda u: hashlib.sha256(f"{seed}:{u}".encode()).hexdigest()  # noqa: E731
    order = sorted(ids, key=key)
    n = len(order)
    n_val = int(round(fractions[1] * n))
    n_test = int(round(fractions[2] * n))
    n_train = n - n_val - n_test
    return {"train": sorted(order[:n_train]), "val": sorted(order[n_train:n_train + n_val]),
            "test": sorted(order[n_train + n_val:])}


class CorpusWriter:
    """Writes a corpus utterance by utterance (see the module docstring).

    Parameters
    ----------
    root : path
        The corpus directory; created if missing. Existing complete utterances are kept (``resume``).
    info : CorpusInfo

    Attributes
    ----------
    root : Path
    info : CorpusInfo

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     CorpusWriter(d, CorpusInfo("toy", 25.0, 34, {}, (128, 112))).has("u0")    # see Corpus for more
    False
    """

    def __init__(self, root, info: CorpusInfo):
        self.root = Path(root)
        self.info = info
        (self.root / "utterances").mkdir(parents=True, exist_ok=True)
        for stale in (self.root / "utterances").glob(".*.tmp"):
            shutil.rmtree(stale, ignore_errors=True)

    def has(self, uid: str) -> bool:
        """Whether utterance ``uid`` is written (its ``video.mp4`` exists): bool."""
        return (self.root / "utterances" / uid / "video.mp4").is_file()

    def add(self, utt: Utterance, landmarks: np.ndarray, transcript: str, frames=None, video_src=None,
            audio=None, depth=None) -> None:
        """Write one utterance atomically.

        Parameters
        ----------
        utt : Utterance
            Its labels; ``utt.id`` names it.
        landmarks : array (n_frames, n_points, 2)
            Must fit ``utt.n_frames`` and ``info.n_points``, and be finite (else :class:`CorpusError`).
        transcript : str
        depth : float array (n_frames, n_points), optional
            Landmark depth where the tracker gives it (``depth.npy``).
        frames : uint8 array (n, h, w[, 3]), optional
            Encoded to ``video.mp4``; or give ``video_src``, an mp4 to copy (one of them, else :class:`CorpusError`).
        audio : (samples, rate) or path, optional
            Muxed into the video (``info.audio == "video"``) or written as ``audio.wav`` (``"wav"``).

        Returns
        -------
        None
        """
        from ..video import write_video
        from ..audio import write_wav

        uid = utt.id
        lm = np.asarray(landmarks, dtype=np.float32)
        if lm.shape != (utt.n_frames, self.info.n_points, 2):
            raise CorpusError(f"utterance {uid}: landmarks have shape {lm.shape}, expected "
                              f"({utt.n_frames}, {self.info.n_points}, 2) to match its labels")
        if not np.all(np.isfinite(lm)):
            raise CorpusError(f"utterance {uid}: landmarks contain NaN or inf; interpolate or drop the frames")
        if depth is not None:
            depth = np.asarray(depth, dtype=np.float32)
            if depth.shape != lm.shape[:2]:
                raise CorpusError(f"utterance {uid}: depth has shape {depth.shape}, expected {lm.shape[:2]}")
            if not np.all(np.isfinite(depth)):
                raise CorpusError(f"utterance {uid}: depth contains NaN or inf; interpolate or drop the frames")
        with atomic_dir(self.root / "utterances" / uid) as tmp:
            (tmp / "transcript.txt").write_text(transcript.strip() + "\n")
            write_textgrid(utt, tmp / "labels.TextGrid")
            np.save(tmp / "landmarks.npy", lm)
            if depth is not None:
                np.save(tmp / "depth.npy", depth)
            mux = audio if self.info.audio == "video" else None
            if frames is not None:
                write_video(tmp / "video.mp4", frames, self.info.fps, audio=mux)
            elif video_src is not None:
                shutil.copyfile(video_src, tmp / "video.mp4")
            else:
                raise CorpusError(f"utterance {uid}: no frames and no video to store")
            if audio is not None and self.info.audio == "wav":
                if isinstance(audio, (str, Path)):
                    shutil.copyfile(audio, tmp / "audio.wav")
                else:
                    write_wav(tmp / "audio.wav", *audio)

    def finish(self, splits: dict[str, list[str]] | None = None, seed: int = 0) -> "Corpus":
        """Write ``splits.json`` (``splits``, or :func:`assign_splits` with ``seed``) and ``corpus.json``.

        Returns
        -------
        Corpus
            The corpus written; :class:`CorpusError` if no utterance was.
        """
        ids = sorted(p.name for p in (self.root / "utterances").iterdir()
                     if p.is_dir() and not p.name.startswith("."))
        if not ids:
            raise CorpusError(f"{self.root}: no utterance was written")
        splits = splits or assign_splits(ids, seed)
        atomic_write_text(self.root / "splits.json", json.dumps(splits, indent=1) + "\n")
        self.info.stats.setdefault("n_utterances", len(ids))
        atomic_write_text(self.root / "corpus.json", json.dumps(self.info.to_json(), indent=1) + "\n")
        return Corpus(self.root)


class Corpus:
    """A corpus on disk (see the module docstring); see :func:`load_corpus`.

    Frames are decoded lazily, per utterance, and kept in a small in-memory cache (the last 16 clips);
    labels and landmarks are read on first use and kept. The methods that take ``uid`` raise
    :class:`CorpusError`, naming it, where its files are missing or do not fit each other.

    Parameters
    ----------
    root : path
        A corpus directory (:class:`CorpusError` if it has no readable ``corpus.json``, ``splits.json``).

    Attributes
    ----------
    root : Path
    info : CorpusInfo
    splits : dict
        ``train``, ``val``, ``test`` id lists.
    ids : list of str
        Every utterance of the splits, sorted.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from common.corpus import face
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("hi", 1, 5)], [Interval("sil", 0, 1),
    ...     Interval("hh", 1, 3), Interval("ay", 3, 5, 1), Interval("sil", 5, 6)])
    >>> lm = face.landmarks(np.full((6, 8), 0.3))                # six frames of the virtual face
    >>> frames = np.stack([face.render(p, np.full(8, 0.3)) for p in lm])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     writer = CorpusWriter(d, CorpusInfo("toy", 25.0, 34, dict(face.GROUPS), (128, 112)))
    ...     writer.add(utt, lm, "hi", frames=frames)
    ...     corpus = Corpus(writer.finish({"train": ["u0"], "val": [], "test": []}).root)
    ...     corpus.check("u0")
    ...     (corpus.split("train"), corpus.utterance("u0").n_frames, corpus.landmarks("u0").shape,
    ...      corpus.frames("u0").shape, corpus.depth("u0"), corpus.audio("u0"), len(corpus.manifest()))
    (['u0'], 6, (6, 34, 2), (6, 112, 128), None, None, 6)
    """

    def __init__(self, root):
        self.root = Path(root)
        meta = self.root / "corpus.json"
        if not meta.is_file():
            raise CorpusError(f"{self.root}: not a corpus (no corpus.json); create one with 'vsynth corpus make' "
                              f"or 'vsynth corpus import-grid'")
        try:
            self.info = CorpusInfo.from_json(json.loads(meta.read_text()), str(meta))
            splits = json.loads((self.root / "splits.json").read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CorpusError(f"{self.root}: cannot read corpus.json / splits.json ({exc})") from None
        self.splits = {k: list(splits.get(k, [])) for k in SPLITS}
        self.ids = sorted(u for k in SPLITS for u in self.splits[k])
        self._utt: dict[str, Utterance] = {}
        self._lm: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.ids)

    def manifest(self) -> list[tuple[str, int, int]]:
        """``(relative path, size, modification time in ns)`` of corpus.json, splits.json and every file of the
        corpus's utterances, sorted: what the caches built from the corpus are keyed by
        (:func:`common.corpus.cache.corpus_key`), so a file changed in place (its size or time changes, as
        make and rsync assume) makes them build anew. A missing utterance is ``("utterances/ID", -1, -1)``.

        Returns
        -------
        list of ``(str, int, int)``
        """
        out = []
        for name in ("corpus.json", "splits.json"):
            st = (self.root / name).stat()
            out.append((name, st.st_size, st.st_mtime_ns))
        for uid in self.ids:
            d = self.root / "utterances" / uid
            try:
                entries = sorted(os.scandir(d), key=lambda e: e.name)
            except OSError:
                out.append((f"utterances/{uid}", -1, -1))      # missing: its loading will say so
                continue
            for e in entries:
                if e.is_file():
                    st = e.stat()
                    out.append((f"utterances/{uid}/{e.name}", st.st_size, st.st_mtime_ns))
        return out

    def __repr__(self) -> str:
        return f"Corpus({self.info.name!r}, {len(self)} utterances, {self.root})"

    def split(self, name: str) -> list[str]:
        """Utterance ids (list of str) of ``name``: ``train``, ``val``, ``test`` or ``all`` (else
        :class:`CorpusError`)."""
        if name == "all":
            return list(self.ids)
        if name not in self.splits:
            raise CorpusError(f"unknown split {name!r}: expected one of {SPLITS + ('all',)}")
        return list(self.splits[name])

    def _dir(self, uid: str) -> Path:
        d = self.root / "utterances" / uid
        if not d.is_dir():
            raise CorpusError(f"utterance {uid}: directory {d} is missing; re-import the corpus or drop the id "
                              f"from splits.json")
        return d

    def utterance(self, uid: str) -> Utterance:
        """The :class:`~common.labels.Utterance` of ``uid`` (labels.TextGrid, with its transcript), read once."""
        if uid not in self._utt:
            d = self._dir(uid)
            text = (d / "transcript.txt").read_text().strip() if (d / "transcript.txt").is_file() else ""
            self._utt[uid] = load_textgrid(d / "labels.TextGrid", self.info.fps, id=uid, text=text)
        return self._utt[uid]

    def utterances(self, split: str = "all") -> list[Utterance]:
        """The utterances (list of :class:`~common.labels.Utterance`) of a split (see :meth:`split`)."""
        return [self.utterance(u) for u in self.split(split)]

    def landmarks(self, uid: str) -> np.ndarray:
        """Landmarks ``(n_frames, n_points, 2)`` float32 of ``uid``, checked against the labels."""
        if uid not in self._lm:
            path = self._dir(uid) / "landmarks.npy"
            try:
                lm = np.load(path, allow_pickle=False)
            except (OSError, ValueError, EOFError) as exc:
                raise CorpusError(f"utterance {uid}: cannot read {path} ({exc}); the file is missing or "
                                  f"truncated, re-import this utterance") from None
            n = self.utterance(uid).n_frames
            if lm.ndim != 3 or lm.shape[1:] != (self.info.n_points, 2):
                raise CorpusError(f"utterance {uid}: landmarks have shape {lm.shape}, expected "
                                  f"(n_frames, {self.info.n_points}, 2)")
            if lm.shape[0] != n:
                raise CorpusError(f"utterance {uid}: labels cover {n} frames but the landmark track has "
                                  f"{lm.shape[0]}; re-import this utterance")
            self._lm[uid] = lm.astype(np.float32, copy=False)
        return self._lm[uid]

    def depth(self, uid: str) -> np.ndarray | None:
        """Landmark depth ``(n_frames, n_points)`` float32 of ``uid`` where the tracker recorded it, else None."""
        path = self._dir(uid) / "depth.npy"
        if not path.is_file():
            return None
        try:
            d = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise CorpusError(f"utterance {uid}: cannot read {path} ({exc}); re-import this utterance") from None
        if d.shape != self.landmarks(uid).shape[:2]:
            raise CorpusError(f"utterance {uid}: depth has shape {d.shape}, the landmarks "
                              f"{self.landmarks(uid).shape[:2]}; re-import this utterance")
        return d.astype(np.float32, copy=False)

    def video_path(self, uid: str) -> Path:
        """The Path of ``uid``'s ``video.mp4``."""
        p = self._dir(uid) / "video.mp4"
        if not p.is_file():
            raise CorpusError(f"utterance {uid}: video {p} is missing; re-import this utterance")
        return p

    def frames(self, uid: str) -> np.ndarray:
        """Decoded frames of ``uid``, uint8 ``(n_frames, height, width)`` (gray) or ``(..., 3)``; read-only, cut to
        the labels' length.
        """
        path = self.video_path(uid)
        st = path.stat()
        frames = _decode(str(path), st.st_size, st.st_mtime_ns, self.info.channels == 1)
        n = self.utterance(uid).n_frames
        if len(frames) < n:
            raise CorpusError(f"utterance {uid}: labels end at frame {n} but the video has {len(frames)} frames")
        return frames[:n]

    def audio(self, uid: str, rate: int = RATE) -> np.ndarray | None:
        """Mono int16 audio ``(n_samples,)`` of ``uid`` at ``rate`` Hz, or None if the corpus has none."""
        from ..audio import read_audio

        if self.info.audio == "none":
            return None
        d = self._dir(uid)
        return read_audio(d / "audio.wav" if self.info.audio == "wav" else d / "video.mp4", rate)

    def check(self, uid: str) -> None:
        """Raise :class:`CorpusError` if the utterance's labels, landmarks and video (its frame rate, its length)
        disagree; else None.
        """
        from ..video import video_info

        info = video_info(self.video_path(uid))
        if abs(info["fps"] - self.info.fps) > 0.01:
            raise CorpusError(f"utterance {uid}: video is {info['fps']:g} fps but the corpus is "
                              f"{self.info.fps:g} fps; re-encode the video or fix corpus.json")
        utt = self.utterance(uid)
        self.landmarks(uid)
        if info["n_frames"] < utt.n_frames:
            raise CorpusError(f"utterance {uid}: labels end at frame {utt.n_frames} but the video has "
                              f"{info['n_frames']} frames")


@lru_cache(maxsize=16)
def _decode(path: str, size: int, mtime: int, gray: bool) -> np.ndarray:
    from ..video import read_video

    frames = read_video(path, gray=gray)
    frames.setflags(write=False)
    return frames
