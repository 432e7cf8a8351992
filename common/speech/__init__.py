"""Phone timing of speech: forced alignment to a known transcript (:mod:`~common.speech.align` with
pocketsphinx, driven from text by :mod:`~common.speech.timing`), phone recognition without one
(:mod:`~common.speech.recognise`), and espeak-ng's synthesised speech with its own phone events
(:mod:`~common.speech.espeak`)."""
