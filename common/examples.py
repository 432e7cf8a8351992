"""Small data for the docstring examples and quick checks: a few short sentences timed by the front end, each
with a random AAM-like track (no corpus, no video, no training beyond a second)."""

from __future__ import annotations

import numpy as np

SENTENCES = ("the cat sat on the mat", "a bat sat on a hat", "the man ran to the van", "a cat ran to the mat")


def toy_data(n_dims: int = 5, fps: float = 25.0, seed: int = 0):
    """``(utterances, tracks)``: :data:`SENTENCES` twice over, timed by :class:`common.frontend.FrontEnd` at
    ``fps``, each with a standard-normal track ``(n_frames, n_dims)`` drawn with ``seed``.

    >>> utts, tracks = toy_data()
    >>> len(utts), utts[0].text, tracks[0].shape
    (8, 'the cat sat on the mat', (50, 5))
    """
    from .frontend import FrontEnd

    fe = FrontEnd(fps=fps)
    utts = [fe(t, id=f"u{k}") for k, t in enumerate(SENTENCES * 2)]
    rng = np.random.default_rng(seed)
    return utts, [rng.normal(size=(u.n_frames, n_dims)) for u in utts]
