"""vsynth's ground floor: phones, text front end, labels, corpora, AAM, features, metrics.

Nothing here imports :mod:`hsmm`, :mod:`dnn` or :mod:`reports`.
"""

__version__ = "0.1.0"
