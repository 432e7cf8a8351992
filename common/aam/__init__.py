"""Active appearance model of the lower face: Procrustes, shape and appearance PCA, warps, fitting, rendering."""

from .building import corpus_clips
from .model import AAM, AAMError

__all__ = ["AAM", "AAMError", "corpus_clips"]
