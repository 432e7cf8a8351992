"""The paper's findings about its objective results (Sections 4-7), each decided by a paired test.

Every claim the text makes about Tables 3, 4, 5 and 7, Figures 4 and 5, and the measured properties of its
AAM and dynamic visemes, is one :class:`Finding`: where the paper says it, what it says, and the tests that
decide it. A finding is made of one or more *components* (``A`` beats ``B`` on a metric; ``A`` and ``B``
are similar; a metric rises along K; ...), each a paired test over the test utterances
(:mod:`common.stats`). By default (``seed_test="averaged"``, #23's rule) it takes each utterance's value
averaged over the training seeds, a Wilcoxon signed-rank test over the utterances: an inference about the
trained systems, averaged over their seeds. ``seed_test="crossed"`` (two seeds or more) takes every seed's
per-utterance values and counts the seeds as a second sample crossed with the utterances (a t-test on the
random-intercepts model, :func:`common.stats.crossed_mean`): an inference about training the systems again
with new seeds, which keeps its level when an effect moves from one run to the next, but which with 3
seeds has the seed variance from two degrees of freedom: on GRID s1 it decided 22 of 44 findings against
32.5 and reproduced its verdicts less often over disjoint seed sets (docs/lab-notebook.md, "Verdicts that count
the seeds"). All components of all findings form one family, corrected by Holm-Bonferroni at
:data:`ALPHA`; then

- a component *holds* when it is significant in the paper's direction, is *contradicted* when significant
  the other way, and is *inconclusive* otherwise (its confidence interval is printed);
- a finding holds when all its components hold, is contradicted when any is contradicted, and is
  inconclusive otherwise. A finding whose systems were not run is "not run"; none is ever dropped.

How we read the paper's words (its text gives no numbers for them):

- "A beats B": a one-sided test of the paired differences (Wilcoxon, or the crossed t with seeds), no
  minimum effect.
- "clearly", "substantially": the effect must exceed a minimum, tested against the shifted null (``d <= delta``):
  :data:`SUBSTANTIAL` = Corr 0.005, NRMSE 2% and GV 3% of B's mean. The smallest effects the paper calls so
  are Corr 0.01, NRMSE 4.9% and GV 10% (HMM_DV against DNN_DV, "substantially worse ... across all
  measures"): our minimum is a third to a half of those, so a real but tiny gain is not "substantial" while
  each of the paper's own is.
- "similar", "very similar": equivalence by two one-sided tests (TOST) within :data:`SIMILAR` = Corr 0.02 and
  NRMSE 5% of the pair's mean, on both Corr and NRMSE ("similar performance in terms of correlation and
  NRMSE"); the paper's own similar pairs differ by at most 0.01 Corr and 3% NRMSE.
- "reduces / improves as K increases": each utterance's Spearman rho between the setting and the metric,
  (per seed, with seeds) tested against 0 (:func:`common.stats.trend`).
- "DVs are more effective than phonemes", "dynamic visemes outperform": NRMSE (in the paper's own Tables 5
  and 7 the DNN's DV Corr is 0.01 below its phoneme Corr while its NRMSE is lower).
- "GV is effected less" by predicted DVs: the relative worsening of GV from reference to predicted DVs is
  smaller than that of Corr and of NRMSE, per utterance.
- Measured properties: "the first five coefficients represent 80% of the variance" holds when the 95%
  bootstrap interval of the test tracks' share lies within 0.75-0.85 (about 80%), is contradicted when it
  lies wholly outside; "dynamic viseme segments are longer" (183 against 84 ms) is a paired test of each test
  utterance's mean DV and mean phone duration. These two describe the corpus and its AAM, not the systems,
  and have no seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common import stats
from common.errors import VsynthError

from reports.systems import SWEEP_K, SWEEP_L, SWEEPS

ALPHA = 0.05
SUBSTANTIAL = {"corr": ("abs", 0.005), "nrmse": ("rel", 0.02), "gv": ("rel", 0.03)}
SIMILAR = {"corr": ("abs", 0.02), "nrmse": ("rel", 0.05)}
HIGHER = {"corr": True, "nrmse": False, "gv": True}
SEED_TESTS = ("averaged", "crossed")
LABEL = {"corr": "Corr", "nrmse": "NRMSE", "gv": "GV"}


@dataclass(frozen=True)
class Component:
    """One test of a finding. ``kind``: ``better`` (``a`` better than ``b`` on ``metric``; ``a``/``b`` a system
    or a tuple of systems whose per-utterance values are averaged), ``similar``, ``trend`` (``a`` the systems
    along ``x``, ``sign`` +1 rising / -1 falling), ``less_affected`` (GV's relative worsening from ``a`` to ``b``
    below ``metric``'s), ``band`` (a measured share within ``band``), ``longer`` (DV segments longer than
    phones)."""

    kind: str
    a: object = None
    b: object = None
    metric: str = "corr"
    substantial: bool = False
    x: tuple = ()
    sign: int = 1
    band: tuple = ()

    def systems(self) -> tuple[str, ...]:
        out = []
        for s in (self.a, self.b):
            if isinstance(s, str):
                out.append(s)
            elif isinstance(s, tuple):
                out += list(s)
        return tuple(out)


@dataclass(frozen=True)
class Finding:
    key: str
    where: str
    claim: str
    components: tuple[Component, ...]

    def needed(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s for c in self.components for s in c.systems()))


def _name(s) -> str:
    if isinstance(s, tuple):
        return "mean(" + ", ".join(x.split("_")[-1] for x in s) + ")"
    return str(s)


def _values(results, s, metric, per_seed: bool = False) -> np.ndarray:
    """System ``s``'s per-utterance ``metric``: averaged over seeds ``(n_utterances,)``, or with ``per_seed``
    every seed's ``(n_seeds, n_utterances)`` (``{metric}_per_seed``; results without it, of one seed, give
    one row). A tuple of systems is averaged by :func:`_getter`, which checks their shapes first."""
    r = results[s]
    if per_seed:
        if f"{metric}_per_seed" not in r and r.get("n_seeds", 1) > 1:
            raise VsynthError(f"{s}: results of {r['n_seeds']} seeds without each seed's values ({metric}_per_seed); "
                              f"re-run the report, or check with seed_test='averaged'")
        return np.atleast_2d(np.asarray(r.get(f"{metric}_per_seed", r[metric]), dtype=np.float64))
    return np.asarray(r[metric], dtype=np.float64)


def _threshold(table, metric, base: float) -> float:
    how, v = table[metric]
    return v if how == "abs" else v * abs(base)


def _getter(results: dict, per_seed: bool):
    """``values(system, metric)`` for one component: :func:`_values`, refusing systems of one test evaluated
    on different seeds or utterances (results of mixed runs)."""
    shapes = {}

    def values(s, metric):
        names = s if isinstance(s, tuple) else (s,)
        parts = [_values(results, x, metric, per_seed) for x in names]
        shapes.update((x, v.shape) for x, v in zip(names, parts))
        if len(set(shapes.values())) > 1:
            raise VsynthError(f"the systems of one test were evaluated on different seeds or utterances: "
                              f"{', '.join(f'{n} {sh}' for n, sh in shapes.items())}")
        return np.mean(parts, 0) if isinstance(s, tuple) else parts[0]

    return values


def _fact_component(c: Component, corpus_facts: dict, n_boot: int) -> dict:
    """The two components that describe the corpus and its AAM (``band``, ``longer``): no systems, no seeds."""
    if c.kind == "band":
        share = np.asarray(corpus_facts["first5_share"], dtype=np.float64)
        lo, hi = corpus_facts["first5_ci"]
        inside = c.band[0] <= lo and hi <= c.band[1]
        outside = hi < c.band[0] or lo > c.band[1]
        return {"p": None, "direction": 1 if inside else -1 if outside else 0, "effect": float(share),
                "ci": (lo, hi), "text": f"first 5 coefficients hold {float(share):.1%} of the AAM's variance on its training tracks "
                                        f"(about 80%: {c.band[0]:.0%}-{c.band[1]:.0%})"}
    dv, ph = (np.asarray(corpus_facts[k], dtype=np.float64) for k in ("dv_ms", "phone_ms"))
    r = stats.directional(dv, ph, True, 0.0, what="DV vs phone duration", n_boot=n_boot)
    r["text"] = (f"mean DV segment {dv.mean():.0f} ms vs phone {ph.mean():.0f} ms (ratio {dv.mean() / ph.mean():.2f};"
                 f" paper 183 / 84 ms, 2.18)")
    return r


def run_component(c: Component, results: dict, corpus_facts: dict, n_boot: int = stats.BOOTSTRAP,
                  seed_test: str = "averaged") -> dict:
    """The test of one component: ``{"p", "direction", "effect", "ci", "text", "test"}`` (``p`` None for the
    measured-share ``band`` components, which are decided by their interval). ``seed_test``: see the module
    docstring."""
    if seed_test not in SEED_TESTS:
        raise ValueError(f"seed_test must be one of {SEED_TESTS}, got {seed_test!r}")
    values = _getter(results, seed_test == "crossed")
    if c.kind in ("better", "similar"):
        a, b = values(c.a, c.metric), values(c.b, c.metric)
        label = LABEL[c.metric]
        ma, mb = a.mean(), b.mean()
        if c.kind == "better":
            delta = _threshold(SUBSTANTIAL, c.metric, mb) if c.substantial else 0.0
            r = stats.directional(a, b, HIGHER[c.metric], delta, what=f"{_name(c.a)} vs {_name(c.b)}", n_boot=n_boot)
            sub = f", at least {delta:.3g}" if c.substantial else ""
            r["text"] = f"{label} {_name(c.a)} {ma:.4g} vs {_name(c.b)} {mb:.4g}{sub}"
        else:
            margin = _threshold(SIMILAR, c.metric, (ma + mb) / 2)
            r = stats.equivalence(a, b, margin, what=f"{_name(c.a)} vs {_name(c.b)}", n_boot=n_boot)
            r["text"] = f"{label} {_name(c.a)} {ma:.4g} vs {_name(c.b)} {mb:.4g}, similar within {margin:.3g}"
        return r
    if c.kind == "trend":
        v = np.stack([values(n, c.metric) for n in c.a], -1)
        r = stats.trend(v, c.x, increasing=c.sign > 0, what=f"{c.metric} along {c.x}", n_boot=n_boot)
        means = " / ".join(f"{m:.4g}" for m in v.reshape(-1, len(c.a)).mean(0))
        r["text"] = (f"{LABEL[c.metric]} {'rises' if c.sign > 0 else 'falls'} with {c.x[0]}..{c.x[-1]}: means {means}; "
                     f"per-utterance Spearman rho")
        r.pop("rho", None)
        return r
    if c.kind == "less_affected":
        def worse(metric):
            ref, pred = values(c.a, metric), values(c.b, metric)
            d = (ref - pred) if HIGHER[metric] else (pred - ref)
            return d / np.maximum(np.abs(ref), 1e-12)
        w_gv, w_other = worse("gv"), worse(c.metric)
        r = stats.directional(w_gv, w_other, higher_is_better=False, what="relative worsening", n_boot=n_boot)
        r["text"] = (f"relative worsening from {c.a} to {c.b}: GV {w_gv.mean():+.3f} vs {LABEL[c.metric]} "
                     f"{w_other.mean():+.3f}")
        return r
    if c.kind in ("band", "longer"):
        return _fact_component(c, corpus_facts, n_boot)
    raise ValueError(f"unknown component kind {c.kind!r}")


def check(results: dict, corpus_facts: dict | None = None, alpha: float = ALPHA,
          n_boot: int = stats.BOOTSTRAP, seed_test: str = "averaged") -> list[dict]:
    """Every finding against ``results`` (per system: per-utterance ``corr``, ``nrmse``, ``gv`` averaged over
    seeds, and each seed's as ``corr_per_seed``, ... ``(n_seeds, n_utterances)``, as
    :func:`reports.experiments.report.aggregate` gives them) and ``corpus_facts`` (``first5_share``, ``first5_ci``,
    ``dv_ms``, ``phone_ms``): per finding ``{"finding", "verdict" ("holds" | "contradicted" | "inconclusive" |
    "not run"), "components": [...]}``, each component with its effect, CI (``n_boot`` bootstrap resamples;
    the t interval under ``crossed``), raw and Holm-adjusted p and verdict. ``seed_test``: ``"averaged"`` (per-utterance values
    averaged over the seeds, the default) or ``"crossed"`` (the seeds counted); the same with one seed."""
    corpus_facts = corpus_facts or {}
    out, family = [], []
    for f in FINDINGS:
        missing = [s for s in f.needed() if s not in results]
        needs_facts = any(c.kind in ("band", "longer") for c in f.components)
        if missing or (needs_facts and not corpus_facts):
            out.append({"finding": f, "verdict": "not run", "components": []})
            continue
        comps = [run_component(c, results, corpus_facts, n_boot, seed_test) for c in f.components]
        family += [r for r in comps if r["p"] is not None]
        out.append({"finding": f, "verdict": None, "components": comps})
    adjusted = stats.holm_adjusted([r["p"] for r in family]) if family else []
    for r, pa in zip(family, adjusted):
        r["p_holm"] = pa
    for row in out:
        if row["verdict"] is not None:
            continue
        for r in row["components"]:
            if r["p"] is None:
                r["verdict"] = {1: "holds", -1: "contradicted", 0: "inconclusive"}[r["direction"]]
            elif r["p_holm"] < alpha:
                r["verdict"] = "holds" if r["direction"] > 0 else "contradicted"
            else:
                r["verdict"] = "inconclusive"
        v = [r["verdict"] for r in row["components"]]
        row["verdict"] = ("contradicted" if "contradicted" in v else "holds" if all(x == "holds" for x in v)
                          else "inconclusive")
    return out


# --- the findings ------------------------------------------------------------------------------------------------

def _better(a, b, *metrics, substantial=False):
    return tuple(Component("better", a, b, m, substantial) for m in metrics)


def _similar(a, b, *metrics):
    return tuple(Component("similar", a, b, m) for m in metrics)


def _trend(names, x, metric, sign):
    return (Component("trend", tuple(names), None, metric, x=tuple(x), sign=sign),)


def _best(names, *metrics):
    return tuple(c for other in names[1:] for c in _better(names[0], other, *metrics))


def _sweep_l(model, L):
    return f"SWEEP_L_{model}_{L}"


def _sweep_k(model, k):
    return f"SWEEP_K_{model}_{k}"


def _findings() -> list[Finding]:
    F = []

    def add(key, where, claim, *components):
        comps = tuple(c for group in components for c in group)
        F.append(Finding(key, where, claim, comps))

    # --- Sections 4.1.2 and 6: the corpus and its AAM -------------------------------------------------------------
    add("s4-dv-length", "4.1.2", "Dynamic viseme segments are longer than phoneme segments (183 against 84 ms)",
        (Component("longer"),))
    add("s6-first5", "6", "The first five AAM coefficients represent about 80% of the variance",
        (Component("band", band=(0.75, 0.85)),))
    # --- Section 6.1, Table 3 --------------------------------------------------------------------------------------
    add("t3-context-a", "6.1, Table 3", "Phoneme context helps: System B (M = 11) beats System A (M = 1)",
        _better("FEAT_B", "FEAT_A", "corr", "nrmse"))
    add("t3-context-c", "6.1, Table 3", "System C (M = 1 with the acoustic class) also performs poorly: D "
        "(M = 11, acoustic class, span) beats it", _better("FEAT_D", "FEAT_C", "corr", "nrmse"))
    wide = ["FEAT_B", "FEAT_D", "FEAT_E", "FEAT_F", "FEAT_G"]
    add("t3-all-m11", "6.1, Table 3", "Every system with phoneme context (B, D-G) has a higher Corr than both "
        "systems without (A, C)", *[_better(w, n, "corr") for w in wide for n in ("FEAT_A", "FEAT_C")])
    g = ["FEAT_G", "FEAT_A", "FEAT_B", "FEAT_C", "FEAT_D", "FEAT_E", "FEAT_F"]
    add("t3-all-features", "6.1, Table 3", "Using all frame-level features (System G) gives the best "
        "performance: a lower NRMSE than each other system (its Corr, 0.81, ties D's and F's in the paper's own "
        "table, so Corr is not tested)", _best(g, "nrmse"))
    add("t3-acoustic", "6.1, Table 3", "Phoneme context together with acoustic class plays a crucial role: "
        "with context, the systems with the acoustic class (D, F) have a lower NRMSE than E without it",
        _better("FEAT_D", "FEAT_E", "nrmse"), _better("FEAT_F", "FEAT_E", "nrmse"))
    # --- Section 6.2.1, Table 4 ------------------------------------------------------------------------------------
    add("t4-wide", "6.2.1, Table 4", "For the DNN, wide-window features clearly outperform concatenated ones",
        _better("WIN_DNN_WIDE", "WIN_DNN_CONCAT", "corr", "nrmse", substantial=True))
    add("t4-m2m", "6.2.1, Table 4", "For the LSTM, many-to-many outputs a more accurate AAM sequence than "
        "many-to-one", _better("WIN_LSTM_M2M", "WIN_LSTM_M2O", "corr", "nrmse"))
    add("t4-gv", "6.2.1, Table 4", "The wide DNN and the many-to-many LSTM have very similar Corr and NRMSE, "
        "but the LSTM's GV is substantially higher", _similar("WIN_LSTM_M2M", "WIN_DNN_WIDE", "corr", "nrmse"),
        _better("WIN_LSTM_M2M", "WIN_DNN_WIDE", "gv", substantial=True))
    # --- Section 6.2.2, Figures 4 and 5 ----------------------------------------------------------------------------
    for model in ("DNN", "LSTM"):
        add(f"f4-nrmse-{model.lower()}", "6.2.2, Figure 4", f"NRMSE reduces as the input length K increases "
            f"({model})", _trend(SWEEPS["fig4"][model], SWEEP_K, "nrmse", -1))
    add("f4-gv-lstm", "6.2.2, Figure 4", "GV improves with increasing K for the LSTM",
        _trend(SWEEPS["fig4"]["LSTM"], SWEEP_K, "gv", +1))
    peak = tuple(_sweep_k("DNN", k) for k in (9, 11))
    add("f4-gv-dnn-peak", "6.2.2, Figure 4", "For the DNN, GV peaks between K = 9 and K = 11: its GV there "
        "(the mean of K = 9 and 11) is above that of shorter (K = 1-7) and of longer inputs (K = 13-23)",
        _better(peak, tuple(_sweep_k("DNN", k) for k in SWEEP_K if k < 9), "gv"),
        _better(peak, tuple(_sweep_k("DNN", k) for k in SWEEP_K if k > 11), "gv"))
    to5 = [L for L in SWEEP_L if L <= 5]
    for model in ("DNN", "LSTM"):
        add(f"f5-nrmse-{model.lower()}", "6.2.2, Figure 5", f"NRMSE reduces as the output length L increases to "
            f"5 ({model})", _trend([_sweep_l(model, L) for L in to5], to5, "nrmse", -1))
    from5 = [L for L in SWEEP_L if L >= 5]
    add("f5-gv-lstm", "6.2.2, Figure 5", "For the LSTM, GV reduces up to L = 5 and then increases",
        _trend([_sweep_l("LSTM", L) for L in to5], to5, "gv", -1),
        _trend([_sweep_l("LSTM", L) for L in from5], from5, "gv", +1))
    from3 = [L for L in SWEEP_L if L >= 3]
    add("f5-gv-dnn", "6.2.2, Figure 5", "For the DNN, GV decreases from L = 3",
        _trend([_sweep_l("DNN", L) for L in from3], from3, "gv", -1))
    # --- Section 6.3, Table 5 --------------------------------------------------------------------------------------
    for model in ("DNN", "LSTM"):
        u = lambda x: f"UNIT_{model}_{x}"  # noqa: E731
        m = model.lower()
        add(f"t5-ph-sv-{m}", "6.3, Table 5", f"Phonemes are a better unit than static visemes ({model})",
            _better(u("PH"), u("SV"), "corr", "nrmse"))
        add(f"t5-dv-{m}", "6.3, Table 5", f"Dynamic visemes outperform both static visemes and phonemes "
            f"({model}, NRMSE)", _better(u("DV"), u("PH"), "nrmse"), _better(u("DV"), u("SV"), "nrmse"))
        add(f"t5-dv-smooth-{m}", "6.3, Table 5", f"Dynamic visemes alone give an over-smoothed output, which "
            f"adding phonemes alleviates: the GV of DV below that of PH+DV ({model})",
            _better(u("PH_DV"), u("DV"), "gv"))
        units = [u("PH_DV"), u("PH"), u("SV"), u("DV")]
        add(f"t5-phdv-{m}", "6.3, Table 5", f"Phonemes + dynamic visemes give the best performance ({model}): a "
            f"higher Corr and a lower NRMSE than each other unit", _best(units, "corr", "nrmse"))
        add(f"t5-phdv-gv-{m}", "6.3, Table 5", f"Phonemes + dynamic visemes give the highest GV of the four "
            f"units ({model})", _best(units, "gv"))
    # --- Section 7.1, Table 7 --------------------------------------------------------------------------------------
    for unit in ("PH", "DV", "PH_DV", "PH_DV_PRED"):
        add(f"t7-similar-{unit.lower()}", "7.1, Table 7", f"The DNN and the LSTM have similar Corr and NRMSE on "
            f"the same units ({unit})", _similar(f"LSTM_{unit}", f"DNN_{unit}", "corr", "nrmse"))
    for unit in ("PH", "DV", "PH_DV", "PH_DV_PRED"):
        add(f"t7-gv-{unit.lower()}", "7.1, Table 7", f"The LSTM's GV is higher than the DNN's on the same units "
            f"({unit})", _better(f"LSTM_{unit}", f"DNN_{unit}", "gv"))
    for hmm, others in (("HMM_PH", ("DNN_PH", "LSTM_PH")), ("HMM_DV", ("DNN_DV", "LSTM_DV"))):
        add(f"t7-hmm-{hmm[-2:].lower()}", "7.1, Table 7", f"{hmm} is substantially worse than the DNN and LSTM "
            f"systems across all measures", *[_better(o, hmm, "corr", "nrmse", "gv", substantial=True)
                                              for o in others])
    for model in ("HMM", "DNN", "LSTM"):
        add(f"t7-dv-ph-{model.lower()}", "7.1, Table 7", f"As a single unit, DVs are more effective than "
            f"phonemes ({model}, NRMSE)", _better(f"{model}_DV", f"{model}_PH", "nrmse"))
    for model in ("DNN", "LSTM"):
        a, ph, pred = f"{model}_PH_DV", f"{model}_PH", f"{model}_PH_DV_PRED"
        m = model.lower()
        add(f"t7-phdv-{m}", "7.1, Table 7", f"{model}: phonemes + reference DVs substantially better than "
            f"phonemes", _better(a, ph, "corr", "nrmse", substantial=True))
        add(f"t7-pred-worse-{m}", "7.1, Table 7", f"{model}: with predicted DVs Corr and NRMSE worsen against "
            f"reference DVs", _better(a, pred, "corr", "nrmse"))
        add(f"t7-pred-gv-less-{m}", "7.1, Table 7", f"{model}: with predicted DVs GV is affected less than Corr "
            f"and NRMSE", (Component("less_affected", a, pred, "corr"), Component("less_affected", a, pred, "nrmse")))
        add(f"t7-ph-pred-{m}", "7.1, Table 7", f"{model}: phonemes alone beat phonemes + predicted DVs in Corr and "
            f"NRMSE", _better(ph, pred, "corr", "nrmse"))
        add(f"t7-pred-gv-{m}", "7.1, Table 7", f"{model}: inversely, GV is substantially better with predicted DVs "
            f"than with phonemes alone", _better(pred, ph, "gv", substantial=True))
    add("t7-pred-gv-up-dnn", "7.1, Table 7", "With predicted DVs the GV actually increases for the DNN",
        _better("DNN_PH_DV_PRED", "DNN_PH_DV", "gv"))
    return F


FINDINGS = _findings()
