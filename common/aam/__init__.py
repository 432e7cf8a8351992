"""Active appearance model of the lower face: Procrustes, shape and appearance PCA, warps, fitting, rendering.

``from common.aam import AAM`` imports the model (scikit-learn's estimator base) when first asked for, so that
the NumPy parts (:mod:`common.aam.shapes`, the shape decoder lip-sync runs on; :mod:`common.aam.procrustes`)
import without it."""

__all__ = ["AAM", "AAMError", "corpus_clips"]


def __getattr__(name):
    if name in ("AAM", "AAMError"):
        from . import model

        return getattr(model, name)
    if name == "corpus_clips":
        from .building import corpus_clips

        return corpus_clips
    raise AttributeError(f"module 'common.aam' has no attribute {name!r}")
