"""The paper's findings about its objective results (Sections 6.1-7.1), each checked on our numbers.

Every claim the text makes about Tables 3, 4, 5 and 7 and Figures 4 and 5 is one :class:`Finding`: where
the paper says it, what it says, and a check that compares our numbers the way the claim does. Each check
returns ``(holds, the numbers it compared)``; a finding whose systems were not run is ``None`` ("not run"),
and one that fails is reported as failing, never dropped. ``results`` maps a system name to its metrics
(``corr_mean``, ``nrmse_mean``, ``gv_mean``; :func:`common.metrics.evaluate`); the sweeps' systems are
named as in :data:`reports.systems.SWEEPS`.

How we read claims that are not comparisons of two cells:

- "similar" Corr: within 0.02 (the paper's own "similar" pairs differ by at most 0.01);
- "substantially worse ... across all measures": lower Corr, higher NRMSE and lower GV;
- "DVs are more effective than phonemes" / "dynamic visemes outperform": lower NRMSE (in the paper's own
  Tables 5 and 7 the DNN's DV Corr is 0.01 below its phoneme Corr while its NRMSE is lower);
- "reduces (improves) as K increases": Spearman rank correlation of NRMSE (GV) with K at most -0.5 (at
  least 0.5) over K = 1, 3, ..., 23; "a peak between K = 9 and K = 11": the largest GV at K = 9 or 11.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .systems import SWEEP_K, SWEEPS


@dataclass(frozen=True)
class Finding:
    key: str
    where: str
    claim: str
    systems: tuple[str, ...]
    check: Callable


def _m(results, name, metric):
    return results[name][f"{metric}_mean"]


def _fmt(results, name, metric):
    v = _m(results, name, metric)
    return f"{name} {metric.upper() if metric != 'corr' else 'Corr'} {v:.3f}" if metric == "corr" else \
        f"{name} {metric.upper()} {v:.2f}" if metric == "nrmse" else f"{name} GV {v:.0f}"


def _better(a, b, metric):
    """``a`` better than ``b`` on ``metric`` (Corr and GV higher, NRMSE lower)."""
    def check(r):
        x, y = _m(r, a, metric), _m(r, b, metric)
        return (x < y if metric == "nrmse" else x > y), f"{_fmt(r, a, metric)} vs {_fmt(r, b, metric)}"
    return check


def _all(*checks):
    def check(r):
        out = [c(r) for c in checks]
        return all(h for h, _ in out), "; ".join(t for _, t in out)
    return check


def _similar_corr(a, b, tol=0.02):
    def check(r):
        x, y = _m(r, a, "corr"), _m(r, b, "corr")
        return abs(x - y) <= tol, f"Corr {a} {x:.3f} vs {b} {y:.3f} (|diff| {abs(x - y):.3f}, similar: <= {tol})"
    return check


def _best(names, metric):
    def check(r):
        vals = {n: _m(r, n, metric) for n in names}
        best = (min if metric == "nrmse" else max)(vals, key=vals.get)
        top = vals[names[0]]
        holds = all((top <= v if metric == "nrmse" else top >= v) for v in vals.values())
        other = _fmt(r, best, metric) if best != names[0] else "none better"
        return holds, f"{_fmt(r, names[0], metric)}; best of the others {other}"
    return check


def _spearman(x, y):
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    return float(np.corrcoef(rx, ry)[0, 1])


def _trend(model, metric, sign):
    names = SWEEPS["fig4"][model]

    def check(r):
        vals = [_m(r, n, metric) for n in names]
        rho = _spearman(SWEEP_K, vals)
        return (rho <= -0.5 if sign < 0 else rho >= 0.5), \
            f"{model} {metric.upper() if metric == 'nrmse' else 'GV'} at K = 1 / 11 / 23: " \
            f"{vals[0]:.4g} / {vals[5]:.4g} / {vals[-1]:.4g}; Spearman rho with K {rho:+.2f}"
    return check, tuple(names)


def _peak_gv(model, allowed=(9, 11)):
    names = SWEEPS["fig4"][model]

    def check(r):
        vals = [_m(r, n, "gv") for n in names]
        k = SWEEP_K[int(np.argmax(vals))]
        return k in allowed, (f"{model} GV largest at K = {k} ({max(vals):.0f}; K = 9 / 11: {vals[4]:.0f} / "
                              f"{vals[5]:.0f})")
    return check, tuple(names)


def _sweep_l(model, L):
    return f"SWEEP_L_{model}_{L}"


def _findings() -> list[Finding]:
    F = []

    def add(key, where, claim, systems, check):
        F.append(Finding(key, where, claim, tuple(systems), check))
    # --- Section 6.1, Table 3 ------------------------------------------------------------------------------
    add("t3-context-a", "6.1, Table 3", "Phoneme context helps: System B (M = 11) beats System A (M = 1)",
        ["FEAT_B", "FEAT_A"], _all(_better("FEAT_B", "FEAT_A", "corr"), _better("FEAT_B", "FEAT_A", "nrmse")))
    add("t3-context-c", "6.1, Table 3", "System C (M = 1 with the acoustic class) also performs poorly: D "
        "(M = 11, acoustic class, span) beats it", ["FEAT_D", "FEAT_C"],
        _all(_better("FEAT_D", "FEAT_C", "corr"), _better("FEAT_D", "FEAT_C", "nrmse")))
    wide = ["FEAT_B", "FEAT_D", "FEAT_E", "FEAT_F", "FEAT_G"]
    add("t3-all-m11", "6.1, Table 3", "Every system with phoneme context (B, D-G) has a higher Corr than both "
        "systems without (A, C)", wide + ["FEAT_A", "FEAT_C"],
        lambda r: (min(_m(r, n, "corr") for n in wide) > max(_m(r, n, "corr") for n in ("FEAT_A", "FEAT_C")),
                   f"least Corr with context {min(_m(r, n, 'corr') for n in wide):.3f} vs most without "
                   f"{max(_m(r, n, 'corr') for n in ('FEAT_A', 'FEAT_C')):.3f}"))
    g = ["FEAT_G", "FEAT_A", "FEAT_B", "FEAT_C", "FEAT_D", "FEAT_E", "FEAT_F"]
    add("t3-all-features", "6.1, Table 3", "Using all frame-level features (System G) gives the best "
        "performance: the lowest NRMSE and the highest Corr", g, _all(_best(g, "nrmse"), _best(g, "corr")))
    add("t3-acoustic", "6.1, Table 3", "Phoneme context together with acoustic class plays a crucial role: "
        "with context, the systems with the acoustic class (D, F) have a lower NRMSE than E without it",
        ["FEAT_D", "FEAT_F", "FEAT_E"], _all(_better("FEAT_D", "FEAT_E", "nrmse"),
                                             _better("FEAT_F", "FEAT_E", "nrmse")))
    # --- Section 6.2.1, Table 4 ----------------------------------------------------------------------------
    add("t4-wide", "6.2.1, Table 4", "For the DNN, wide-window features clearly outperform concatenated ones",
        ["WIN_DNN_WIDE", "WIN_DNN_CONCAT"], _all(_better("WIN_DNN_WIDE", "WIN_DNN_CONCAT", "corr"),
                                                 _better("WIN_DNN_WIDE", "WIN_DNN_CONCAT", "nrmse")))
    add("t4-m2m", "6.2.1, Table 4", "For the LSTM, many-to-many outputs a more accurate AAM sequence than "
        "many-to-one", ["WIN_LSTM_M2M", "WIN_LSTM_M2O"], _all(_better("WIN_LSTM_M2M", "WIN_LSTM_M2O", "corr"),
                                                             _better("WIN_LSTM_M2M", "WIN_LSTM_M2O", "nrmse")))
    add("t4-gv", "6.2.1, Table 4", "The wide DNN and the many-to-many LSTM have very similar Corr, but the "
        "LSTM's GV is substantially higher", ["WIN_LSTM_M2M", "WIN_DNN_WIDE"],
        _all(_similar_corr("WIN_LSTM_M2M", "WIN_DNN_WIDE"), _better("WIN_LSTM_M2M", "WIN_DNN_WIDE", "gv")))
    # --- Section 6.2.2, Figures 4 and 5 --------------------------------------------------------------------
    for model in ("DNN", "LSTM"):
        chk, names = _trend(model, "nrmse", -1)
        add(f"f4-nrmse-{model.lower()}", "6.2.2, Figure 4", f"NRMSE reduces as the input length K increases "
            f"({model})", names, chk)
    chk, names = _trend("LSTM", "gv", +1)
    add("f4-gv-lstm", "6.2.2, Figure 4", "GV improves with increasing K for the LSTM", names, chk)
    chk, names = _peak_gv("DNN")
    add("f4-gv-dnn-peak", "6.2.2, Figure 4", "For the DNN, GV peaks between K = 9 and K = 11", names, chk)
    for model in ("DNN", "LSTM"):
        add(f"f5-nrmse-{model.lower()}", "6.2.2, Figure 5", f"NRMSE reduces as the output length L increases to "
            f"5 ({model})", [_sweep_l(model, 5), _sweep_l(model, 1)],
            _better(_sweep_l(model, 5), _sweep_l(model, 1), "nrmse"))
    add("f5-gv-lstm", "6.2.2, Figure 5", "For the LSTM, GV reduces up to L = 5 and then increases",
        [_sweep_l("LSTM", L) for L in (5, 1, 9)], _all(_better(_sweep_l("LSTM", 1), _sweep_l("LSTM", 5), "gv"),
                                                     _better(_sweep_l("LSTM", 9), _sweep_l("LSTM", 5), "gv")))
    add("f5-gv-dnn", "6.2.2, Figure 5", "For the DNN, GV decreases from L = 3", [_sweep_l("DNN", 3),
                                                                                  _sweep_l("DNN", 9)],
        _better(_sweep_l("DNN", 3), _sweep_l("DNN", 9), "gv"))
    # --- Section 6.3, Table 5 ------------------------------------------------------------------------------
    for model in ("DNN", "LSTM"):
        u = lambda x: f"UNIT_{model}_{x}"  # noqa: E731
        add(f"t5-ph-sv-{model.lower()}", "6.3, Table 5", f"Phonemes are a better unit than static visemes "
            f"({model})", [u("PH"), u("SV")], _all(_better(u("PH"), u("SV"), "corr"),
                                                   _better(u("PH"), u("SV"), "nrmse")))
        add(f"t5-dv-{model.lower()}", "6.3, Table 5", f"Dynamic visemes outperform both static visemes and "
            f"phonemes ({model}, NRMSE)", [u("DV"), u("PH"), u("SV")],
            _all(_better(u("DV"), u("PH"), "nrmse"), _better(u("DV"), u("SV"), "nrmse")))
        units = [u("PH_DV"), u("PH"), u("SV"), u("DV")]
        add(f"t5-phdv-{model.lower()}", "6.3, Table 5", f"Phonemes + dynamic visemes give the best "
            f"performance ({model}): the highest Corr and the lowest NRMSE of the four units", units,
            _all(_best(units, "corr"), _best(units, "nrmse")))
    # --- Section 7.1, Table 7 ------------------------------------------------------------------------------
    for unit in ("PH", "DV", "PH_DV"):
        add(f"t7-similar-{unit.lower()}", "7.1, Table 7", f"The DNN and the LSTM have similar Corr on the same "
            f"units ({unit})", [f"LSTM_{unit}", f"DNN_{unit}"], _similar_corr(f"LSTM_{unit}", f"DNN_{unit}"))
    for unit in ("PH", "DV", "PH_DV", "PH_DV_PRED"):
        add(f"t7-gv-{unit.lower()}", "7.1, Table 7", f"The LSTM's GV is higher than the DNN's on the same units "
            f"({unit})", [f"LSTM_{unit}", f"DNN_{unit}"], _better(f"LSTM_{unit}", f"DNN_{unit}", "gv"))
    for hmm, others in (("HMM_PH", ("DNN_PH", "LSTM_PH")), ("HMM_DV", ("DNN_DV", "LSTM_DV"))):
        add(f"t7-hmm-{hmm[-2:].lower()}", "7.1, Table 7", f"{hmm} is substantially worse than the DNN and LSTM "
            f"systems across all measures", [hmm, *others],
            _all(*[_better(o, hmm, m) for o in others for m in ("corr", "nrmse", "gv")]))
    for model in ("HMM", "DNN", "LSTM"):
        add(f"t7-dv-ph-{model.lower()}", "7.1, Table 7", f"As a single unit, DVs are more effective than "
            f"phonemes ({model}, NRMSE)", [f"{model}_DV", f"{model}_PH"],
            _better(f"{model}_DV", f"{model}_PH", "nrmse"))
    for model in ("DNN", "LSTM"):
        a, ph, pred = f"{model}_PH_DV", f"{model}_PH", f"{model}_PH_DV_PRED"
        add(f"t7-phdv-{model.lower()}", "7.1, Table 7", f"{model}: phonemes + reference DVs substantially "
            f"better than phonemes", [a, ph], _all(_better(a, ph, "corr"), _better(a, ph, "nrmse")))
        add(f"t7-pred-worse-{model.lower()}", "7.1, Table 7", f"{model}: with predicted DVs Corr and NRMSE "
            f"worsen against reference DVs", [a, pred], _all(_better(a, pred, "corr"), _better(a, pred, "nrmse")))
        add(f"t7-ph-pred-{model.lower()}", "7.1, Table 7", f"{model}: phonemes alone beat phonemes + predicted "
            f"DVs in Corr and NRMSE", [ph, pred], _all(_better(ph, pred, "corr"), _better(ph, pred, "nrmse")))
        add(f"t7-pred-gv-{model.lower()}", "7.1, Table 7", f"{model}: inversely, GV is substantially better "
            f"with predicted DVs than with phonemes alone", [pred, ph], _better(pred, ph, "gv"))
    add("t7-pred-gv-up-dnn", "7.1, Table 7", "With predicted DVs the GV actually increases for the DNN",
        ["DNN_PH_DV_PRED", "DNN_PH_DV"], _better("DNN_PH_DV_PRED", "DNN_PH_DV", "gv"))
    return F


FINDINGS = _findings()


def check(results: dict) -> list[tuple[Finding, bool | None, str]]:
    """Every finding against ``results``: ``(finding, holds or None if not run, the numbers compared)``."""
    out = []
    for f in FINDINGS:
        if any(s not in results for s in f.systems):
            out.append((f, None, "not run"))
            continue
        holds, numbers = f.check(results)
        out.append((f, bool(holds), numbers))
    return out
