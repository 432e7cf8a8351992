"""``vsynth report``: train (or reuse) every system of the paper's experiments on a corpus, evaluate them on its
test split, and write the paper's tables and figures with the paper's own numbers beside ours and every
finding of its Sections 6.1-7.1 checked.

Models are cached by configuration and data: ``models/report/CORPUS-KEY/`` of the cache (``cache=``, a
:class:`common.files.Cache`) with ``KEY`` a hash of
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
                       beside each of ours (``reports/experiments/paper.json``)
fig3_features.png      the first AAM coefficient of a test sentence: the reference, System A and System B,
                       with the phoneme boundaries
fig4_input_length.png  NRMSE and GV against the input length K (DNN wide window, encoder-decoder LSTM; PH+DV)
fig5_output_length.png NRMSE and GV against the output length L
fig7_trajectories.png  the first AAM coefficient of a test sentence: the reference, LSTM_PH_DV, LSTM_PH_DV_PRED
fig8_frames.png        rendered faces of the same three at six moments
findings.md            every finding of the paper's Sections 6.1-7.1 (:mod:`reports.experiments.findings`): holds / fails,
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

from .render import FIGURES, METRICS, TABLES_RUN, _finding_json, render_folder
from reports.systems import SWEEP_X, SWEEPS, TABLES, spec

FORMAT = 4
"""Version of a report model's key and folder (see docs/contributing.md, the version constants)."""
EVAL_VERSION = 3
"""Version of the cached test results: 2 since the deep mappers predict in fp32 on the CPU (bf16 before); 3
since NRMSE is normalised by each coefficient's range over the test set (Eq. 10's set under test)."""
FIG_SYSTEMS = {"3": ["FEAT_A", "FEAT_B"], "4": [n for v in SWEEPS["fig4"].values() for n in v],
               "5": [n for v in SWEEPS["fig5"].values() for n in v], "7": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"],
               "8": ["LSTM_PH_DV", "LSTM_PH_DV_PRED"]}


REPORT_FORMAT = "vsynth-report"


def is_report_folder(path) -> bool:
    """Whether ``path`` holds a report of vsynth's (its ``results.json``; reports written before the format
    field are recognised by their keys)."""
    try:
        res = json.loads((Path(path) / "results.json").read_text())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(res, dict) and (res.get("format") == REPORT_FORMAT or {"results", "findings", "corpus"} <= set(res))


def stochastic(name: str) -> bool:
    """Whether system ``name`` has a random element (a ``random_state`` anywhere in its estimator), so that
    each seed trains a model of its own; HMM_PH has none."""
    from reports.systems import estimator

    return any(k.endswith("random_state") for k in estimator(name).get_params(deep=True))


def model_key(name: str, preset: str, corpus, overrides: dict, seed: int = 0) -> str:
    """Hash of what a system's model depends on; ``overrides`` maps estimator class names to parameters."""
    from common.aam.model import FORMAT_VERSION as AAM_FORMAT
    from common.corpus.cache import corpus_key
    from common.units import UNIT_VERSIONS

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

    if threads:
        import torch

        torch.set_num_threads(threads)
    rep = Report(load_corpus(corpus_root, cache), preset, overrides=overrides, progress=False, device=device,
                 log=lambda *a: print(f"[{name} seed {seed}]", *a, flush=True), cache=cache)
    rep.result(name, seed)
    return rep.timing.get((name, seed), {})


class Report:
    """One report run: ``Report(corpus, preset, out).run(tables, figures)``; ``overrides`` maps an estimator
    class name (``DNNRegressor``, ``LSTMRegressor``, ``HSMMRegressor``) to parameters that replace the
    preset's. ``seeds``: every system is trained once per seed; ``n_jobs``, ``backend`` and ``scheduler``:
    where the (system, seed) jobs run (:mod:`reports.experiments.parallel`: worker processes here, or a dask cluster
    whose workers share this cache folder and see the corpus at the same path); ``cache``
    (:class:`common.files.Cache`) is where models, results and fitted steps are kept; ``seed_test``: how the
    findings count the seeds (:mod:`reports.experiments.findings`: ``"averaged"``, the default, or ``"crossed"``)."""

    def __init__(self, corpus, preset: str = "fast", out=None, overrides: dict | None = None, log=print,
                 progress: bool = True, device: str | None = None, seeds=(0,), n_jobs: int = 1,
                 backend: str = "loky", scheduler: str | None = None, cache=None, seed_test: str = "averaged"):
        from common.files import as_cache

        from . import parallel

        self.corpus, self.preset, self.log = corpus, preset, log
        self.overrides = dict(overrides or {})
        self.out = Path(out) if out is not None else Path("reports") / f"{corpus.info.name}-{preset}"
        self.cache = as_cache(cache)
        self.models_dir = self.cache / "models" / "report"
        from joblib import Memory

        # the DV labelling and features of the training split, shared by the systems (and seeds) that use the same
        self.memory = Memory(self.cache / "pipeline-steps", verbose=0)
        self.progress = progress
        self.device = device          # where the deep mappers train; not part of a model's cache key
        self.seeds = _seeds(seeds)
        from .findings import SEED_TESTS

        if seed_test not in SEED_TESTS:
            raise VsynthError(f"seed_test must be one of {', '.join(SEED_TESTS)}, got {seed_test!r}")
        self.seed_test = seed_test
        parallel.check(backend, n_jobs)
        self.n_jobs, self.backend, self.scheduler = n_jobs, backend, scheduler
        self.systems: dict[tuple[str, int], object] = {}
        self.timing: dict[tuple[str, int], dict] = {}
        self._owner: dict[str, str] = {}          # model folder -> the first system of this run that used it

    # --- models ---------------------------------------------------------------------------------------------
    def _folder(self, name: str, seed: int) -> Path:
        key = model_key(name, self.preset, self.corpus, self.overrides, seed)
        return self.models_dir / f"{self.corpus.info.name}-{key}"

    def system(self, name: str, seed: int = 0):
        """The trained system ``name`` of ``seed``: from the cache, or trained now."""
        from common.visemes.labelling import PredictedDVs

        from reports.model_folder import TrainedSystem, train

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
                    train(name, self.corpus, self.preset, folder, log=self.log, device=self.device, cache=self.cache,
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
        return self.models_dir / "results" / f"{self.corpus.info.name}-{name}-{key}-{split}-e{EVAL_VERSION}.json"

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
        r = system.evaluate(self.corpus, split, log=self.log, cache=self.cache)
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
        args = (str(self.corpus.root), self.preset, self.overrides, self.device, str(self.cache))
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
        aam, _ = corpus_aam(self.corpus, self.log, self.cache)
        for split in ("train", "val", "test"):          # projected once here, not by every worker
            if self.corpus.split(split):
                corpus_data(self.corpus, split, aam, self.log, cache=self.cache)
        names = list(dict.fromkeys([n for t in tables for n in TABLES[t]] + [n for f in figures
                                                                              for n in FIG_SYSTEMS[f]]))
        self._run_jobs(names)
        per_seed = {}
        for name in self._iter(names, "systems"):
            per_seed[name] = {seed: self.result(name, seed) for seed in self.seeds}
        results = {name: aggregate(per_seed[name]) for name in names}
        self.out.mkdir(parents=True, exist_ok=True)
        if figures:
            self._figures(figures, results)
        facts = corpus_facts(self.corpus, aam, cache=self.cache)
        checked = fnd.check(results, facts, seed_test=self.seed_test)
        seconds = time.perf_counter() - t0
        timing = {}
        for (name, seed), tm in self.timing.items():
            timing.setdefault(name, {})[str(seed)] = tm
        models = {tm["model"]: tm.get("train_seconds", 0.0) for tm in self.timing.values()
                  if "model" in tm and not tm["model"].startswith("stages ")}
        summary = {"format": REPORT_FORMAT, "model_train_seconds": sum(models.values()), "n_models": len(models),
                   "corpus": self.corpus.info.name, "corpus_path": _corpus_arg(self.corpus, self.cache),
                   "preset": self.preset,
                   "overrides": self.overrides, "seeds": self.seeds, "seed_test": self.seed_test,
                   "tables": list(tables), "figures": figures,
                   "seconds": seconds, "jobs": self.n_jobs, "backend": self.backend,
                   "test_utterances": len(self.corpus.split("test")), "timing": timing, "corpus_facts": facts,
                   "findings": {row["finding"].key: _finding_json(row) for row in checked},
                   "results": {n: {k: v for k, v in results[n].items() if k != "ids"} for n in names}}
        text = json.dumps(summary, indent=1)
        for name, body in render_folder(json.loads(text)).items():     # the text from the file's numbers alone
            atomic_write_text(self.out / name, body)
        atomic_write_text(self.out / "results.json", text)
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
        ref = corpus_tracks(self.corpus, aam, [uid], self.log, self.cache)[uid]
        out = {"ORIG": ref}
        utt = self.corpus.utterance(uid)
        for n in names:
            out[n] = self.system(n, seed).predict_corpus([utt], [ref])[0]
        return out


def aggregate(per_seed: dict) -> dict:
    """One system's results over seeds (``{seed: result of common.metrics.evaluate}``): per-utterance values
    averaged over seeds (``corr``, ``nrmse``, ``gv``: what the findings' paired tests take), ``*_mean`` (the mean
    over seeds), ``*_sd`` (the sd over utterances, the mean of each seed's, as the paper prints it),
    ``*_seed_sd`` (the sd over seeds of the mean; 0 with one seed), ``*_by_seed`` (each seed's mean),
    ``*_per_seed`` (each seed's per-utterance values, ``n_seeds`` lists: what the seed-counting tests take) and
    ``nrmse_pooled``."""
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
        out[f"{k}_per_seed"] = per_utt.tolist()
    if all("nrmse_pooled" in r for r in runs):
        out["nrmse_pooled"] = float(np.mean([r["nrmse_pooled"] for r in runs]))
    return out


def corpus_facts(corpus, aam, dims: int = 5, cache=None) -> dict:
    """What Sections 4.1.2 and 6 state of the paper's corpus, measured on this one: the share of the AAM's
    variance that its first ``dims`` coefficients hold, over the training tracks the AAM was built from (the
    total variance about their mean, which is what the PCA explains; a bootstrap interval over utterances),
    and each test utterance's mean dynamic-viseme segment and mean phone duration (ms)."""
    from common.corpus.cache import corpus_tracks
    from common.visemes.dynamic import DynamicVisemes

    train = corpus.split("train")
    ttracks = corpus_tracks(corpus, aam, train, log=lambda *a: None, cache=cache)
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
    tracks = corpus_tracks(corpus, aam, ids, log=lambda *a: None, cache=cache)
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


def _corpus_arg(corpus, cache=None) -> str:
    """What to give ``--corpus`` to get this corpus again: ``builtin`` for the default virtual speaker."""
    from common.corpus.builtin import default_path

    try:
        if corpus.root.resolve() == default_path(cache=cache).resolve():
            return "builtin"
    except OSError:
        pass
    return str(corpus.root)
