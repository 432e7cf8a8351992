"""What is built from a corpus once and kept: its AAM (of the training split) and the AAM tracks of its
utterances, in a :class:`common.files.Cache` (``cache=``); and :func:`corpus_data`, the utterances and tracks
every estimator takes. (Building the AAM of a corpus takes minutes the first time: not run as a doctest.)

>>> from common.corpus import load_corpus
>>> from common.corpus.cache import corpus_data
>>> corpus = load_corpus("builtin")                       # doctest: +SKIP
>>> X, y = corpus_data(corpus, "train")                   # doctest: +SKIP

Cache keys are what the cached thing is made from: a corpus by its content manifest (``corpus.json``,
``splits.json`` and every utterance file's name, size and modification time:
:meth:`common.corpus.store.Corpus.manifest`), so a corpus changed in place at the same path builds anew; an
AAM by the corpus's key and the AAM's parameters; tracks by the corpus's key and a digest of the AAM's
parameters and fitted components.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from ..errors import ModelFileError
from ..files import as_cache
from ..npzfile import load_checked, save_checked


def corpus_key(corpus) -> str:
    """A digest of a corpus's content manifest (see the module docstring), computed once per loaded corpus."""
    key = getattr(corpus, "_content_key", None)
    if key is None:
        h = hashlib.sha256(json.dumps(corpus.manifest()).encode())
        h.update(json.dumps(corpus.splits, sort_keys=True).encode())
        h.update((corpus.root / "corpus.json").read_bytes())
        key = corpus._content_key = h.hexdigest()[:16]
    return key


def aam_key(aam) -> str:
    """A digest of what an AAM's tracks depend on: its parameters and fitted components."""
    h = hashlib.sha256(json.dumps(aam.get_params(), sort_keys=True, default=str).encode())
    for a in (aam.comb_components_, aam.shape_components_, aam.comb_mean_):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(str(aam.head_pose_).encode())
    return h.hexdigest()[:12]


def corpus_aam(corpus, log=print, cache=None):
    """The AAM of a corpus's training split (default parameters), built once and kept under ``aam/`` of
    ``cache`` (:class:`common.files.Cache`); returns ``(aam, path)``."""
    from ..aam import AAM, corpus_clips
    from ..aam.model import FORMAT_VERSION

    path = as_cache(cache) / "aam" / f"{corpus.info.name}-{corpus_key(corpus)}-v{FORMAT_VERSION}.npz"
    if path.is_file():
        try:
            return AAM.load(path), path
        except ModelFileError:
            path.unlink()
    log(f"building the AAM of {corpus.info.name} ({len(corpus.split('train'))} training utterances) ...")
    aam = AAM().fit(corpus_clips(corpus, corpus.split("train")), landmark_groups=corpus.info.landmark_groups,
                    corpus_name=corpus.info.name, fps=corpus.info.fps)
    aam.save(path)
    return aam, path


def corpus_tracks(corpus, aam, ids, log=print, cache=None) -> dict[str, np.ndarray]:
    """AAM tracks of utterances ``{id: (n_frames, n_dims)}``, projected once per (AAM, corpus) and cached."""
    path = as_cache(cache) / "tracks" / f"{corpus.info.name}-{corpus_key(corpus)}-{aam_key(aam)}.npz"
    cached = {}
    if path.is_file():
        try:
            _, cached = load_checked(path, "track cache", "it is rebuilt")
        except ModelFileError:              # damaged, or of an earlier layout: projected again
            path.unlink()
    missing = [u for u in ids if u not in cached]
    if missing:
        from tqdm import tqdm

        log(f"projecting {len(missing)} utterances onto the AAM ...")
        for u in tqdm(missing, desc="projecting", unit="utt", leave=False, disable=None):
            cached[u] = aam.project(corpus.frames(u), corpus.landmarks(u), where=f"utterance {u}")
        save_checked(path, {"format": "vsynth-tracks"}, cached)
    return {u: cached[u] for u in ids}


def corpus_data(corpus, split: str = "train", aam=None, log=print, audio: bool = False, cache=None):
    """``(utterances, tracks)`` of a split: each utterance carries its real video's AAM track as its
    ``reference`` (from which the systems on reference dynamic visemes read their DV labels), and the tracks
    are the targets (the same arrays). ``aam`` defaults to the corpus's cached AAM. With ``audio`` each
    utterance also carries its recording (16 kHz mono), for the systems on audio features."""
    from ..errors import VsynthError

    if aam is None:
        aam, _ = corpus_aam(corpus, log, cache)
    ids = corpus.split(split)
    tracks = corpus_tracks(corpus, aam, ids, log, cache)
    y = [tracks[u] for u in ids]
    X = [corpus.utterance(u).with_reference(t) for u, t in zip(ids, y)]
    if audio:
        if corpus.info.audio == "none":
            raise VsynthError(f"corpus {corpus.info.name} has no audio; a system on audio features needs a corpus "
                              f"recorded with sound (GRID has it)")
        X = [u.with_audio(corpus.audio(u.id)) for u in X]
    return X, y
