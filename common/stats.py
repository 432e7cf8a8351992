"""Paired comparisons of systems over the same test utterances, and multiple-testing control.

Every comparison here is *paired*: two systems' per-utterance values on the same utterances, so what varies
from one utterance to the next cancels out. The values come in one of two shapes:

- ``(n_utterances,)`` (one seed, or values already averaged over seeds): the utterances are the one sample,
  decided by Wilcoxon signed-rank tests, with a percentile bootstrap interval resampling utterances;
- ``(n_seeds, n_utterances)`` with two seeds or more: the seeds are a second sample, crossed with the
  utterances (every seed is evaluated on every utterance). The difference ``d[s, u]`` is read as
  ``mu + seed_s + utterance_u + residual`` with random seed and utterance effects, and the mean's variance
  ``var(seed) / S + var(utterance) / U + var(residual) / (S U)`` is estimated from the two-way ANOVA mean squares
  (each variance component clamped at 0); ``mu`` is decided by a t-test with Satterthwaite's degrees of
  freedom and the interval is the t interval (:func:`crossed_mean`). This is the random-intercepts mixed
  model for a balanced crossed design; it counts how much an effect moves from one training run to the next,
  which a test over seed-averaged values does not (see ``docs/lab-notebook.md``, "Verdicts that count the seeds").
  Its level, simulated (``python bench/seed_test_level.py``: 3 seeds x 60 utterances, 2000 tables a case,
  one-sided at 5%): 5.9% when the seeds dominate (the Wilcoxon over seed-averaged values: 46%), 4.9% when
  the utterances do (5.1%), 5.3% when the seed variance is a tenth of the utterances' (15.6%), 2.5% with a
  residual only (conservative: a mean square above the residual's by chance is counted). A t-test, not a
  Wilcoxon: with seeds the test is of the mean, even where the seeds add nothing (HMM_PH is deterministic).

The tests:

- :func:`directional`: is ``a`` better than ``b`` (by at least ``min_effect``), or significantly worse?
  One-sided tests each way (the one for "better" against the shifted null ``d <= min_effect``), combined into
  one two-sided p-value ``2 min(p_better, p_worse)`` and a direction, so that it enters a Holm family as one
  test;
- :func:`equivalence`: are ``a`` and ``b`` within ``margin`` of each other? Two one-sided tests (TOST):
  equivalent when both ``d > -margin`` and ``d < margin`` are significant (``p = max`` of the two); not
  equivalent when the difference is significantly outside the margin on one side;
- :func:`trend`: does a per-utterance value rise (or fall) along an ordered setting (K, L)? Spearman's rank
  correlation of each utterance's values with the setting (per seed, with seeds), then the one-sided tests of
  the correlations against 0;
- :func:`holm`: Holm-Bonferroni decisions over a family; :func:`holm_adjusted` its adjusted p-values.

Each returns the effect (the mean paired difference, or the mean correlation), its 95% confidence interval,
the p-value, the direction and ``test`` (``"wilcoxon"`` or ``"crossed-t"``, with ``df`` for the latter).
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


def _sample(v, what: str, name: str = "values") -> np.ndarray:
    """``v`` as ``(n_utterances,)``, or ``(n_seeds, n_utterances)`` when it has two seeds or more."""
    v = np.asarray(v, dtype=np.float64)
    if v.ndim == 2 and v.shape[0] == 1:
        v = v[0]
    if v.ndim not in (1, 2):
        raise VsynthError(f"{what}: {name} must be (n_utterances,) or (n_seeds, n_utterances), got shape {v.shape}")
    if v.shape[-1] < 2:
        raise VsynthError(f"{what}: need at least 2 paired utterances, got {v.shape[-1]}")
    if not np.isfinite(v).all():
        raise VsynthError(f"{what}: the per-utterance values contain NaN or inf")
    return v


def _paired(a, b, what: str):
    a, b = _sample(a, what), _sample(b, what)
    if a.shape != b.shape:
        raise VsynthError(f"{what}: paired values need the same utterances (and seeds), got shapes {a.shape} and "
                          f"{b.shape}")
    return a, b


def crossed_mean(d) -> tuple[float, float, float]:
    """The mean of ``d`` ``(n_seeds, n_utterances)``, its standard error and Satterthwaite's degrees of freedom
    under crossed random seed and utterance effects (see the module docstring).

    With mean squares ``MS_S`` (seeds, ``S - 1`` df), ``MS_U`` (utterances, ``U - 1``) and ``MS_E`` (residual,
    ``(S - 1)(U - 1)``), ``var(seed) = (MS_S - MS_E) / U`` and ``var(utterance) = (MS_U - MS_E) / S``, each set
    to 0 when negative; the variance of the mean is then ``(MS_S + MS_U - MS_E) / (S U)``, or ``MS_U / (S U)``
    (no seed variance: the paired test over seed-averaged utterances), ``MS_S / (S U)`` or ``MS_E / (S U)``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> d = rng.normal(0, 1, (3, 1)) + rng.normal(0, 0.1, (3, 50))    # the seeds move the mean, not the utterances
    >>> m, se, df = crossed_mean(d)
    >>> round(se, 3), round(float(d.mean(1).std(ddof=1) / np.sqrt(3)), 3), round(df, 1)   # the seeds' SE, 2 df
    (0.224, 0.224, 2.0)
    >>> round(float(d.mean(0).std(ddof=1) / np.sqrt(50)), 3)          # what a test over seed-averaged values counts
    0.008
    """
    d = np.asarray(d, dtype=np.float64)
    S, U = d.shape
    m = float(d.mean())
    by_seed, by_utt = d.mean(1), d.mean(0)
    ms_s = U * float(((by_seed - m) ** 2).sum()) / (S - 1)
    ms_u = S * float(((by_utt - m) ** 2).sum()) / (U - 1)
    resid = d - by_seed[:, None] - by_utt[None, :] + m
    df_e = (S - 1) * (U - 1)
    ms_e = float((resid ** 2).sum()) / df_e
    seeds, utts = ms_s > ms_e, ms_u > ms_e
    if seeds and utts:
        terms = [(ms_s, S - 1), (ms_u, U - 1), (-ms_e, df_e)]
    elif seeds or utts:
        terms = [(ms_s, S - 1)] if seeds else [(ms_u, U - 1)]
    else:
        terms = [(ms_e, df_e)]
    v = sum(t for t, _ in terms)
    den = sum(t * t / k for t, k in terms)
    df = v * v / den if den > 0 else float(df_e)
    return m, float(np.sqrt(max(v, 0.0) / (S * U))), float(df)


def _t_greater(d: np.ndarray, shift: float = 0.0) -> float:
    """One-sided p-value that the crossed design's mean of ``d`` is above ``shift`` (identical systems: 1)."""
    from scipy.stats import t as student

    m, se, df = crossed_mean(d)
    x = m - shift
    scale = max(1.0, float(np.abs(d).max()), abs(shift))
    if se <= 1e-12 * scale:
        return 0.0 if x > 1e-12 * scale else 1.0
    return float(student.sf(x / se, df))


def _greater(d: np.ndarray, shift: float = 0.0) -> float:
    """One-sided p-value that ``d`` is centred above ``shift``: Wilcoxon over utterances, or the crossed t."""
    return _wilcoxon_greater(d - shift) if d.ndim == 1 else _t_greater(d, shift)


def _interval(d: np.ndarray, n_boot: int) -> tuple[float, float]:
    if d.ndim == 1:
        return bootstrap_ci(d, n=n_boot)
    from scipy.stats import t as student

    m, se, df = crossed_mean(d)
    h = float(student.ppf((1 + CI) / 2, df)) * se
    return m - h, m + h


def _how(d: np.ndarray) -> dict:
    if d.ndim == 1:
        return {"test": "wilcoxon"}
    return {"test": "crossed-t", "df": crossed_mean(d)[2], "n_seeds": int(d.shape[0])}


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
    a, b : arrays ``(n_utterances,)`` or ``(n_seeds, n_utterances)``
        The two systems' values on the same utterances (and seeds), finite, at least 2 utterances.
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
        ``effect`` (mean of ``a - b``), ``ci`` (its 95% interval: bootstrap, or t with seeds), ``p``
        (two-sided, for a Holm family), ``direction`` (+1: ``a`` better, -1: worse), ``p_better``, ``p_worse``
        (the one-sided p-values; ``p_better`` against ``min_effect``), ``min_effect`` and ``test``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> b = rng.normal(size=40)
    >>> r = directional(b + 0.5 + rng.normal(0, 0.1, 40), b)        # a clear, paired shift
    >>> r["direction"], round(r["effect"], 2), bool(r["p"] < 1e-6), r["test"]
    (1, 0.53, True, 'wilcoxon')
    >>> seeds = rng.normal(0, 1.0, (3, 1))                          # with 3 seeds whose effects spread widely
    >>> r = directional(b + 0.5 + seeds + rng.normal(0, 0.1, (3, 40)), np.tile(b, (3, 1)))
    >>> r["test"], bool(r["p"] > 0.05)                              # the same utterances no longer decide it
    ('crossed-t', True)
    """
    a, b = _paired(a, b, what)
    if min_effect < 0:
        raise VsynthError(f"{what}: min_effect must be >= 0, got {min_effect}")
    d = a - b
    s = 1.0 if higher_is_better else -1.0
    better = _greater(s * d, min_effect)
    worse = _greater(-s * d)
    p = min(1.0, 2 * min(better, worse))
    return {"effect": float(d.mean()), "ci": _interval(d, n_boot), "p": p,
            "direction": 1 if better <= worse else -1,
            "p_better": better, "p_worse": worse, "min_effect": float(min_effect), **_how(d)}


def equivalence(a, b, margin: float, what: str = "comparison", n_boot: int = BOOTSTRAP) -> dict:
    """Are ``a`` and ``b`` equivalent within ``margin`` (TOST over paired per-utterance values)? ``direction``
    +1: equivalent (``p`` from TOST), -1: significantly outside the margin.

    Parameters
    ----------
    a, b : arrays ``(n_utterances,)`` or ``(n_seeds, n_utterances)``
        The two systems' values on the same utterances (and seeds), finite, at least 2 utterances.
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
        ``direction``, ``p_equivalent`` (TOST), ``p_outside`` (outside the margin on one side), ``margin`` and
        ``test``.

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
    p_equiv = max(_greater(d, -margin), _greater(-d, -margin))
    p_out = min(_greater(d, margin), _greater(-d, margin))
    return {"effect": float(d.mean()), "ci": _interval(d, n_boot), "p": min(1.0, 2 * min(p_equiv, p_out)),
            "direction": 1 if p_equiv <= p_out else -1, "p_equivalent": p_equiv, "p_outside": p_out,
            "margin": float(margin), **_how(d)}


def trend(values, x, increasing: bool = True, what: str = "trend", n_boot: int = BOOTSTRAP) -> dict:
    """Does each utterance's value rise with ``x`` (``increasing``) or fall? ``values`` is
    ``(n_utterances, len(x))``. ``effect`` is the mean over utterances of Spearman's rho (the sign the data
    have), ``direction`` +1 when the trend is the one claimed.

    Parameters
    ----------
    values : array ``(n_utterances, n_settings)`` or ``(n_seeds, n_utterances, n_settings)``
        Each utterance's value at each setting (for each seed), finite; at least 3 settings.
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
        ``effect`` (mean rho), ``ci``, ``p`` (two-sided), ``direction``, ``test`` and ``rho`` (each
        utterance's, an array ``(n_utterances,)``, or ``(n_seeds, n_utterances)`` with seeds).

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
    if v.ndim == 3 and v.shape[0] == 1:
        v = v[0]
    if v.ndim not in (2, 3) or v.shape[-1] != len(x) or len(x) < 3:
        raise VsynthError(f"{what}: need values ([n_seeds,] n_utterances, {len(x)}) over at least 3 settings, "
                          f"got {v.shape}")
    if not np.isfinite(v).all():
        raise VsynthError(f"{what}: the per-utterance values contain NaN or inf")
    rx = rankdata(x)
    rv = rankdata(v, axis=-1)
    rxc, rvc = rx - rx.mean(), rv - rv.mean(-1, keepdims=True)
    den = np.sqrt((rvc ** 2).sum(-1) * (rxc ** 2).sum())
    rho = np.where(den > 0, (rvc @ rxc) / np.where(den > 0, den, 1), 0.0)
    rho = _sample(rho, what, "the correlations")
    s = 1.0 if increasing else -1.0
    claimed, other = _greater(s * rho), _greater(-s * rho)
    return {"effect": float(rho.mean()), "ci": _interval(rho, n_boot), "p": min(1.0, 2 * min(claimed, other)),
            "direction": 1 if claimed <= other else -1, "rho": rho, **_how(rho)}
