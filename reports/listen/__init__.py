"""The subjective preference test (the paper's Table 8): prepare a study, serve it, analyse the answers.

- :mod:`reports.listen.study`: the study folder, the trial design and ``vsynth listen prepare``;
- :mod:`reports.listen.store`: SQLite (WAL) storage of participants, trials and judgments;
- :mod:`reports.listen.server`: the web application (Flask on waitress);
- :mod:`reports.listen.stats`: binomial tests and Holm-Bonferroni;
- :mod:`reports.listen.results`: Table 8 and the raw responses.
"""
