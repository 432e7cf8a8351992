"""Small data for the docstring examples and quick checks: a few short sentences timed by the front end, each
with a random AAM-like track (:func:`toy_data`), or spoken by the virtual speaker as video frames with their
landmarks (:func:`toy_clips`); random poses of the virtual speaker's face, rendered (:func:`toy_face`), and an
AAM of them (:func:`toy_aam`); no corpus on disk."""

from __future__ import annotations

import numpy as np

SENTENCES = ("the cat sat on the mat", "a bat sat on a hat", "the man ran to the van", "a cat ran to the mat")


def toy_data(n_dims: int = 5, fps: float = 25.0, seed: int = 0):
    """``(utterances, tracks)``: :data:`SENTENCES` twice over, timed by :class:`common.text.frontend.FrontEnd` at
    ``fps``, each with a standard-normal track ``(n_frames, n_dims)`` drawn with ``seed``.

    Parameters
    ----------
    n_dims : int
        Columns of each track.
    fps : float
        Frame rate of the timing.
    seed : int
        Seed of the tracks.

    Returns
    -------
    utterances : list of Utterance
        Eight, ids ``u0`` .. ``u7``.
    tracks : list of float64 arrays ``(n_frames_i, n_dims)``

    Examples
    --------
    >>> utts, tracks = toy_data()
    >>> len(utts), utts[0].text, tracks[0].shape
    (8, 'the cat sat on the mat', (50, 5))
    """
    from common.text.frontend import FrontEnd

    fe = FrontEnd(fps=fps)
    utts = [fe(t, id=f"u{k}") for k, t in enumerate(SENTENCES * 2)]
    rng = np.random.default_rng(seed)
    return utts, [rng.normal(size=(u.n_frames, n_dims)) for u in utts]


def toy_clips(n: int = 3, seed: int = 0):
    """``(clips, landmark_groups)``: the first ``n`` of :data:`SENTENCES` spoken by the built-in virtual speaker
    (:func:`common.corpus.builtin.synthesise`), each clip ``(frames, landmarks, id)`` as
    :meth:`common.aam.AAM.fit` takes them, and the point groups of its 34 landmarks.

    Parameters
    ----------
    n : int
        Sentences, from the first (all of them when ``n >= len(SENTENCES)``).
    seed : int
        The virtual speaker's seed; clip ``k`` is generated from ``(seed, k)``.

    Returns
    -------
    clips : list of (uint8 array ``(n_frames_i, 112, 128)``, float32 array ``(n_frames_i, 34, 2)``, str)
        Frames, landmarks and id (``u0``, ``u1``, ...).
    landmark_groups : dict of str to list of int
        ``outer_lip``, ``inner_lip`` and ``jaw``: each a ``[start, stop)`` range of landmark indices.

    Examples
    --------
    >>> clips, groups = toy_clips(1)
    >>> frames, landmarks, uid = clips[0]
    >>> frames.shape[1:], landmarks.shape[1:], sorted(groups)[:2]
    ((112, 128), (34, 2), ['inner_lip', 'jaw'])
    """
    from .corpus import face
    from .corpus.builtin import synthesise

    clips = []
    for k, text in enumerate(SENTENCES[:n]):
        _, landmarks, frames, _ = synthesise(text, f"u{k}", seed, k)
        clips.append((frames, landmarks, f"u{k}"))
    return clips, dict(face.GROUPS)


def toy_face(n_frames: int = 12, seed: int = 0):
    """``(frames, landmarks, landmark_groups)``: ``n_frames`` random poses of the virtual speaker's face
    (:mod:`common.corpus.face`, each of its 8 articulation parameters drawn from N(0.3, 0.2) clipped to [0, 1]
    with ``seed``), rendered: uint8 frames ``(n_frames, 112, 128)``, float32 landmarks ``(n_frames, 34, 2)``
    and their point groups. No speech and no corpus, so it takes milliseconds.

    Parameters
    ----------
    n_frames : int
    seed : int

    Returns
    -------
    frames : uint8 array ``(n_frames, 112, 128)``
    landmarks : float32 array ``(n_frames, 34, 2)``
    landmark_groups : dict of str to list of int
        As :func:`toy_clips` gives them.

    Examples
    --------
    >>> frames, lm, groups = toy_face(6)
    >>> frames.shape, lm.shape, lm.dtype.name, sorted(groups)
    ((6, 112, 128), (6, 34, 2), 'float32', ['inner_lip', 'jaw', 'outer_lip'])
    """
    from .corpus import face

    params = np.clip(np.random.default_rng(seed).normal(0.3, 0.2, (n_frames, 8)), 0, 1)
    lm = face.landmarks(params).astype(np.float32)
    frames = np.stack([face.render(p, q) for p, q in zip(lm, params)])
    return frames, lm, dict(face.GROUPS)


def toy_aam(n_frames: int = 12, seed: int = 0):
    """``(aam, frames, landmarks)``: an AAM with a 40-pixel template (:class:`common.aam.AAM`, its other
    settings the defaults) fitted on :func:`toy_face`'s frames, as one clip ``"u0"``.

    Parameters
    ----------
    n_frames, seed : int
        Passed to :func:`toy_face`.

    Returns
    -------
    aam : common.aam.AAM
        Fitted.
    frames : uint8 array ``(n_frames, 112, 128)``
    landmarks : float32 array ``(n_frames, 34, 2)``

    Examples
    --------
    >>> aam, frames, lm = toy_aam()
    >>> aam.template_width, aam.n_points_, len(frames)
    (40, 34, 12)
    """
    from .aam import AAM

    frames, lm, groups = toy_face(n_frames, seed)
    return AAM(template_width=40).fit([(frames, lm, "u0")], landmark_groups=groups), frames, lm


def toy_corpus(folder, n_frames: int = 6, seed: int = 0):
    """A corpus of one utterance ``"u0"`` written to ``folder``: the word "hi" (``sil hh ay sil``) over
    :func:`toy_face`'s ``n_frames`` frames and landmarks, at 25 fps, in the training split.

    Parameters
    ----------
    folder : str or Path
        A new or empty folder.
    n_frames, seed : int
        Passed to :func:`toy_face`; at least 4 frames.

    Returns
    -------
    common.corpus.Corpus

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     corpus = toy_corpus(d + "/toy")
    ...     corpus.split("train"), [p.label for p in corpus.utterance("u0").phones], corpus.landmarks("u0").shape
    (['u0'], ['sil', 'hh', 'ay', 'sil'], (6, 34, 2))
    """
    from .corpus.store import CorpusInfo, CorpusWriter
    from .labels import Interval, Utterance

    frames, lm, groups = toy_face(n_frames, seed)
    n, mid = n_frames, n_frames // 2
    utt = Utterance.from_alignment("u0", 25, [Interval("hi", 1, n - 1)], [
        Interval("sil", 0, 1), Interval("hh", 1, mid), Interval("ay", mid, n - 1, 1), Interval("sil", n - 1, n)])
    writer = CorpusWriter(folder, CorpusInfo("toy", 25.0, lm.shape[1], groups, frames.shape[:0:-1]))
    writer.add(utt, lm, "hi", frames=frames)
    return writer.finish({"train": ["u0"], "val": [], "test": []})
