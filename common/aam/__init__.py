"""Active appearance model of the lower face: Procrustes, shape and appearance PCA, warps, fitting, rendering."""

from .model import AAM, AAMError, corpus_clips

__all__ = ["AAM", "AAMError", "corpus_clips"]
