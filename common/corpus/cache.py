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
AAM (always of the default parameters) by the corpus's key and the AAM file format version; tracks by the
corpus's key and a digest of the AAM's parameters and fitted components.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from ..errors import ModelFileError
from ..files import as_cache
from ..npzfile import load_checked, save_checked


def corpus_key(corpus) -> str:
    """A digest of a corpus's content manifest (see the module docstring), computed once per loaded corpus.

    Parameters
    ----------
    corpus : Corpus

    Returns
    -------
    str
        16 hex digits of the SHA-256 of the manifest, the splits and ``corpus.json``; kept on the corpus
        object (``corpus._content_key``).

    Examples
    --------
    >>> import json, tempfile, types
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "corpus.json").write_text("{}")
    ...     a = types.SimpleNamespace(root=Path(d), splits={"train": ["u0"]}, manifest=lambda: [])   # stand-ins
    ...     b = types.SimpleNamespace(root=Path(d), splits={"train": ["u1"]}, manifest=lambda: [])
    ...     len(corpus_key(a)), corpus_key(a) == corpus_key(b)
    (16, False)
    """
    key = getattr(corpus, "_content_key", None)
    if key is None:
        h = hashlib.sha256(json.dumps(corpus.manifest()).encode())
        h.update(json.dumps(corpus.splits, sort_keys=True).encode())
        h.update((corpus.root / "corpus.json").read_bytes())
        key = corpus._content_key = h.hexdigest()[:16]
    return key


def aam_key(aam) -> str:
    """A digest of what an AAM's tracks depend on: its parameters and fitted components.

    Parameters
    ----------
    aam : AAM
        A built model.

    Returns
    -------
    str
        12 hex digits.

    Examples
    --------
    >>> import numpy as np
    >>> from common.examples import toy_aam
    >>> aam, _, _ = toy_aam(6)
    >>> len(aam_key(aam)), aam_key(aam) == aam_key(aam)
    (12, True)
    """
    h = hashlib.sha256(json.dumps(aam.get_params(), sort_keys=True, default=str).encode())
    for a in (aam.comb_components_, aam.shape_components_, aam.comb_mean_):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(str(aam.head_pose_).encode())
    return h.hexdigest()[:12]


def corpus_aam(corpus, log=print, cache=None):
    """The AAM of a corpus's training split (default parameters), built once and kept under ``aam/`` of
    ``cache`` (:class:`common.files.Cache`); returns ``(aam, path)``.

    A cached file that cannot be loaded (:class:`~common.errors.ModelFileError`) is deleted and the model
    built again.

    Parameters
    ----------
    corpus : Corpus
    log : callable
        Takes the progress message (``print`` by default).
    cache : Cache, path or None
        See :func:`common.files.as_cache`.

    Returns
    -------
    aam : AAM
    path : Path
        Its file, named by the corpus name, :func:`corpus_key` and the AAM file format version.

    Examples
    --------
    A build with the default parameters takes seconds even on a few frames, so it is not run here; a model
    already at its path (here a stand-in, :func:`common.examples.toy_aam`'s, saved there) is loaded, not built:

    >>> import tempfile
    >>> from common.aam.model import FORMAT_VERSION
    >>> from common.examples import toy_aam, toy_corpus
    >>> from common.files import Cache
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus, cache = toy_corpus(d.name + "/toy"), Cache(d.name + "/cache")
    >>> aam, path = corpus_aam(corpus, cache=cache)             # doctest: +SKIP
    building the AAM of toy (1 training utterances) ...
    >>> kept = cache / "aam" / f"toy-{corpus_key(corpus)}-v{FORMAT_VERSION}.npz"
    >>> toy_aam(6)[0].save(kept)
    >>> aam, path = corpus_aam(corpus, cache=cache)             # found: nothing built, nothing printed
    >>> path == kept, aam.template_width
    (True, 40)
    >>> d.cleanup()
    """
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
    """AAM tracks of utterances ``{id: (n_frames, n_dims)}``, projected once per (AAM, corpus) and cached.

    Utterances missing from the cached file are projected and the file rewritten with them; a damaged file
    is deleted and rebuilt.

    Parameters
    ----------
    corpus : Corpus
    aam : AAM
    ids : list of str
    log : callable
    cache : Cache, path or None

    Returns
    -------
    dict
        Id -> array ``(n_frames, n_components)``, in the order of ``ids``.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from common.examples import toy_aam, toy_corpus
    >>> aam, _, _ = toy_aam(6)                                 # an AAM of six frames of the virtual face
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus = toy_corpus(d.name + "/toy")                  # one utterance over those frames
    >>> tracks = corpus_tracks(corpus, aam, ["u0"], log=print, cache=d.name + "/cache")
    projecting 1 utterances onto the AAM ...
    >>> again = corpus_tracks(corpus, aam, ["u0"], log=print, cache=d.name + "/cache")   # from the cache
    >>> tracks["u0"].shape == (6, aam.n_components_), bool(np.array_equal(again["u0"], tracks["u0"]))
    (True, True)
    >>> d.cleanup()
    """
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
    utterance also carries its recording (16 kHz mono), for the systems on audio features.

    Parameters
    ----------
    corpus : Corpus
    split : str
    aam : AAM, optional
        None: :func:`corpus_aam`.
    log : callable
    audio : bool
    cache : Cache, path or None

    Returns
    -------
    X : list of Utterance
    y : list of arrays ``(n_frames_i, n_components)``

    Raises
    ------
    VsynthError
        With ``audio``, if the corpus has no audio.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from common.examples import toy_aam, toy_corpus
    >>> aam, _, _ = toy_aam(6)                                 # an AAM of six frames of the virtual face
    >>> d = tempfile.TemporaryDirectory()
    >>> corpus = toy_corpus(d.name + "/toy")                  # one utterance over those frames
    >>> X, y = corpus_data(corpus, "train", aam=aam, log=lambda msg: None, cache=d.name + "/cache")
    >>> len(X), X[0].id, X[0].reference is y[0], y[0].shape == (6, aam.n_components_)
    (1, 'u0', True, True)
    >>> d.cleanup()
    """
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
