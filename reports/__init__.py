"""Top floor: the ``vsynth`` command line, the system registry, experiments and reports."""
