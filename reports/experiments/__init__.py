"""The paper's experiments: ``vsynth report`` runs every system of Tables 3, 4, 5 and 7 and the sweeps of
Figures 4 and 5 over seeds and caches them (:mod:`~reports.experiments.report`, in parallel:
:mod:`~reports.experiments.parallel`), decides each of the paper's findings by a paired test
(:mod:`~reports.experiments.findings`), draws the figures (:mod:`~reports.experiments.figures`) and writes
the tables and README beside the paper's own numbers (:mod:`~reports.experiments.render`, ``paper.json``);
``vsynth gridsearch`` searches a system's parameters by utterance (:mod:`~reports.experiments.gridsearch`)."""
