"""What the mappers read, per video frame: the paper's linguistic features (Table 1,
:mod:`~common.features.linguistic`), the sound's log-mel features (:mod:`~common.features.audio`), and the
windows of frames the sequence models take (:mod:`~common.features.windows`)."""
