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
import os
import shutil
import time
from pathlib import Path

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.files import atomic_write_text

from .systems import EXTRA, SWEEP_X, SWEEPS, SYSTEMS, TABLES, describe, spec

FORMAT = 4
FIGURES = ("3", "4", "5", "7", "8")
TABLES_RUN = ("table7", "table3", "table4", "table5")
"""The tables a report makes by default, in order."""
EVAL_VERSION = 3
"""Version of the cached test results: 2 since the deep mappers predict in fp32 on the CPU (bf16 before); 3
since NRMSE is normalised by each coefficient's range over the test set (Eq. 10's set under test)."""
FIG_SYSTEMS = {"3": ["FEAT_A", "FEAT_B"], "4": [n for v in SWEEPS["fig4"].values() for n in v],
               "5": [n for v in SWEEPS["fig5"].values() for n in v], "7": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"],
               "8": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"]}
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


REPORT_FORMAT = "vsynth-report"


def is_report_folder(path) -> bool:
    """Whether ``path`` holds a report of vsynth's (its ``results.json``; reports written before the format
    field are recognised by their keys)."""
    try:
        res = json.loads((Path(path) / "results.json").read_text())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(res, dict) and (res.get("format") == REPORT_FORMAT or {"results", "findings", "corpus"} <= set(res))


def _paper() -> dict:
    return json.loads((Path(__file__).parent / "paper.json").read_text())


def stochastic(name: str) -> bool:
    """Whether system ``name`` has a random element (a ``random_state`` anywhere in its estimator), so that
    each seed trains a model of its own; HMM_PH has none."""
    from .systems import estimator

    return any(k.endswith("random_state") for k in estimator(name).get_params(deep=True))


def model_key(name: str, preset: str, corpus, overrides: dict, seed: int = 0) -> str:
    """Hash of what a system's model depends on; ``overrides`` maps estimator class names to parameters."""
    from common.aam.model import FORMAT_VERSION as AAM_FORMAT
    from common.corpus.cache import corpus_key
    from common.features import UNIT_VERSIONS

    s = spec(name)
    if "stages" in s:
        body = {"stages": [model_key(n, preset, corpus, overrides, seed) for n in s["stages"]]}
        ov = {}
    else:
        body = {"features": s["features"], "model": s["model"]}
        # a unit type's version beyond the first enters the key, so its models are retrained and the others kept
        versions = {u: UNIT_VERSIONS[u] for u in s["features"].get("units", "ph").split("+") if UNIT_VERSIONS[u] > 1}
        if versions:
            body["unit_versions"] = versions
        if stochastic(name):
            body["seed"] = int(seed)
        ov = overrides.get(s["model"][0], {})
    h = hashlib.sha256(json.dumps({"format": FORMAT, "system": body, "preset": preset, "overrides": ov,
                                   "corpus": corpus_key(corpus), "aam": AAM_FORMAT}, sort_keys=True,
                                  default=str).encode())
    return h.hexdigest()[:16]


def _seeds(seeds) -> list[int]:
    try:
        out = [int(s) for s in seeds]
    except (TypeError, ValueError):
        raise VsynthError(f"seeds must be non-negative integers, got {seeds!r}") from None
    if not out or any(s < 0 for s in out) or len(set(out)) != len(out):
        raise VsynthError(f"seeds must be distinct non-negative integers, at least one, got {seeds!r}")
    return out


def _job(corpus_root: str, preset: str, overrides: dict, device, cache: str, name: str, seed: int,
         threads: int) -> dict:
    """One (system, seed) of a report in a worker: train it if it is not cached and evaluate it on the test
    split, both written to the shared cache; returns its timing."""
    from common.corpus import load_corpus

    os.environ["VSYNTH_CACHE"] = cache
    if threads:
        import torch

        torch.set_num_threads(threads)
    rep = Report(load_corpus(corpus_root), preset, overrides=overrides, progress=False, device=device,
                 log=lambda *a: print(f"[{name} seed {seed}]", *a, flush=True))
    rep.result(name, seed)
    return rep.timing.get((name, seed), {})


class Report:
    """One report run: ``Report(corpus, preset, out).run(tables, figures)``; ``overrides`` maps an estimator
    class name (``DNNRegressor``, ``LSTMRegressor``, ``HSMMRegressor``) to parameters that replace the
    preset's. ``seeds``: every system is trained once per seed; ``n_jobs``, ``backend`` and ``scheduler``:
    where the (system, seed) jobs run (:mod:`reports.parallel`: worker processes here, or a dask cluster
    whose workers share this cache folder and see the corpus at the same path)."""

    def __init__(self, corpus, preset: str = "fast", out=None, overrides: dict | None = None, log=print,
                 progress: bool = True, device: str | None = None, seeds=(0,), n_jobs: int = 1,
                 backend: str = "loky", scheduler: str | None = None):
        from common.files import cache_dir

        from . import parallel

        self.corpus, self.preset, self.log = corpus, preset, log
        self.overrides = dict(overrides or {})
        self.out = Path(out) if out is not None else Path("reports") / f"{corpus.info.name}-{preset}"
        self.cache_root = cache_dir()
        self.cache = self.cache_root / "models" / "report"
        from joblib import Memory

        # the DV labelling and features of the training split, shared by the systems (and seeds) that use the same
        self.memory = Memory(self.cache_root / "pipeline-steps", verbose=0)
        self.progress = progress
        self.device = device          # where the deep mappers train; not part of a model's cache key
        self.seeds = _seeds(seeds)
        parallel.check(backend, n_jobs)
        self.n_jobs, self.backend, self.scheduler = n_jobs, backend, scheduler
        self.systems: dict[tuple[str, int], object] = {}
        self.timing: dict[tuple[str, int], dict] = {}
        self._owner: dict[str, str] = {}          # model folder -> the first system of this run that used it

    # --- models ---------------------------------------------------------------------------------------------
    def _folder(self, name: str, seed: int) -> Path:
        return self.cache / f"{self.corpus.info.name}-{model_key(name, self.preset, self.corpus, self.overrides, seed)}"

    def system(self, name: str, seed: int = 0):
        """The trained system ``name`` of ``seed``: from the cache, or trained now."""
        from common.dvlabels import PredictedDVs

        from .model_folder import TrainedSystem, train

        if (name, seed) in self.systems:
            return self.systems[name, seed]
        s = spec(name)
        if "stages" in s:     # the paper's Figure 6 from the two stages' cached models
            first, second = (self.system(n, seed) for n in s["stages"])
            sysobj = TrainedSystem({**second.info, "system": name, "stages": list(s["stages"])},
                                   PredictedDVs.from_stages(first.model, second.model), second.aam)
            self.timing[name, seed] = {"train_seconds": 0.0, "cached": True,
                                       "model": "stages " + " + ".join(s["stages"])}
        else:
            folder = self._folder(name, seed)
            sysobj, cached = None, False
            if (folder / "system.json").is_file():
                try:
                    sysobj, cached = TrainedSystem.load(folder), True
                except ModelFileError as exc:
                    self.log(f"cached model {folder} is unusable ({exc}); training it again")
                    shutil.rmtree(folder)
            if sysobj is None:
                import warnings

                with warnings.catch_warnings():
                    # joblib notes when hashing the shared steps' inputs takes over half a second: expected here
                    warnings.filterwarnings("ignore", message="Persisting input arguments took", category=UserWarning)
                    train(name, self.corpus, self.preset, folder, log=self.log, device=self.device,
                          seed=seed if stochastic(name) else None, memory=self.memory, resume=True,
                          **self.overrides.get(s["model"][0], {}))
                sysobj = TrainedSystem.load(folder)
            self.timing[name, seed] = {"train_seconds": float(sysobj.info.get("train_seconds", 0.0)),
                                       "cached": cached, "model": folder.name}
            owner = self._owner.setdefault(folder.name, name)
            if owner != name:
                self.timing[name, seed]["same_as"] = owner
        self.systems[name, seed] = sysobj
        return sysobj

    def _result_path(self, name: str, seed: int, split: str) -> Path:
        key = model_key(name, self.preset, self.corpus, self.overrides, seed)
        return self.cache / "results" / f"{self.corpus.info.name}-{name}-{key}-{split}-e{EVAL_VERSION}.json"

    def result(self, name: str, seed: int = 0, split: str = "test") -> dict:
        """Corr / NRMSE / GV of ``name`` (trained with ``seed``) on ``split``, cached beside the models."""
        system = self.system(name, seed)          # loads (or trains) the model, and notes where it came from
        path = self._result_path(name, seed, split)
        if path.is_file():
            try:
                res = json.loads(path.read_text())
                self.timing.setdefault((name, seed), {})["eval_seconds"] = res["eval_seconds"]
                return res
            except (ValueError, KeyError):
                path.unlink()
        t0 = time.perf_counter()
        r = system.evaluate(self.corpus, split, log=self.log)
        res = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
        res["eval_seconds"] = time.perf_counter() - t0
        self.timing.setdefault((name, seed), {})["eval_seconds"] = res["eval_seconds"]
        atomic_write_text(path, json.dumps(res))
        return res

    # --- jobs -----------------------------------------------------------------------------------------------
    def _missing(self, names) -> tuple[list, list]:
        """(system, seed) jobs whose test results are not cached: single-stage systems (one per distinct
        model), then the _PRED systems (which need their stages)."""
        single, staged, keys = [], [], set()
        for name in names:
            for seed in self.seeds:
                if self._result_path(name, seed, "test").is_file():
                    continue
                if "stages" in spec(name):
                    staged.append((name, seed))
                    continue
                k = self._folder(name, seed)
                if k not in keys:
                    keys.add(k)
                    single.append((name, seed))
        # the longest first, so that the workers finish together: HMMs, then LSTMs, then DNNs
        order = {"HSMMRegressor": 0, "LSTMRegressor": 1, "DNNRegressor": 2}
        single.sort(key=lambda j: order.get(spec(j[0])["model"][0], 3))
        return single, staged

    def _run_jobs(self, names) -> None:
        """Train and evaluate what is missing, in parallel when ``n_jobs`` is not 1 (:func:`_job`)."""
        single, staged = self._missing(names)
        if self.n_jobs == 1 or not (single or staged):
            return          # done in order by result()
        from joblib import Parallel, delayed

        from . import parallel

        workers = os.cpu_count() if self.n_jobs == -1 else self.n_jobs
        threads = max(1, (os.cpu_count() or 1) // max(workers, 1)) if self.backend != "dask" else 1
        args = (str(self.corpus.root), self.preset, self.overrides, self.device, str(self.cache_root))
        self.log(f"{len(single)} models to train and {len(staged)} staged systems to evaluate, {workers} jobs at a "
                 f"time ({self.backend})")
        with parallel.backend(self.backend, self.n_jobs, self.scheduler):
            for batch in (single, staged):
                if batch:
                    Parallel()(delayed(_job)(*args, name, seed, threads) for name, seed in batch)

    # --- the run --------------------------------------------------------------------------------------------
    def run(self, tables=TABLES_RUN, figures=FIGURES) -> Path:
        from common.corpus.cache import corpus_aam, corpus_data

        from . import findings as fnd

        t0 = time.perf_counter()
        figures = [str(f).removeprefix("fig") for f in figures]
        for t in tables:
            if t not in TABLES:
                raise VsynthError(f"unknown table {t!r}; available: {', '.join(TABLES)}")
        for f in figures:
            if f not in FIGURES:
                raise VsynthError(f"unknown figure {f!r}; available: {', '.join(FIGURES)}")
        from common.files import claim_output_dir

        claim_output_dir(self.out, is_report_folder, "a report")      # before any training
        aam, _ = corpus_aam(self.corpus, self.log)
        for split in ("train", "val", "test"):          # projected once here, not by every worker
            if self.corpus.split(split):
                corpus_data(self.corpus, split, aam, self.log)
        names = list(dict.fromkeys([n for t in tables for n in TABLES[t]] + [n for f in figures
                                                                              for n in FIG_SYSTEMS[f]]))
        self._run_jobs(names)
        per_seed = {}
        for name in self._iter(names, "systems"):
            per_seed[name] = {seed: self.result(name, seed) for seed in self.seeds}
        results = {name: aggregate(per_seed[name]) for name in names}
        self.out.mkdir(parents=True, exist_ok=True)
        paper = _paper()
        for t in tables:
            md, csv = table(t, {n: results[n] for n in TABLES[t]}, paper)
            atomic_write_text(self.out / f"{t}.md", md)
            atomic_write_text(self.out / f"{t}.csv", csv)
        written = [f"{t}.md" for t in tables]
        if figures:
            written += self._figures(figures, results)
        facts = corpus_facts(self.corpus, aam)
        checked = fnd.check(results, facts)
        atomic_write_text(self.out / "findings.md", findings_table(checked))
        written.append("findings.md")
        seconds = time.perf_counter() - t0
        timing = {}
        for (name, seed), tm in self.timing.items():
            timing.setdefault(name, {})[str(seed)] = tm
        models = {tm["model"]: tm.get("train_seconds", 0.0) for tm in self.timing.values()
                  if "model" in tm and not tm["model"].startswith("stages ")}
        summary = {"format": REPORT_FORMAT, "model_train_seconds": sum(models.values()), "n_models": len(models),
                   "corpus": self.corpus.info.name, "corpus_path": _corpus_arg(self.corpus), "preset": self.preset,
                   "overrides": self.overrides, "seeds": self.seeds, "tables": list(tables), "figures": figures,
                   "seconds": seconds, "jobs": self.n_jobs, "backend": self.backend,
                   "test_utterances": len(self.corpus.split("test")), "timing": timing, "corpus_facts": facts,
                   "findings": {row["finding"].key: _finding_json(row) for row in checked},
                   "results": {n: {k: v for k, v in results[n].items() if k != "ids"} for n in names}}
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
        seeds = f"{len(self.seeds)} seeds: mean, bars ±1 sd over seeds" if len(self.seeds) > 1 else "one seed"
        for f, fname, xlabel in (("4", "fig4_input_length.png", "input length K"),
                                 ("5", "fig5_output_length.png", "output length L")):
            if f in figures:
                values = {model: [results[n] for n in names] for model, names in SWEEPS[f"fig{f}"].items()}
                figs.sweep(values, SWEEP_X[f"fig{f}"], xlabel, self.out / fname,
                           f"Figure {f}: NRMSE and GV against the {xlabel} (phonemes + DVs; "
                           f"{'L = 3' if f == '4' else 'K = 11 (DNN), 17 (LSTM)'}; {seeds})")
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
                figs.frame_strip(self.system("LSTM_PH_DV", self.seeds[0]).aam, order, self.corpus.info.fps,
                                 self.out / "fig8_frames.png", labels=labels)
                written.append("fig8_frames.png")
        return written

    def _tracks(self, uid, names) -> dict[str, np.ndarray]:
        """Tracks of test utterance ``uid``: the reference and each system's (of the first seed)."""
        from common.corpus.cache import corpus_tracks

        seed = self.seeds[0]
        aam = self.system(names[0], seed).aam
        ref = corpus_tracks(self.corpus, aam, [uid], self.log)[uid]
        out = {"ORIG": ref}
        utt = self.corpus.utterance(uid)
        for n in names:
            out[n] = self.system(n, seed).predict_corpus([utt], [ref])[0]
        return out


def aggregate(per_seed: dict) -> dict:
    """One system's results over seeds (``{seed: result of common.metrics.evaluate}``): per-utterance values
    averaged over seeds (``corr``, ``nrmse``, ``gv``: what the findings' paired tests take), ``*_mean`` (the mean
    over seeds), ``*_sd`` (the sd over utterances, the mean of each seed's, as the paper prints it),
    ``*_seed_sd`` (the sd over seeds of the mean; 0 with one seed) and ``nrmse_pooled``."""
    runs = [per_seed[s] for s in sorted(per_seed)]
    ids = runs[0]["ids"]
    if any(r["ids"] != ids for r in runs):
        raise VsynthError("the seeds of a system were evaluated on different utterances; clear the results cache")
    out = {"ids": ids, "seeds": sorted(per_seed), "n_seeds": len(runs)}
    for k in METRICS:
        per_utt = np.array([r[k] for r in runs], dtype=np.float64)         # (n_seeds, n_utterances)
        means = per_utt.mean(1)
        out[k] = per_utt.mean(0).tolist()
        out[f"{k}_mean"] = float(means.mean())
        out[f"{k}_sd"] = float(np.mean([r[f"{k}_sd"] for r in runs]))
        out[f"{k}_seed_sd"] = float(means.std(ddof=1)) if len(runs) > 1 else 0.0
        out[f"{k}_by_seed"] = [float(m) for m in means]
    if all("nrmse_pooled" in r for r in runs):
        out["nrmse_pooled"] = float(np.mean([r["nrmse_pooled"] for r in runs]))
    return out


def corpus_facts(corpus, aam, dims: int = 5) -> dict:
    """What Sections 4.1.2 and 6 state of the paper's corpus, measured on this one: the share of the AAM's
    variance that its first ``dims`` coefficients hold, over the training tracks the AAM was built from (the
    total variance about their mean, which is what the PCA explains; a bootstrap interval over utterances),
    and each test utterance's mean dynamic-viseme segment and mean phone duration (ms)."""
    from common.corpus.cache import corpus_tracks
    from common.visemes import DynamicVisemes

    train = corpus.split("train")
    ttracks = corpus_tracks(corpus, aam, train, log=lambda *a: None)
    centre = np.concatenate([ttracks[u] for u in train]).astype(np.float64).mean(0)
    var_first = np.array([((np.asarray(ttracks[u], np.float64)[:, :dims] - centre[:dims]) ** 2).sum() for u in train])
    var_all = np.array([((np.asarray(ttracks[u], np.float64) - centre) ** 2).sum() for u in train])
    kept = float(aam.explained_.get("combined", 1.0))     # the tracks hold the kept components only
    share = float(var_first.sum() / var_all.sum()) * kept
    rng = np.random.default_rng(0)
    boots = []
    for _ in range(2000):
        i = rng.integers(0, len(train), len(train))
        boots.append(var_first[i].sum() / var_all[i].sum() * kept)
    lo, hi = np.quantile(boots, [0.025, 0.975])
    ids = corpus.split("test")
    tracks = corpus_tracks(corpus, aam, ids, log=lambda *a: None)
    seg = DynamicVisemes()
    dv_ms, phone_ms = [], []
    for u in ids:
        t = np.asarray(tracks[u], dtype=np.float64)
        utt = corpus.utterance(u)
        dv_ms.append(float(np.mean(np.diff(seg.segment(t)))) / utt.fps * 1000)
        phone_ms.append(float(np.mean([p.n_frames for p in utt.phones if p.label not in ("sil", "sp")]))
                        / utt.fps * 1000)
    return {"first5_share": share, "first5_ci": [float(lo), float(hi)], "dv_ms": dv_ms, "phone_ms": phone_ms,
            "aam_dims": int(aam.n_components_), "aam_first5_train": aam.explained_.get("combined_first5")}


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
    lines = [f"Of {len(checked)} findings: {counts['holds']} hold, {counts['contradicted']} are contradicted, "
             f"{counts['inconclusive']} are inconclusive, {counts['not run']} not run. Each is decided by paired "
             f"tests over the test utterances (per-utterance values averaged over seeds; Wilcoxon signed-rank, TOST "
             f"for 'similar', per-utterance Spearman for trends; reports/findings.py), Holm-Bonferroni over all "
             f"{n_comp} tests at alpha = {alpha}. Effect: the mean paired difference (first minus second), or the "
             f"mean Spearman rho of a trend; CI: 95% paired bootstrap.", "",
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


def _corpus_arg(corpus) -> str:
    """What to give ``--corpus`` to get this corpus again: ``builtin`` for the default virtual speaker."""
    from common.corpus.builtin import default_path

    try:
        if corpus.root.resolve() == default_path().resolve():
            return "builtin"
    except OSError:
        pass
    return str(corpus.root)
