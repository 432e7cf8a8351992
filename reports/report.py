"""``vsynth report``: train (or reuse) every system of the paper's experiments on a corpus, evaluate them on its
test split, and write the paper's tables and figures with the paper's own numbers beside ours and every
finding of its Sections 6.1-7.1 checked.

Models are cached by configuration and data: ``cache_dir()/models/report/CORPUS-KEY/`` with ``KEY`` a hash of
the system's settings (features and estimator, not its name, so FEAT_G, UNIT_DNN_PH and DNN_PH are one
model), the preset, the overrides, the corpus (its path, splits and ``corpus.json``) and the AAM format. A
model folder is complete once written (:func:`reports.model_folder.train`); a run that was killed resumes
(DNN/LSTM training from its checkpoint). Test-set results are cached beside them (keyed by the model and
:data:`EVAL_VERSION`, raised whenever prediction or the metrics change), so a rerun with nothing new only
rewrites the outputs.

Outputs (``--out``, default ``reports/CORPUS-PRESET``), each written through a temporary file:

=====================  ===================================================================================
table7/3/4/5.md, .csv  the paper's Tables 7, 3, 4 and 5 (:data:`reports.systems.TABLES`): Corr / NRMSE / GV
                       on the first 5 AAM coefficients, mean (sd) over test utterances, with the paper's cell
                       beside each of ours (``reports/paper.json``)
fig3_features.png      the first AAM coefficient of a test sentence: the reference, System A and System B,
                       with the phoneme boundaries
fig4_input_length.png  NRMSE and GV against the input length K (DNN wide window, encoder-decoder LSTM; PH+DV)
fig5_output_length.png NRMSE and GV against the output length L
fig7_trajectories.png  the first AAM coefficient of a test sentence: the reference, LSTM_PH_DV, LSTM_PH_DV_PRED
fig8_frames.png        rendered faces of the same three at six moments
findings.md            every finding of the paper's Sections 6.1-7.1 (:mod:`reports.findings`): holds / fails,
                       with the numbers it compares
results.json           every number above, per-utterance values, training and evaluation times
README.md              all of it, with the paper's inconsistencies we met and which reading we implement
=====================  ===================================================================================
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.files import atomic_write_text

from .systems import EXTRA, SWEEP_X, SWEEPS, SYSTEMS, TABLES, describe, spec

FORMAT = 3
FIGURES = ("3", "4", "5", "7", "8")
EVAL_VERSION = 2
"""Version of the cached test results: 2 since the deep mappers predict in fp32 on the CPU (bf16 before)."""
FIG_SYSTEMS = {"3": ["FEAT_A", "FEAT_B"], "4": [n for v in SWEEPS["fig4"].values() for n in v],
               "5": [n for v in SWEEPS["fig5"].values() for n in v], "7": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"],
               "8": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"]}
NOTES = [
    "Table 6 gives DNN as the model of LSTM_PH_DV_PRED; its name, Section 7.2 and Table 8 make it the LSTM "
    "(the LSTM_PH stage, then LSTM_PH_DV on the DVs of its track): we implement the LSTM.",
    "Table 4's many-to-many row (K = 11) prints exactly Table 7's LSTM_PH_DV (K = 17): 0.88 / 6.07 / 1478. We "
    "train K = 11 for Table 4, as its caption says, and K = 17 for Tables 5 and 7.",
    "Table 3's System G (all features, M = 11) is by definition the phoneme DNN of Tables 5 and 7, which the "
    "paper prints as 0.83 / 7.43 / 992 against G's 0.81 / 9.26 / 964: Table 3 was evidently measured in another "
    "setting. Here FEAT_G and DNN_PH are one model.",
    "Table 7's column header says RMSE; its values and Section 6 are NRMSE (x 100).",
    "The standard deviation of DNN_DV's GV is 212.62 in Table 7 and 231 in Table 5 (same system, same mean).",
    "Section 4.1.3 says the fourth position, single, is used 'when there is only one frame in the syllable'; "
    "we read it as 'only one unit' (phoneme, viseme, syllable, word, phrase) in it.",
    "The paper's sentences of Figures 3 ('If dark came they would lose her') and 7-8 ('steve collects rare "
    "and novel coins') are not in our corpora: we draw the first test sentence.",
    "Figures 4 and 5 give no numbers: their rows have no paper column. Figure 5's K is the one chosen in "
    "Section 6.2.2 (11 for the DNN, 17 for the LSTM).",
]


def _paper() -> dict:
    return json.loads((Path(__file__).parent / "paper.json").read_text())


def model_key(name: str, preset: str, corpus, overrides: dict) -> str:
    """Hash of what a system's model depends on; ``overrides`` maps estimator class names to parameters."""
    from common.aam.model import FORMAT_VERSION as AAM_FORMAT
    from common.corpus.cache import corpus_key
    from common.features import UNIT_VERSIONS

    s = spec(name)
    if "stages" in s:
        body = {"stages": [model_key(n, preset, corpus, overrides) for n in s["stages"]]}
        ov = {}
    else:
        body = {"features": s["features"], "model": s["model"]}
        # a unit type's version beyond the first enters the key, so its models are retrained and the others kept
        versions = {u: UNIT_VERSIONS[u] for u in s["features"].get("units", "ph").split("+") if UNIT_VERSIONS[u] > 1}
        if versions:
            body["unit_versions"] = versions
        ov = overrides.get(s["model"][0], {})
    h = hashlib.sha256(json.dumps({"format": FORMAT, "system": body, "preset": preset, "overrides": ov,
                                   "corpus": corpus_key(corpus), "aam": AAM_FORMAT}, sort_keys=True,
                                  default=str).encode())
    return h.hexdigest()[:16]


class Report:
    """One report run: ``Report(corpus, preset, out).run(tables, figures)``; ``overrides`` maps an estimator
    class name (``DNNRegressor``, ``LSTMRegressor``, ``HSMMRegressor``) to parameters that replace the
    preset's."""

    def __init__(self, corpus, preset: str = "fast", out=None, overrides: dict | None = None, log=print,
                 progress: bool = True, device: str | None = None):
        from common.files import cache_dir

        self.corpus, self.preset, self.log = corpus, preset, log
        self.overrides = dict(overrides or {})
        self.out = Path(out) if out is not None else Path("reports") / f"{corpus.info.name}-{preset}"
        self.cache = cache_dir() / "models" / "report"
        self.progress = progress
        self.device = device          # where the deep mappers train; not part of a model's cache key
        self.systems: dict[str, object] = {}
        self.timing: dict[str, dict] = {}
        self._owner: dict[str, str] = {}          # model folder -> the first system of this run that used it

    # --- models ---------------------------------------------------------------------------------------------
    def system(self, name: str):
        """The trained system ``name``: from the cache, or trained now."""
        from common.dvlabels import PredictedDVs

        from .model_folder import TrainedSystem, train

        if name in self.systems:
            return self.systems[name]
        s = spec(name)
        if "stages" in s:     # the paper's Figure 6 from the two stages' cached models
            first, second = (self.system(n) for n in s["stages"])
            sysobj = TrainedSystem({**second.info, "system": name, "stages": list(s["stages"])},
                                   PredictedDVs.from_stages(first.model, second.model), second.aam)
            self.timing[name] = {"train_seconds": 0.0, "cached": True, "model": "stages " + " + ".join(s["stages"])}
        else:
            key = model_key(name, self.preset, self.corpus, self.overrides)
            folder = self.cache / f"{self.corpus.info.name}-{key}"
            sysobj, cached = None, False
            if (folder / "system.json").is_file():
                try:
                    sysobj, cached = TrainedSystem.load(folder), True
                except ModelFileError as exc:
                    self.log(f"cached model {folder} is unusable ({exc}); training it again")
                    shutil.rmtree(folder)
            if sysobj is None:
                train(name, self.corpus, self.preset, folder, log=self.log, device=self.device,
                      **self.overrides.get(s["model"][0], {}))
                sysobj = TrainedSystem.load(folder)
            self.timing[name] = {"train_seconds": float(sysobj.info.get("train_seconds", 0.0)), "cached": cached,
                                 "model": folder.name}
            owner = self._owner.setdefault(folder.name, name)
            if owner != name:
                self.timing[name]["same_as"] = owner
        self.systems[name] = sysobj
        return sysobj

    def result(self, name: str, split: str = "test") -> dict:
        """Corr / NRMSE / GV of ``name`` on ``split``, cached beside the models."""
        system = self.system(name)          # loads (or trains) the model, and notes where it came from
        key = model_key(name, self.preset, self.corpus, self.overrides)
        path = self.cache / "results" / f"{self.corpus.info.name}-{name}-{key}-{split}-e{EVAL_VERSION}.json"
        if path.is_file():
            try:
                res = json.loads(path.read_text())
                self.timing.setdefault(name, {})["eval_seconds"] = res["eval_seconds"]
                return res
            except (ValueError, KeyError):
                path.unlink()
        t0 = time.perf_counter()
        r = system.evaluate(self.corpus, split, log=self.log)
        res = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
        res["eval_seconds"] = time.perf_counter() - t0
        self.timing.setdefault(name, {})["eval_seconds"] = res["eval_seconds"]
        atomic_write_text(path, json.dumps(res))
        return res

    # --- the run --------------------------------------------------------------------------------------------
    def run(self, tables=("table7", "table3", "table4", "table5"), figures=FIGURES) -> Path:
        from common.corpus.cache import corpus_aam

        from . import findings as fnd

        t0 = time.perf_counter()
        figures = [str(f).removeprefix("fig") for f in figures]
        for t in tables:
            if t not in TABLES:
                raise VsynthError(f"unknown table {t!r}; available: {', '.join(TABLES)}")
        for f in figures:
            if f not in FIGURES:
                raise VsynthError(f"unknown figure {f!r}; available: {', '.join(FIGURES)}")
        corpus_aam(self.corpus, self.log)
        names = list(dict.fromkeys([n for t in tables for n in TABLES[t]] + [n for f in figures
                                                                              for n in FIG_SYSTEMS[f]]))
        results = {name: self.result(name) for name in self._iter(names, "systems")}
        self.out.mkdir(parents=True, exist_ok=True)
        paper = _paper()
        for t in tables:
            md, csv = table(t, {n: results[n] for n in TABLES[t]}, paper)
            atomic_write_text(self.out / f"{t}.md", md)
            atomic_write_text(self.out / f"{t}.csv", csv)
        written = [f"{t}.md" for t in tables]
        if figures:
            written += self._figures(figures, results)
        checked = fnd.check(results)
        atomic_write_text(self.out / "findings.md", findings_table(checked))
        written.append("findings.md")
        seconds = time.perf_counter() - t0
        models = {t["model"]: t.get("train_seconds", 0.0) for t in self.timing.values()
                  if "model" in t and not t["model"].startswith("stages ")}
        summary = {"model_train_seconds": sum(models.values()), "n_models": len(models),
                   "corpus": self.corpus.info.name, "corpus_path": _corpus_arg(self.corpus), "preset": self.preset,
                   "overrides": self.overrides, "tables": list(tables), "figures": figures, "seconds": seconds,
                   "test_utterances": len(self.corpus.split("test")), "timing": self.timing,
                   "findings": {f.key: {"claim": f.claim, "where": f.where, "holds": h, "numbers": n}
                                for f, h, n in checked},
                   "results": {n: {k: results[n][k] for k in results[n] if k != "ids"} for n in names}}
        atomic_write_text(self.out / "results.json", json.dumps(summary, indent=1))
        atomic_write_text(self.out / "README.md", readme(summary, results, tables, written, checked, paper))
        self.log(f"report written to {self.out} in {seconds / 60:.1f} min")
        return self.out

    def _iter(self, items, what):
        if not self.progress:
            return items
        from tqdm import tqdm

        return tqdm(items, desc=what, unit="system", leave=False, disable=None)

    # --- figures ----------------------------------------------------------------------------------------------
    def _figures(self, figures, results) -> list[str]:
        import matplotlib

        from . import figures as figs

        matplotlib.use("Agg")
        written = []
        uid = self.corpus.split("test")[0]
        utt = self.corpus.utterance(uid)
        if "3" in figures:
            tracks = self._tracks(uid, FIG_SYSTEMS["3"])
            figs.trajectories(tracks, utt, self.out / "fig3_features.png",
                              f"Figure 3: test sentence {uid} ({utt.text!r}), with and without phonetic context",
                              labels={"ORIG": "reference", "FEAT_A": "System A (M = 1)",
                                      "FEAT_B": "System B (M = 11)"}, boundaries=True)
            written.append("fig3_features.png")
        for f, fname, xlabel in (("4", "fig4_input_length.png", "input length K"),
                                 ("5", "fig5_output_length.png", "output length L")):
            if f in figures:
                values = {model: [results[n] for n in names] for model, names in SWEEPS[f"fig{f}"].items()}
                figs.sweep(values, SWEEP_X[f"fig{f}"], xlabel, self.out / fname,
                           f"Figure {f}: NRMSE and GV against the {xlabel} (phonemes + DVs; "
                           f"{'L = 3' if f == '4' else 'K = 11 (DNN), 17 (LSTM)'})")
                written.append(fname)
        if "7" in figures or "8" in figures:
            tracks = self._tracks(uid, FIG_SYSTEMS["7"])
            labels = {"ORIG": "reference", "LSTM_PH_DV": "reference DVs (LSTM_PH_DV)",
                      "LSTM_PH_DV_PRED": "predicted DVs (LSTM_PH_DV_PRED)"}
            if "7" in figures:
                figs.trajectories(tracks, utt, self.out / "fig7_trajectories.png",
                                  f"Figure 7: test sentence {uid} ({utt.text!r})", labels=labels)
                written.append("fig7_trajectories.png")
            if "8" in figures:
                order = {k: tracks[k] for k in ("LSTM_PH_DV_PRED", "ORIG", "LSTM_PH_DV")}
                figs.frame_strip(self.system("LSTM_PH_DV").aam, order, self.corpus.info.fps,
                                 self.out / "fig8_frames.png", labels=labels)
                written.append("fig8_frames.png")
        return written

    def _tracks(self, uid, names) -> dict[str, np.ndarray]:
        from common.corpus.cache import corpus_tracks

        aam = self.system(names[0]).aam
        ref = corpus_tracks(self.corpus, aam, [uid], self.log)[uid]
        out = {"ORIG": ref}
        utt = self.corpus.utterance(uid)
        for n in names:
            out[n] = self.system(n).predict_corpus([utt], [ref])[0]
        return out


# --- tables ----------------------------------------------------------------------------------------------------

def _cell(res, k, digits):
    return f"{res[f'{k}_mean']:.{digits}f} ({res[f'{k}_sd']:.{digits}f})"


def _paper_cell(row, k, digits):
    m, sd = row[k]
    return f"{m:.{digits}f} ({sd:.{digits}f})"


def table(name: str, results: dict, paper: dict | None = None) -> tuple[str, str]:
    """Markdown and CSV of one table: ours and the paper's cell beside each, mean (sd) as the paper prints."""
    paper = paper or _paper()
    spec_ = paper[name]
    lines = [f"**{spec_['title']}** (ours, then the paper's)", "",
             "| System | paper's row | Corr | paper | NRMSE | paper | GV | paper |", "|---" * 8 + "|"]
    csv = ["system,paper_row,corr_mean,corr_sd,nrmse_mean,nrmse_sd,gv_mean,gv_sd,paper_corr,paper_corr_sd,"
           "paper_nrmse,paper_nrmse_sd,paper_gv,paper_gv_sd"]
    for n, r in results.items():
        p = spec_["rows"].get(n)
        row = p["row"] if p else ("ours, not in the paper" if n in EXTRA else "-")
        pc = [_paper_cell(p, k, d) if p else "-" for k, d in (("corr", 2), ("nrmse", 2), ("gv", 0))]
        lines.append(f"| {n} | {row} | {_cell(r, 'corr', 3)} | {pc[0]} | {_cell(r, 'nrmse', 2)} | {pc[1]} | "
                     f"{r['gv_mean']:.0f} ({r['gv_sd']:.0f}) | {pc[2]} |")
        pv = [f"{v:g}" for k in ("corr", "nrmse", "gv") for v in p[k]] if p else [""] * 6
        csv.append(",".join([n, f'"{row}"'] + [f"{r[k]:.6g}" for k in ("corr_mean", "corr_sd", "nrmse_mean",
                                                                          "nrmse_sd", "gv_mean", "gv_sd")] + pv))
    return "\n".join(lines) + "\n", "\n".join(csv) + "\n"


def sweep_table(name: str, results: dict) -> str:
    """The numbers of Figure 4 or 5: NRMSE and GV per model at each K (or L)."""
    x = "K" if name == "fig4" else "L"
    title = "Figure 4: against the input length K (L = 3)" if name == "fig4" else \
        "Figure 5: against the output length L (K = 11 for the DNN, 17 for the LSTM)"
    lines = [f"**{title}**", "", "| model | " + " | ".join(f"{x} = {v}" for v in SWEEP_X[name]) + " |",
             "|---|" + "---|" * len(SWEEP_X[name])]
    for model, names in SWEEPS[name].items():
        for key, lab, d in (("nrmse", "NRMSE", 2), ("gv", "GV", 0)):
            cells = " | ".join(f"{results[n][f'{key}_mean']:.{d}f}" for n in names)
            lines.append(f"| {model} {lab} | {cells} |")
    return "\n".join(lines) + "\n"


def findings_table(checked) -> str:
    lines = ["| | Where | The paper's finding | Here | Holds |", "|---|---|---|---|---|"]
    for f, holds, numbers in checked:
        lines.append(f"| {f.key} | {f.where} | {f.claim} | {numbers} | "
                     f"{'not run' if holds is None else 'holds' if holds else '**fails**'} |")
    n_run = sum(h is not None for _, h, _ in checked)
    n_hold = sum(bool(h) for _, h, _ in checked)
    return f"{n_hold} of the {n_run} findings checked hold ({len(checked) - n_run} not run).\n\n" + \
        "\n".join(lines) + "\n"


def readme(summary: dict, results: dict, tables, written, checked, paper) -> str:
    lines = [f"# vsynth report: {summary['corpus']} corpus, {summary['preset']} preset", "",
             f"Regenerate with `vsynth report --corpus {summary['corpus_path']} --preset {summary['preset']}` "
             f"(models and results are cached). This run took {summary['seconds'] / 60:.1f} min on this machine; "
             f"training its {summary['n_models']} distinct models took {summary['model_train_seconds'] / 60:.1f} "
             f"min in all (the sum of their training times, whenever they were trained).",
             f"Test split: {summary['test_utterances']} utterances. Metrics on the first 5 AAM coefficients: Corr "
             "(mean Pearson correlation), NRMSE (x 100, by each coefficient's range), GV (global variance of the "
             "prediction, which depends on the AAM's scale: only its ordering carries across corpora). The paper's "
             "numbers are of its own corpus (KB-2k, 8 h, one speaker) and its paper-scale models.", "",
             "## The paper's findings, checked here", "", findings_table(checked)]
    for t in tables:
        lines += [table(t, {n: results[n] for n in TABLES[t]}, paper)[0], ""]
    for f in ("fig4", "fig5"):
        if f.removeprefix("fig") in summary["figures"]:
            lines += [sweep_table(f, results), ""]
    lines += ["## Where the paper is inconsistent, and what we implement", ""] + [f"- {n}" for n in NOTES] + [""]
    lines += ["## Systems", "", "| System | Settings | Trained | Train s | Eval s |", "|---|---|---|---|---|"]
    for n in dict.fromkeys(summary["results"]):
        tm = summary["timing"].get(n, {})
        how = (f"= {tm['same_as']}" if "same_as" in tm else "stages" if "stages" in SYSTEMS[n] else
               "cached" if tm.get("cached") else "this run")
        lines.append(f"| {n} | {describe(n)} | {how} | {tm.get('train_seconds', 0):.0f} | "
                     f"{tm.get('eval_seconds', 0):.0f} |")
    lines += ["", "## Files", ""] + [f"- [{w}]({w})" for w in written] + ["- [results.json](results.json)", ""]
    return "\n".join(lines)


def _corpus_arg(corpus) -> str:
    """What to give ``--corpus`` to get this corpus again: ``builtin`` for the default virtual speaker."""
    from common.corpus.builtin import default_path

    try:
        if corpus.root.resolve() == default_path().resolve():
            return "builtin"
    except OSError:
        pass
    return str(corpus.root)
