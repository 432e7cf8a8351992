"""A report's text: its tables (Markdown and CSV, beside the paper's values), the sweeps, the findings
table and the README that ties them together, rendered from the results :class:`reports.experiments.report.Report`
computed (running and caching stay there)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from reports.systems import EXTRA, SWEEP_X, SWEEPS, SYSTEMS, TABLES, describe

FIGURES = ("3", "4", "5", "7", "8")
FIGURE_FILES = {"3": "fig3_features.png", "4": "fig4_input_length.png", "5": "fig5_output_length.png",
                "7": "fig7_trajectories.png", "8": "fig8_frames.png"}
TABLES_RUN = ("table7", "table3", "table4", "table5")
METRICS = ("corr", "nrmse", "gv")
NOTES = [
    "Table 6 gives DNN as the model of LSTM_PH_DV_PRED; its name, Section 7.2 and Table 8 make it the LSTM "
    "(the LSTM_PH stage, then LSTM_PH_DV on the DVs of its track): we implement the LSTM.",
    "Table 4's many-to-many row (K = 11) prints exactly Table 7's LSTM_PH_DV (K = 17): 0.88 / 6.07 / 1478. We "
    "train K = 11 for Table 4, as its caption says, and K = 17 for Tables 5 and 7.",
    "Table 3's System G (all features, M = 11) is by definition the phoneme DNN of Tables 5 and 7, which the "
    "paper prints as 0.83 / 7.43 / 992 against G's 0.81 / 9.26 / 964: Table 3 was evidently measured in another "
    "setting. Here FEAT_G and DNN_PH are one model.",
    "Table 7's column header says RMSE; its values and Section 6 are NRMSE (x 100).",
    "Eq. 10's a_max - a_min is read as each coefficient's range over the whole test set (the 'vectors under "
    "test'), the same normaliser for every utterance; the per-utterance range is the other reading "
    "(common.metrics, nrmse_range='utterance').",
    "The standard deviation of DNN_DV's GV is 212.62 in Table 7 and 231 in Table 5 (same system, same mean).",
    "Section 4.1.3 says the fourth position, single, is used 'when there is only one frame in the syllable'; "
    "we read it as 'only one unit' (phoneme, viseme, syllable, word, phrase) in it.",
    "The paper's sentences of Figures 3 ('If dark came they would lose her') and 7-8 ('steve collects rare "
    "and novel coins') are not in our corpora: we draw the first test sentence.",
    "Figures 4 and 5 give no numbers: their rows have no paper column. Figure 5's K is the one chosen in "
    "Section 6.2.2 (11 for the DNN, 17 for the LSTM).",
    "The paper reports one training run per system. Here each system is trained with every seed of the run "
    "(mapper initialisation and data order, and the DV inventory's k-means); a table cell is the mean over "
    "seeds, '(sd)' the spread over test utterances (the mean of each seed's) as the paper prints it, '±' the "
    "sd of the mean over seeds. HMM_PH has no random element: one model serves every seed.",
    "The paper stops training on a validation set of its own (Section 5); here every mapper stops early on the "
    "corpus's validation split, and the fast preset keeps the paper's relative sizes (the DNN, the many-to-one "
    "and the encoder-decoder LSTM all 3 layers, a quarter of the paper's widths).",
]


def _paper() -> dict:
    return json.loads((Path(__file__).parent / "paper.json").read_text())


def _finding_json(row) -> dict:
    f = row["finding"]
    comps = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in c.items()} for c in row["components"]]
    return {"claim": f.claim, "where": f.where, "verdict": row["verdict"], "components": comps}


# --- tables ----------------------------------------------------------------------------------------------------

def _cell(res, k, digits):
    seed = f" ±{res[f'{k}_seed_sd']:.{digits}f}" if res.get("n_seeds", 1) > 1 else ""
    return f"{res[f'{k}_mean']:.{digits}f} ({res[f'{k}_sd']:.{digits}f}){seed}"


def _paper_cell(row, k, digits):
    m, sd = row[k]
    return f"{m:.{digits}f} ({sd:.{digits}f})"


def table(name: str, results: dict, paper: dict | None = None) -> tuple[str, str]:
    """Markdown and CSV of one table: ours and the paper's cell beside each, mean (sd over utterances) as the
    paper prints, and ± the sd over seeds when there are several."""
    paper = paper or _paper()
    spec_ = paper[name]
    n_seeds = max(r.get("n_seeds", 1) for r in results.values())
    how = f"mean over {n_seeds} seeds (sd over utterances) ±sd over seeds" if n_seeds > 1 else "mean (sd over utterances)"
    lines = [f"**{spec_['title']}** (ours, {how}; then the paper's)", "",
             "| System | paper's row | Corr | paper | NRMSE | paper | GV | paper |", "|---" * 8 + "|"]
    csv = ["system,paper_row,corr_mean,corr_sd,corr_seed_sd,nrmse_mean,nrmse_sd,nrmse_seed_sd,gv_mean,gv_sd,gv_seed_sd,"
           "n_seeds,paper_corr,paper_corr_sd,paper_nrmse,paper_nrmse_sd,paper_gv,paper_gv_sd"]
    for n, r in results.items():
        p = spec_["rows"].get(n)
        row = p["row"] if p else ("ours, not in the paper" if n in EXTRA else "-")
        pc = [_paper_cell(p, k, d) if p else "-" for k, d in (("corr", 2), ("nrmse", 2), ("gv", 0))]
        lines.append(f"| {n} | {row} | {_cell(r, 'corr', 3)} | {pc[0]} | {_cell(r, 'nrmse', 2)} | {pc[1]} | "
                     f"{_cell(r, 'gv', 0)} | {pc[2]} |")
        pv = [f"{v:g}" for k in ("corr", "nrmse", "gv") for v in p[k]] if p else [""] * 6
        ours = [f"{r.get(f'{k}_{s}', 0.0):.6g}" for k in METRICS for s in ("mean", "sd", "seed_sd")]
        csv.append(",".join([n, f'"{row}"'] + ours + [str(r.get("n_seeds", 1))] + pv))
    return "\n".join(lines) + "\n", "\n".join(csv) + "\n"


def sweep_table(name: str, results: dict) -> str:
    """The numbers of Figure 4 or 5: NRMSE and GV per model at each K (or L), ± the sd over seeds."""
    x = "K" if name == "fig4" else "L"
    title = "Figure 4: against the input length K (L = 3)" if name == "fig4" else \
        "Figure 5: against the output length L (K = 11 for the DNN, 17 for the LSTM)"
    lines = [f"**{title}**", "", "| model | " + " | ".join(f"{x} = {v}" for v in SWEEP_X[name]) + " |",
             "|---|" + "---|" * len(SWEEP_X[name])]
    for model, names in SWEEPS[name].items():
        for key, lab, d in (("nrmse", "NRMSE", 2), ("gv", "GV", 0)):
            cells = " | ".join(f"{results[n][f'{key}_mean']:.{d}f}" + (f" ±{results[n][f'{key}_seed_sd']:.{d}f}"
                                                                     if results[n].get("n_seeds", 1) > 1 else "")
                               for n in names)
            lines.append(f"| {model} {lab} | {cells} |")
    return "\n".join(lines) + "\n"


def _fmt_p(p) -> str:
    return "-" if p is None else f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def _fmt_num(x) -> str:
    return f"{x:+.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:+.2e}"


def findings_table(checked, alpha: float | None = None) -> str:
    """Every finding with its verdict and, per component, the effect, its 95% CI, the raw and Holm-adjusted p
    and the component's verdict."""
    from .findings import ALPHA

    alpha = ALPHA if alpha is None else alpha
    counts = {v: sum(row["verdict"] == v for row in checked) for v in ("holds", "contradicted", "inconclusive",
                                                                        "not run")}
    n_comp = sum(len(row["components"]) for row in checked)
    crossed = [c["n_seeds"] for row in checked for c in row["components"] if c.get("test") == "crossed-t"]
    lengths = any(c.get("test") == "wilcoxon" for row in checked for c in row["components"])
    if crossed:
        how = (f"every seed's per-utterance values, the {max(crossed)} seeds a second sample crossed with the "
               f"utterances: a t-test of the mean on the random-intercepts model, Satterthwaite's degrees of "
               f"freedom; TOST for 'similar', per-utterance Spearman per seed for trends"
               + ("; the corpus's own DV lengths by Wilcoxon, having no seeds" if lengths else "")
               + "; reports/experiments/findings.py")
        ci = "95% t interval" + (" (bootstrap for the DV lengths)" if lengths else "")
    else:
        how = ("per-utterance values averaged over seeds; Wilcoxon signed-rank, TOST for 'similar', per-utterance "
               "Spearman for trends; reports/experiments/findings.py")
        ci = "95% paired bootstrap"
    lines = [f"Of {len(checked)} findings: {counts['holds']} hold, {counts['contradicted']} are contradicted, "
             f"{counts['inconclusive']} are inconclusive, {counts['not run']} not run. Each is decided by paired "
             f"tests over the test utterances ({how}), Holm-Bonferroni over all "
             f"{n_comp} tests at alpha = {alpha}. Effect: the mean paired difference (first minus second), or the "
             f"mean Spearman rho of a trend; CI: {ci}.", "",
             "| | Where | The paper's finding | Test | Effect [95% CI] | p | p (Holm) | Verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for row in checked:
        f = row["finding"]
        verdict = row["verdict"] if row["verdict"] in ("holds", "not run") else f"**{row['verdict']}**"
        if not row["components"]:
            lines.append(f"| {f.key} | {f.where} | {f.claim} | not run | | | | {verdict} |")
            continue
        many = len(row["components"]) > 1
        for i, c in enumerate(row["components"]):
            lo, hi = c["ci"]
            eff = (f"{_fmt_num(c['effect'])} [{_fmt_num(lo)}, {_fmt_num(hi)}]" if c["p"] is not None else
                   f"{c['effect']:.3f} [{lo:.3f}, {hi:.3f}]")
            head = f"| {f.key} | {f.where} | {f.claim} |" if i == 0 else "| | | |"
            lines.append(f"{head} {c['text']} | {eff} | {_fmt_p(c['p'])} | {_fmt_p(c.get('p_holm'))} | "
                         f"{c['verdict'] if many else verdict} |")
        if many:
            lines.append(f"| | | | the finding, from its {len(row['components'])} tests | | | | {verdict} |")
    return "\n".join(lines) + "\n"


def readme(summary: dict, results: dict, tables, written, checked, paper) -> str:
    seeds = summary["seeds"]
    if seeds == [0]:
        seed_arg = ""
    elif seeds == list(range(len(seeds))):
        seed_arg = f" --seeds {len(seeds)}"
    else:                               # a list, never read as a count
        seed_arg = f" --seeds {','.join(str(s) for s in seeds)}" + ("," if len(seeds) == 1 else "")
    if summary.get("seed_test", "averaged") != "averaged" and len(seeds) > 1:
        seed_arg += f" --seed-test {summary['seed_test']}"
    if list(summary.get("tables", TABLES_RUN)) != list(TABLES_RUN):
        seed_arg += " --tables " + (",".join(t.removeprefix("table") for t in summary["tables"]) or '""')
    figs = list(summary.get("figures", FIGURES))
    if figs != list(FIGURES):
        seed_arg += " --figures " + ",".join(figs) if figs else " --no-figures"
    facts = summary.get("corpus_facts") or {}
    lines = [f"# vsynth report: {summary['corpus']} corpus, {summary['preset']} preset", "",
             f"Regenerate with `vsynth report --corpus {summary['corpus_path']} --preset {summary['preset']}"
             f"{seed_arg}` (models and results are cached). This run took {summary['seconds'] / 60:.1f} min on this "
             f"machine ({summary['jobs']} job{'' if summary['jobs'] == 1 else 's'} at a time); training its "
             f"{summary['n_models']} distinct models took "
             f"{summary['model_train_seconds'] / 60:.1f} min in all (the sum of their training times, whenever they "
             f"were trained).",
             f"Test split: {summary['test_utterances']} utterances; seeds {', '.join(str(s) for s in seeds)}. Metrics on "
             "the first 5 AAM coefficients: Corr (mean Pearson correlation per utterance), NRMSE (x 100, each "
             "coefficient's error over its range across the whole test set: Eq. 10's set under test), GV (global "
             "variance of the prediction, which depends on the AAM's scale: only its ordering carries across "
             "corpora). The paper's numbers are of its own corpus (KB-2k, 8 h, one speaker) and its paper-scale "
             "models."]
    if facts:
        lines += ["", f"The corpus ({summary['corpus']}): the AAM has {facts['aam_dims']} dimensions; the "
                  f"first 5 hold {facts['first5_share']:.1%} of its variance on the training tracks (paper: 80%); on the "
                  f"test split, mean dynamic viseme segment {np.mean(facts['dv_ms']):.0f} ms, mean phone {np.mean(facts['phone_ms']):.0f} ms "
                  f"(paper: 183 / 84)."]
    lines += ["", "## The paper's findings, tested here", "", findings_table(checked)]
    for t in tables:
        lines += [table(t, {n: results[n] for n in TABLES[t]}, paper)[0], ""]
    for f in ("fig4", "fig5"):
        if f.removeprefix("fig") in summary["figures"]:
            lines += [sweep_table(f, results), ""]
    lines += ["## Where the paper is inconsistent or silent, and what we implement", ""] + \
        [f"- {n}" for n in NOTES] + [""]
    lines += ["## Systems", "", "| System | Settings | Trained | Train s (per seed) | Eval s |", "|---|---|---|---|---|"]
    for n in dict.fromkeys(summary["results"]):
        tms = summary["timing"].get(n, {})
        first = next(iter(tms.values()), {})
        how = (f"= {first['same_as']}" if "same_as" in first else "stages" if "stages" in SYSTEMS[n] else
               "cached" if all(t.get("cached") for t in tms.values()) else "this run")
        train_s = " / ".join(f"{t.get('train_seconds', 0):.0f}" for t in tms.values())
        eval_s = sum(t.get("eval_seconds", 0) for t in tms.values())
        lines.append(f"| {n} | {describe(n)} | {how} | {train_s} | {eval_s:.0f} |")
    lines += ["", "## Files", ""] + [f"- [{w}]({w})" for w in written] + ["- [results.json](results.json)", ""]
    return "\n".join(lines)


def render_folder(summary: dict) -> dict[str, str]:
    """Every text file of a report (``{name: text}``: the tables' Markdown and CSV, ``findings.md`` and
    ``README.md``) from its ``results.json`` (``summary``, as read back from the file): the findings decided
    again from the per-utterance values it keeps, the figures named, not drawn.

    Parameters
    ----------
    summary : dict, a report's ``results.json``

    Returns
    -------
    dict ``{file name: text}``
    """
    from . import findings as fnd

    results, tables, paper = summary["results"], list(summary["tables"]), _paper()
    texts = {}
    for t in tables:
        texts[f"{t}.md"], texts[f"{t}.csv"] = table(t, {n: results[n] for n in TABLES[t]}, paper)
    checked = fnd.check(results, summary.get("corpus_facts") or {}, seed_test=summary.get("seed_test", "averaged"))
    texts["findings.md"] = findings_table(checked)
    written = [f"{t}.md" for t in tables] + [FIGURE_FILES[f] for f in FIGURES if f in summary["figures"]] + \
        ["findings.md"]
    texts["README.md"] = readme(summary, results, tables, written, checked, paper)
    return texts
