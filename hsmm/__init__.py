"""The HSMM baseline (five-state quinphone HSMM with decision-tree clustering); imports :mod:`common` only.

In place: explicit-duration forward-backward and Viterbi over left-to-right chains (:mod:`hsmm.inference`),
a tied-state HSMM with EM training (:mod:`hsmm.model`) and decision-tree context clustering with the MDL
rule (:mod:`hsmm.tree`). Full-context training and ``HSMMRegressor`` are the open part of the HSMM issue.
"""
