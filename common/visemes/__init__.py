"""Visemes: dynamic visemes (Taylor et al. 2012) learnt from tracks (:mod:`~common.visemes.dynamic`), their
statistics (:mod:`~common.visemes.measures`) and the dynamic-viseme labelling steps inside estimators
(:mod:`~common.visemes.labelling`: reference DVs, and the paper's predicted DVs of Figure 6). Static visemes
are a phone map (:data:`common.phones.DEFAULT_VISEME_MAP`)."""
