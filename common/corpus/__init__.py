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
    use) or a corpus directory."""
    if str(name_or_path) == "builtin":
        from .builtin import load_builtin

        return load_builtin(cache=cache)
    path = Path(name_or_path)
    if not path.exists():
        raise CorpusError(f"corpus {str(name_or_path)!r} not found: give 'builtin' or a corpus directory "
                          f"(made by 'vsynth corpus make' or 'vsynth corpus import-grid')")
    return Corpus(path)


__all__ = ["Corpus", "CorpusError", "CorpusInfo", "CorpusWriter", "assign_splits", "load_corpus"]
