"""The built-in virtual speaker: a deterministic corpus that vsynth generates itself.

Per utterance ``k`` (generator seeded by ``(seed, k)``):

1. a sentence from :mod:`common.corpus.sentences` (chosen for diphone coverage);
2. phone timing from the front end's Klatt durations at a speaking rate drawn from U(0.85, 1.2);
3. articulatory tracks from the Cohen-Massaro model of :mod:`common.corpus.articulation`, with the
   utterance's effort N(1, 0.08) and visual lead U(30, 55) ms;
4. 34 landmarks and a grayscale 128 x 112 frame per video frame (:mod:`common.corpus.face`), under small
   smooth head motion; the stored landmarks get N(0, 0.3 px) noise on top, as a tracker would add;
5. written in the corpus format at 29.97 fps, without audio.

The default corpus (600 utterances, seed 0) is cached under ``corpora/`` of the cache
(:class:`common.files.Cache`) and is what ``load_corpus("builtin")`` returns; ``vsynth corpus make builtin OUT``
writes one anywhere.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from common.workers import process_pool

from . import articulation, face
from .store import Corpus, CorpusInfo, CorpusWriter

FPS = 29.97
GENERATOR_VERSION = 2
DEFAULT_N = 600
LANDMARK_NOISE_PX = 0.3


def default_path(n: int = DEFAULT_N, seed: int = 0, cache=None) -> Path:
    """Where the default corpus of ``n`` utterances and ``seed`` lives in ``cache``
    (:class:`common.files.Cache`).

    Parameters
    ----------
    n : int
    seed : int
    cache : Cache, path or None
        None: ``Cache()``, the user cache folder.

    Returns
    -------
    Path
        ``corpora/builtin-v{GENERATOR_VERSION}-n{n}-s{seed}`` under the cache; nothing is created.

    Examples
    --------
    >>> default_path(cache="/tmp/c"), default_path(10, seed=1, cache="/tmp/c").name
    (PosixPath('/tmp/c/corpora/builtin-v2-n600-s0'), 'builtin-v2-n10-s1')
    """
    from ..files import as_cache

    return as_cache(cache) / "corpora" / f"builtin-v{GENERATOR_VERSION}-n{n}-s{seed}"


def synthesise(text: str, uid: str, seed: int, k: int, frontend=None, rate: float | None = None):
    """One utterance of the virtual speaker.

    Parameters
    ----------
    text : str
    uid : str
        The utterance's id.
    seed, k : int
        The corpus seed and the utterance's index: its generator is seeded by ``(seed, k)``.
    frontend : FrontEnd, optional
        Only its lexicon is used: the text is timed by a new :class:`~common.text.frontend.FrontEnd` at :data:`FPS`
        with Klatt durations at the speaking rate below.
    rate : float, optional
        Speaking rate for :class:`~common.text.durations.DurationModel`; None: drawn from U(0.85, 1.2).

    Returns
    -------
    utt : Utterance
    landmarks : float32 array ``(n_frames, 34, 2)``
        Posed, with tracker-like noise.
    frames : uint8 array ``(n_frames, 112, 128)``
    params : float array ``(n_frames, 8)``
        The articulatory tracks (:data:`common.corpus.articulation.PARAMS`).

    Examples
    --------
    >>> utt, landmarks, frames, params = synthesise("a cat", "u0", seed=0, k=0)
    >>> utt.n_frames, landmarks.shape[1:], frames.shape[1:], params.shape[1:]
    (28, (34, 2), (112, 128), (8,))
    >>> bool((synthesise("a cat", "u0", 0, 0)[1] == landmarks).all())          # deterministic
    True
    """
    from common.text.durations import DurationModel
    from common.text.frontend import FrontEnd

    rng = np.random.default_rng([seed, k])
    speed = rng.uniform(0.85, 1.2) if rate is None else rate
    effort = rng.normal(1.0, 0.08)
    lead = rng.uniform(0.030, 0.055)
    fe = frontend or FrontEnd(fps=FPS)
    fe = FrontEnd(fps=FPS, lexicon=fe.lexicon, durations=DurationModel(rate=speed))
    utt = fe(text, id=uid)
    seg = articulation.segments(utt.phones, FPS, rng, effort, lead)
    params = articulation.trajectories(utt.n_frames, FPS, *seg)
    shape = face.landmarks(params)
    pose = face.head_motion(utt.n_frames, FPS, rng)
    posed = face.apply_pose(shape, *pose)
    frames = np.stack([face.render(posed[i], params[i]) for i in range(utt.n_frames)])
    noisy = (posed + rng.normal(0, LANDMARK_NOISE_PX, posed.shape)).astype(np.float32)
    return utt, noisy, frames, params


def _work(args):
    out, texts, ids, seed, ks = args
    from common.text.frontend import FrontEnd
    from common.text.lexicon import Lexicon

    fe = FrontEnd(fps=FPS, lexicon=Lexicon())
    writer = CorpusWriter(out, _info(0, seed))
    for text, uid, k in zip(texts, ids, ks):
        if writer.has(uid):
            continue
        utt, lm, frames, _ = synthesise(text, uid, seed, k, fe)
        writer.add(utt, lm, text, frames=frames)
    return len(ids)


def _info(n: int, seed: int) -> CorpusInfo:
    return CorpusInfo(
        name="builtin", fps=FPS, n_points=face.N_POINTS, landmark_groups=dict(face.GROUPS),
        image_size=(face.WIDTH, face.HEIGHT), channels=1, audio="none",
        provenance=f"virtual speaker generated by vsynth (generator v{GENERATOR_VERSION}, n={n}, seed={seed})",
        licence="MIT (generated data, no recorded material)")


def generate(out, n: int = DEFAULT_N, seed: int = 0, jobs: int | None = None, progress=None) -> Corpus:
    """Generate the virtual-speaker corpus into ``out`` (see the module docstring).

    Utterances already complete in ``out`` are kept, so an interrupted run resumes.

    Parameters
    ----------
    out : path
        The corpus directory (created if missing).
    n : int
        Number of utterances (``vs0000``, ``vs0001``, ...), sentences from
        :func:`common.corpus.sentences.generate` with ``seed``.
    seed : int
        Seeds the sentences, each utterance's draws and the splits.
    jobs : int, optional
        Worker processes; None: ``min(2, os.cpu_count())``.
    progress : callable, optional
        Called with each worker's number of utterances when it finishes (only when ``jobs > 1``).

    Returns
    -------
    Corpus
        With its diphone coverage and generation time in ``info.stats``.

    Examples
    --------
    Two utterances take about a second (rendering, and the diphone statistics of ``info.stats``):

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     corpus = generate(d + "/vs", n=2, jobs=1)
    ...     corpus.split("train"), corpus.frames("vs0001").shape[1:], corpus.info.stats["n_utterances"]
    (['vs0000', 'vs0001'], (112, 128), 2)
    """
    from .sentences import diphone_coverage
    from .sentences import generate as sentences

    t0 = time.perf_counter()
    texts = sentences(n, seed)
    ids = [f"vs{k:04d}" for k in range(len(texts))]
    jobs = jobs or min(2, os.cpu_count() or 1)
    chunks = [(str(out), texts[j::jobs], ids[j::jobs], seed, list(range(j, len(texts), jobs)))
              for j in range(jobs)]
    CorpusWriter(out, _info(n, seed))  # creates the folder, clears stale temporaries
    if jobs == 1:
        for c in chunks:
            _work(c)
    else:
        with process_pool(jobs) as pool:
            for done in pool.map(_work, chunks):
                if progress:
                    progress(done)
    info = _info(n, seed)
    writer = CorpusWriter(out, info)
    corpus = writer.finish(seed=seed)
    cov = diphone_coverage(corpus.utterances())
    info.stats.update({"n_utterances": len(corpus), "generation_seconds": round(time.perf_counter() - t0, 1),
                       **cov})
    return CorpusWriter(out, info).finish(corpus.splits)


def load_builtin(n: int = DEFAULT_N, seed: int = 0, cache=None) -> Corpus:
    """The default corpus in ``cache``, generated there on first use.

    Parameters
    ----------
    n, seed : int
        As for :func:`generate`.
    cache : Cache, path or None
        None: ``Cache()``; the corpus lives at :func:`default_path`.

    Returns
    -------
    Corpus
        The one at :func:`default_path` if its ``corpus.json`` is there, else :func:`generate`'s (which resumes
        an interrupted generation).

    Examples
    --------
    The first call generates the corpus (about a minute for the default 600 utterances), so it is not run
    here; a corpus already at :func:`default_path` (here a stand-in, :func:`common.examples.toy_corpus`) is
    loaded as it is:

    >>> corpus = load_builtin()                                  # doctest: +SKIP
    >>> import tempfile
    >>> from common.examples import toy_corpus
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = toy_corpus(default_path(cache=d))
    ...     corpus = load_builtin(cache=d)
    ...     corpus.info.name, corpus.root == default_path(cache=d)
    ('toy', True)
    """
    path = default_path(n, seed, cache)
    if (path / "corpus.json").is_file():
        return Corpus(path)
    return generate(path, n, seed)
