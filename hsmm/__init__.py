"""The HSMM baseline (five-state HSMM over full-context units with decision-tree clustering, as HTS trains
it); imports :mod:`common` only.

- :mod:`hsmm.inference`: explicit-duration forward-backward and Viterbi over left-to-right chains;
- :mod:`hsmm.model`: tied-state HSMM parameters and their EM updates;
- :mod:`hsmm.tree`: decision-tree context clustering with the MDL rule;
- :mod:`hsmm.context`: unit contexts (HTS full-context fields, quin-visemes) and fast question answers;
- :mod:`hsmm.labels`: ``ContextLabels``, the featurizer (utterances -> full-context unit sequences);
- :mod:`hsmm.frames`: the model's frame rate (up- and downsampling tracks) and the state durations of synthesis;
- :mod:`hsmm.estimator`: ``HSMMRegressor``, training and synthesis behind ``fit`` / ``predict``.
"""

from .estimator import HSMMRegressor
from .labels import ContextLabels, UnitSequence

__all__ = ["ContextLabels", "HSMMRegressor", "UnitSequence"]
