"""The HSMM baseline (five-state quinphone HSMM with decision-tree clustering); imports :mod:`common` only."""
