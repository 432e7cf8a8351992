"""Corpora: the on-disk format, the built-in virtual speaker, GRID and generic importers.

Generating the built-in corpus takes a minute the first time, so these lines are not run as a doctest:

>>> from common.corpus import load_corpus
>>> corpus = load_corpus("builtin")          # doctest: +SKIP
>>> utt = corpus.utterance(corpus.split("train")[0])            # doctest: +SKIP
>>> corpus.landmarks(utt.id).shape           # doctest: +SKIP
(134, 34, 2)
"""

from __future__ import annotations

from pathlib import Path

from .store import Corpus, CorpusError, CorpusInfo, CorpusWriter, assign_splits


def load_corpus(name_or_path, cache=None) -> Corpus:
    """``"builtin"`` (the virtual speaker in ``cache``, a :class:`common.files.Cache`, generated there on first
    use) or a corpus directory.

    Parameters
    ----------
    name_or_path : str or path
        ``"builtin"``, or a directory in the corpus format.
    cache : Cache, path or None
        Where the built-in corpus is kept (None: ``Cache()``); unused for a directory.

    Returns
    -------
    Corpus

    Raises
    ------
    CorpusError
        If ``name_or_path`` is neither ``"builtin"`` nor an existing path, or the directory is no corpus.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from common.corpus import face
    >>> from common.labels import Interval, Utterance
    >>> utt = Utterance.from_alignment("u0", 25, [Interval("hi", 1, 3)],
    ...     [Interval("sil", 0, 1), Interval("hh", 1, 2), Interval("ay", 2, 3, 1), Interval("sil", 3, 4)])
    >>> lm = face.landmarks(np.full((4, 8), 0.3))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     writer = CorpusWriter(d, CorpusInfo("toy", 25.0, 34, dict(face.GROUPS), (128, 112)))
    ...     writer.add(utt, lm, "hi", frames=np.zeros((4, 112, 128), np.uint8))
    ...     _ = writer.finish({"train": ["u0"], "val": [], "test": []})
    ...     corpus = load_corpus(d)
    ...     len(corpus), corpus.split("train"), corpus.landmarks("u0").shape
    (1, ['u0'], (4, 34, 2))
    >>> load_corpus("/no/such/corpus")                                 # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    common.corpus.store.CorpusError: corpus '/no/such/corpus' not found: give 'builtin' or a corpus directory ...
    """
    if str(name_or_path) == "builtin":
        from .builtin import load_builtin

        return load_builtin(cache=cache)
    path = Path(name_or_path)
    if not path.exists():
        raise CorpusError(f"corpus {str(name_or_path)!r} not found: give 'builtin' or a corpus directory "
                          f"(made by 'vsynth corpus make' or 'vsynth corpus import-grid')")
    return Corpus(path)


__all__ = ["Corpus", "CorpusError", "CorpusInfo", "CorpusWriter", "assign_splits", "load_corpus"]
