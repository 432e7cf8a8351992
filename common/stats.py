"""Paired comparisons of systems over the same test utterances, and multiple-testing control.

Every comparison here is *paired*: two systems' per-utterance values on the same utterances (each value
already averaged over training seeds where there are several), so what varies from one utterance to
the next cancels out. The tests:

- :func:`directional`: is ``a`` better than ``b`` (by at least ``min_effect``), or significantly worse?
  Wilcoxon signed-rank tests of the differences, one-sided each way (the one for "better" against the
  shifted null ``d <= min_effect``), combined into one two-sided p-value ``2 min(p_better, p_worse)`` and a
  direction, so that it enters a Holm family as one test;
- :func:`equivalence`: are ``a`` and ``b`` within ``margin`` of each other? Two one-sided tests (TOST):
  equivalent when both ``d > -margin`` and ``d < margin`` are significant (``p = max`` of the two); not
  equivalent when the difference is significantly outside the margin on one side;
- :func:`trend`: does a per-utterance value rise (or fall) along an ordered setting (K, L)? Spearman's rank
  correlation of each utterance's values with the setting, then a Wilcoxon signed-rank test of the
  utterances' correlations against 0;
- :func:`holm`: Holm-Bonferroni decisions over a family; :func:`holm_adjusted` its adjusted p-values.

Each returns the effect (the mean paired difference, or the mean correlation), a 95% paired bootstrap
confidence interval of it (resampling utterances, seeded so it repeats), the p-value and the direction.
"""

from __future__ import annotations

import numpy as np

from .errors import VsynthError

BOOTSTRAP = 10000
CI = 0.95


def holm(pvalues, alpha: float = 0.01) -> list[bool]:
    """Holm-Bonferroni decisions (True: reject the null) in the order of ``pvalues``: sort them ascending,
    reject ``H_(k)`` while ``p_(k) < alpha / (m - k + 1)``, and keep every hypothesis from the first that
    fails.

    Parameters
    ----------
    pvalues : sequence of float
        The family's p-values.
    alpha : float
        The family-wise error rate.

    Returns
    -------
    list of bool
        One decision per p-value, in their order.

    Examples
    --------
    >>> holm([0.001, 0.04, 0.03], alpha=0.05)          # 0.03 is over 0.05 / 2: it and all after it stay
    [True, False, False]
    """
    p = np.asarray(list(pvalues), dtype=float)
    m = len(p)
    reject = [False] * m
    for rank, i in enumerate(np.argsort(p, kind="stable")):
        if p[i] < alpha / (m - rank):
            reject[i] = True
        else:
            break
    return reject


def holm_adjusted(pvalues) -> list[float]:
    """Holm's adjusted p-values (``p_adj < alpha`` iff :func:`holm` rejects at ``alpha``), in input order.

    Parameters
    ----------
    pvalues : sequence of float
        The family's p-values.

    Returns
    -------
    list of float
        The running maximum, in ascending order of ``p``, of ``min(1, (m - k + 1) p_(k))``.

    Examples
    --------
    >>> [round(p, 3) for p in holm_adjusted([0.001, 0.04, 0.03])]
    [0.003, 0.06, 0.06]
    """
    p = np.asarray(list(pvalues), dtype=float)
    m = len(p)
    out = np.empty(m)
    running = 0.0
    for rank, i in enumerate(np.argsort(p, kind="stable")):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return [float(x) for x in out]


def _paired(a, b, what: str):
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise VsynthError(f"{what}: paired values need the same utterances, got {a.size} and {b.size}")
    if a.size < 2:
        raise VsynthError(f"{what}: need at least 2 paired utterances, got {a.size}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise VsynthError(f"{what}: the per-utterance values contain NaN or inf")
    return a, b


def _wilcoxon_greater(d: np.ndarray) -> float:
    """One-sided Wilcoxon signed-rank p-value that the differences ``d`` are centred above 0 (zeros split
    between the signs, so identical systems give p = 1/2 or more, never an error)."""
    from scipy.stats import wilcoxon

    if not np.any(np.abs(d) > 1e-12 * max(1.0, float(np.abs(d).max()))):
        return 1.0
    return float(wilcoxon(d, alternative="greater", zero_method="zsplit").pvalue)


def bootstrap_ci(d, level: float = CI, n: int = BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``d`` (resampling its elements).

    Parameters
    ----------
    d : array ``(n,)``
        The values (paired differences, one per utterance).
    level : float
        The interval's coverage.
    n : int
        How many resamples.
    seed : int
        Seed of the resampling, so that the interval repeats.

    Returns
    -------
    (float, float)
        The interval's lower and upper ends.

    Examples
    --------
    >>> tuple(round(x, 3) for x in bootstrap_ci([1.0, 2.0, 3.0, 4.0], n=1000))
    (1.5, 3.5)
    """
    d = np.asarray(d, dtype=np.float64)
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, len(d), size=(n, len(d)))].mean(1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def directional(a, b, higher_is_better: bool = True, min_effect: float = 0.0, what: str = "comparison",
                n_boot: int = BOOTSTRAP) -> dict:
    """Is ``a`` better than ``b`` (paired per-utterance values)? See the module docstring.

    Parameters
    ----------
    a, b : arrays ``(n_utterances,)``
        The two systems' values on the same utterances, finite, at least 2.
    higher_is_better : bool
        False for measures such as NRMSE.
    min_effect : float
        The smallest improvement (>= 0) that counts as "better".
    what : str
        What the error messages name.
    n_boot : int
        Bootstrap resamples for ``ci``.

    Returns
    -------
    dict
        ``effect`` (mean of ``a - b``), ``ci`` (its 95% bootstrap interval), ``p`` (two-sided, for a Holm
        family), ``direction`` (+1: ``a`` better, -1: worse), ``p_better``, ``p_worse`` (the one-sided
        p-values; ``p_better`` against ``min_effect``) and ``min_effect``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> b = rng.normal(size=40)
    >>> r = directional(b + 0.5 + rng.normal(0, 0.1, 40), b)        # a clear, paired shift
    >>> r["direction"], round(r["effect"], 2), bool(r["p"] < 1e-6)
    (1, 0.53, True)
    """
    a, b = _paired(a, b, what)
    if min_effect < 0:
        raise VsynthError(f"{what}: min_effect must be >= 0, got {min_effect}")
    d = a - b
    s = 1.0 if higher_is_better else -1.0
    better = _wilcoxon_greater(s * d - min_effect)
    worse = _wilcoxon_greater(-s * d)
    p = min(1.0, 2 * min(better, worse))
    return {"effect": float(d.mean()), "ci": bootstrap_ci(d, n=n_boot), "p": p,
            "direction": 1 if better <= worse else -1,
            "p_better": better, "p_worse": worse, "min_effect": float(min_effect)}


def equivalence(a, b, margin: float, what: str = "comparison", n_boot: int = BOOTSTRAP) -> dict:
    """Are ``a`` and ``b`` equivalent within ``margin`` (TOST over paired per-utterance values)? ``direction``
    +1: equivalent (``p`` from TOST), -1: significantly outside the margin.

    Parameters
    ----------
    a, b : arrays ``(n_utterances,)``
        The two systems' values on the same utterances, finite, at least 2.
    margin : float
        The equivalence margin (> 0), in the values' units.
    what : str
        What the error messages name.
    n_boot : int
        Bootstrap resamples for ``ci``.

    Returns
    -------
    dict
        ``effect`` (mean of ``a - b``), ``ci``, ``p`` (``2 min(p_equivalent, p_outside)``, at most 1),
        ``direction``, ``p_equivalent`` (TOST), ``p_outside`` (outside the margin on one side) and ``margin``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> b = rng.normal(size=30)
    >>> r = equivalence(b + rng.normal(0, 0.01, 30), b, margin=0.1, n_boot=1000)    # all but the same
    >>> r["direction"], bool(r["p"] < 0.01)
    (1, True)
    """
    a, b = _paired(a, b, what)
    if margin <= 0:
        raise VsynthError(f"{what}: an equivalence margin must be > 0, got {margin}")
    d = a - b
    p_equiv = max(_wilcoxon_greater(d + margin), _wilcoxon_greater(margin - d))
    p_out = min(_wilcoxon_greater(d - margin), _wilcoxon_greater(-margin - d))
    return {"effect": float(d.mean()), "ci": bootstrap_ci(d, n=n_boot), "p": min(1.0, 2 * min(p_equiv, p_out)),
            "direction": 1 if p_equiv <= p_out else -1, "p_equivalent": p_equiv, "p_outside": p_out,
            "margin": float(margin)}


def trend(values, x, increasing: bool = True, what: str = "trend", n_boot: int = BOOTSTRAP) -> dict:
    """Does each utterance's value rise with ``x`` (``increasing``) or fall? ``values`` is
    ``(n_utterances, len(x))``. ``effect`` is the mean over utterances of Spearman's rho (the sign the data
    have), ``direction`` +1 when the trend is the one claimed.

    Parameters
    ----------
    values : array ``(n_utterances, n_settings)``
        Each utterance's value at each setting, finite; at least 3 settings.
    x : array ``(n_settings,)``
        The settings (e.g. K or L), in any order.
    increasing : bool
        The trend claimed: rising (True) or falling with ``x``.
    what : str
        What the error messages name.
    n_boot : int
        Bootstrap resamples for ``ci``.

    Returns
    -------
    dict
        ``effect`` (mean rho), ``ci``, ``p`` (two-sided), ``direction`` and ``rho`` (each utterance's, an
        array ``(n_utterances,)``).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> v = np.arange(3) + rng.normal(0, 0.1, (20, 3))             # rising with the setting
    >>> r = trend(v, [1, 2, 3], n_boot=1000)
    >>> r["direction"], round(r["effect"], 3), bool(r["p"] < 0.01), r["rho"].shape
    (1, 1.0, True, (20,))
    """
    from scipy.stats import rankdata

    v = np.asarray(values, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != len(x) or len(x) < 3:
        raise VsynthError(f"{what}: need values (n_utterances, {len(x)}) over at least 3 settings, got {v.shape}")
    if not np.isfinite(v).all():
        raise VsynthError(f"{what}: the per-utterance values contain NaN or inf")
    rx = rankdata(x)
    rv = rankdata(v, axis=1)
    rxc, rvc = rx - rx.mean(), rv - rv.mean(1, keepdims=True)
    den = np.sqrt((rvc ** 2).sum(1) * (rxc ** 2).sum())
    rho = np.where(den > 0, (rvc @ rxc) / np.where(den > 0, den, 1), 0.0)
    s = 1.0 if increasing else -1.0
    claimed, other = _wilcoxon_greater(s * rho), _wilcoxon_greater(-s * rho)
    return {"effect": float(rho.mean()), "ci": bootstrap_ci(rho, n=n_boot), "p": min(1.0, 2 * min(claimed, other)),
            "direction": 1 if claimed <= other else -1, "rho": rho}
