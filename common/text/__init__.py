"""The text front end: raw text -> normalised words (:mod:`~common.text.normalise`, numbers as words
:mod:`~common.text.numbers`) -> pronunciations (:mod:`~common.text.lexicon`: user entries, CMUdict, then the
letter-to-sound model of :mod:`~common.text.letter_to_sound`, trained on CMUdict's letter-phone alignment,
:mod:`~common.text.letter_alignment`) -> phones with durations (:mod:`~common.text.durations`, Klatt's rules)
-> a timed Utterance (:mod:`~common.text.frontend`)."""
