"""Statistics of the preference test: two-sided binomial tests against p = 0.5 and Holm-Bonferroni.

Holm-Bonferroni over ``m`` pairs: sort the p-values ascending, ``p_(1) <= ... <= p_(m)``; reject ``H_(k)``
while ``p_(k) < alpha / (m - k + 1)`` and stop at the first that fails (every later one is kept). The paper
uses ``alpha = 0.01`` (the 99% level) over its ``m = 8`` pairs.
"""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError
from common.stats import holm

__all__ = ["binomial_p", "holm", "preference_table"]


def binomial_p(k: int, n: int) -> float:
    """Two-sided binomial test p-value of ``k`` successes in ``n`` trials against p = 0.5."""
    from scipy.stats import binomtest

    if n <= 0 or not 0 <= k <= n:
        raise VsynthError(f"a binomial test needs 0 <= k <= n and n > 0, got k={k}, n={n}")
    return float(binomtest(int(k), int(n), 0.5, alternative="two-sided").pvalue)


def preference_table(counts, alpha: float = 0.01) -> list[dict]:
    """Per pair ``(a, b, n_a, n_b)``: percentages, binomial p, the Holm threshold it faced and the decision."""
    rows = []
    for a, b, na, nb in counts:
        n = na + nb
        rows.append({"a": a, "b": b, "n_a": int(na), "n_b": int(nb), "n": int(n),
                     "pct_a": 100.0 * na / n if n else float("nan"), "pct_b": 100.0 * nb / n if n else float("nan"),
                     "p": binomial_p(na, n) if n else float("nan")})
    tested = [r for r in rows if r["n"]]
    decisions = holm([r["p"] for r in tested], alpha)
    order = np.argsort([r["p"] for r in tested], kind="stable")
    for rank, i in enumerate(order):
        tested[i]["holm_threshold"] = alpha / (len(tested) - rank)
    for r, d in zip(tested, decisions):
        r["significant"] = bool(d)
    for r in rows:
        r.setdefault("significant", False)
        r.setdefault("holm_threshold", float("nan"))
    return rows
