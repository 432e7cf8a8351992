"""The comparison suite: registry, report (tables, figures, README, caching), grid search by utterance."""

import json

import numpy as np
import pytest
from conftest import ROOT

from common.errors import VsynthError
from reports.cli import main
from reports.experiments.render import table
from reports.experiments.report import Report, model_key
from reports.systems import SWEEP_K, SWEEP_L, SYSTEMS, TABLES, estimator, is_pred, uses_dvs

TINY = {"DNNRegressor": dict(hidden=16, n_layers=1, max_epochs=2, batch_size=128),
        "LSTMRegressor": dict(hidden=8, n_layers=1, context=16, max_epochs=1, batch_size=128),
        "HSMMRegressor": dict(n_mono_iter=1, n_tied_iter=1)}


def test_registry_estimators():
    for name in SYSTEMS:
        est = estimator(name)
        assert est.get_params()         # a real, configurable sklearn estimator
        if is_pred(name):
            first, second = SYSTEMS[name]["stages"]
            assert not uses_dvs(SYSTEMS[first]) and uses_dvs(SYSTEMS[second])
    pred = estimator("LSTM_PH_DV_PRED")
    assert pred.get_params()["first__features__units"] == "ph"
    assert [n for n, _ in pred.second.steps] == ["dvs", "features", "model"]
    assert [n for n, _ in estimator("HMM_DV").steps] == ["dvs", "features", "model"]
    with pytest.raises(VsynthError, match="unknown system 'DNN_XX'"):
        estimator("DNN_XX")


def test_the_presets_are_pinned_to_the_report_model_format():
    """A report model's key holds its preset's name, not the preset's values (reports.experiments.report.model_key), so
    changing a value in dnn.presets.PRESETS or reports.systems.HSMM_PRESETS without raising reports.experiments.report.FORMAT
    would reuse cached models trained with the old one. Raise FORMAT and update this pin together
    (docs/contributing.md, the version constants)."""
    from dnn.presets import PRESETS
    from reports.experiments.report import FORMAT
    from reports.systems import HSMM_PRESETS

    lstm_fast = dict(hidden=32, n_layers=2, dropout=0.1, optimizer="adam", learning_rate=2e-3, momentum=0.9,
                     batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2)
    lstm_paper = dict(hidden=256, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=3e-5, momentum=0.9,
                      batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto", subsample=1)
    assert (FORMAT, PRESETS, HSMM_PRESETS) == (4, {
        "dnn": {"paper": dict(hidden=3000, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=0.3, momentum=0.9,
                              batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto",
                              subsample=1),
                "fast": dict(hidden=375, n_layers=2, dropout=0.2, optimizer="adam", learning_rate=1e-3, momentum=0.9,
                             batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2)},
        "many_to_one": {"paper": lstm_paper, "fast": lstm_fast},
        "encoder_decoder": {"paper": {**lstm_paper, "context": 768}, "fast": {**lstm_fast, "context": 96}},
    }, {"fast": {"n_mono_iter": 3, "n_tied_iter": 2}, "paper": {"n_mono_iter": 5, "n_tied_iter": 4}})


def test_model_keys_follow_settings_not_names(small_corpus):
    k = lambda n, ov=None: model_key(n, "fast", small_corpus, ov or {})  # noqa: E731
    assert k("UNIT_DNN_PH") == k("DNN_PH") == k("FEAT_G")
    assert k("UNIT_DNN_DV") == k("DNN_DV")
    assert k("WIN_DNN_WIDE") == k("DNN_PH_DV") == k("SWEEP_K_DNN_11") == k("SWEEP_L_DNN_3")
    assert k("SWEEP_K_LSTM_17") == k("LSTM_PH_DV") and k("SWEEP_K_LSTM_11") == k("WIN_LSTM_M2M")
    assert k("DNN_PH") != k("DNN_DV") != k("HMM_PH")
    assert k("DNN_PH", {"DNNRegressor": {"hidden": 8}}) != k("DNN_PH")
    assert k("DNN_PH", {"LSTMRegressor": {"hidden": 8}}) == k("DNN_PH")
    assert model_key("DNN_PH", "paper", small_corpus, {}) != k("DNN_PH")
    # a unit type's version keys its models only: raising sv's retrains the static-viseme systems alone
    import common.units as units

    before = {n: k(n) for n in ("UNIT_DNN_SV", "UNIT_DNN_PH_SV", "DNN_PH", "DNN_DV")}
    old = units.UNIT_VERSIONS["sv"]
    try:
        units.UNIT_VERSIONS["sv"] = old + 1
        after = {n: k(n) for n in before}
    finally:
        units.UNIT_VERSIONS["sv"] = old
    assert [n for n in before if before[n] != after[n]] == ["UNIT_DNN_SV", "UNIT_DNN_PH_SV"]


N_UTT = 60


def paper_means():
    """The paper's own mean cells (reports/experiments/paper.json), system -> {metric: (mean, sd)}."""
    paper = json.loads((ROOT / "reports" / "experiments" / "paper.json").read_text())
    res = {}
    for t in ("table3", "table4", "table5", "table7"):
        for name, row in paper[t]["rows"].items():
            res[name] = {k: tuple(row[k]) for k in ("corr", "nrmse", "gv")}
    return res


def sweep_means(dnn_peak=9):
    """Made-up sweeps shaped as the paper's Figures 4 and 5 describe them."""
    r = {}
    for i, k in enumerate(SWEEP_K):
        r[f"SWEEP_K_DNN_{k}"] = {"corr": (0.8,), "nrmse": (9 - 0.1 * i,), "gv": (1300 - 10 * abs(k - dnn_peak),)}
        r[f"SWEEP_K_LSTM_{k}"] = {"corr": (0.8,), "nrmse": (9 - 0.12 * i,), "gv": (1200 + 20 * i,)}
    for L, lstm_gv, dnn_gv in zip(SWEEP_L, (1500, 1450, 1400, 1450, 1500), (1300, 1310, 1290, 1270, 1250)):
        r[f"SWEEP_L_DNN_{L}"] = {"corr": (0.8,), "nrmse": (7 - 0.1 * min(L, 5),), "gv": (dnn_gv,)}
        r[f"SWEEP_L_LSTM_{L}"] = {"corr": (0.8,), "nrmse": (7 - 0.1 * min(L, 5),), "gv": (lstm_gv,)}
    return r


def per_utterance(means: dict, seed=0) -> dict:
    """Per-utterance values around each system's mean: an utterance effect shared by every system (so the
    comparisons are paired, relative for NRMSE and GV) plus a little noise of each system's own."""
    rng = np.random.default_rng(seed)
    shared = {"corr": rng.normal(0, 0.04, N_UTT), "nrmse": rng.normal(0, 0.1, N_UTT), "gv": rng.normal(0, 0.1, N_UTT)}
    noise = {"corr": 0.002, "nrmse": 0.02, "gv": 2.0}
    out = {}
    for name, cells in means.items():
        row = {}
        for k in ("corr", "nrmse", "gv"):
            m = cells[k][0]
            centre = m + shared[k] if k == "corr" else m * (1 + shared[k])
            row[k] = centre + rng.normal(0, noise[k], N_UTT)
        out[name] = row
    return out


FACTS = {"first5_share": 0.80, "first5_ci": [0.78, 0.82], "dv_ms": list(np.linspace(160, 200, N_UTT)),
         "phone_ms": list(np.linspace(80, 90, N_UTT))}


def _reversed(f, base):
    """``base`` changed so that finding ``f`` should be contradicted, and the corpus facts to go with it."""
    r = {k: dict(v) for k, v in base.items()}
    facts = dict(FACTS)
    kinds = {c.kind for c in f.components}
    if kinds == {"band"}:
        facts.update(first5_share=0.6, first5_ci=[0.55, 0.65])
    elif kinds == {"longer"}:
        facts.update(dv_ms=FACTS["phone_ms"], phone_ms=FACTS["dv_ms"])
    elif kinds == {"trend"}:                                  # reverse every trend the finding tests
        for c in f.components:
            for a, b in zip(c.a, c.a[::-1]):
                r[a] = dict(base[b])
    elif f.key == "f4-gv-dnn-peak":                           # the peak moved to the longest inputs
        r.update({k: v for k, v in per_utterance(sweep_means(dnn_peak=21)).items() if "DNN" in k})
    elif kinds == {"similar"}:                                # move one of the two far apart
        a = f.components[0].a
        r[a] = {**r[a], "corr": r[a]["corr"] + 0.1}
    elif kinds == {"less_affected"}:                          # GV falls far with predicted DVs
        pred = f.components[0].b
        r[pred] = {**r[pred], "gv": r[pred]["gv"] * 0.2}
    elif f.key == "t4-gv":                                    # the similar part stays, the GV is swapped
        r["WIN_LSTM_M2M"] = {**r["WIN_LSTM_M2M"], "gv": base["WIN_DNN_WIDE"]["gv"]}
        r["WIN_DNN_WIDE"] = {**r["WIN_DNN_WIDE"], "gv": base["WIN_LSTM_M2M"]["gv"]}
    else:                                                     # the winner becomes clearly worse than the rest
        first = f.components[0].a
        others = [x for c in f.components for x in (c.b,) if isinstance(x, str)]
        for m in {c.metric for c in f.components}:
            worst = max(others, key=lambda n: base[n][m].mean() * (1 if m == "nrmse" else -1))
            r[first][m] = base[worst][m] * (1.1 if m == "nrmse" else 0.8 if m == "gv" else 1) - \
                (0.05 if m == "corr" else 0)
    return r, facts


@pytest.mark.slow
def test_every_finding_holds_on_the_papers_numbers_and_is_contradicted_when_reversed():
    """Our test of each claim holds on data shaped as the paper's own numbers (and sweeps shaped as it describes
    them); reversing what a finding compares makes it contradicted."""
    from reports.experiments.findings import FINDINGS, check

    base = per_utterance({**paper_means(), **sweep_means()})
    verdicts = {row["finding"].key: row["verdict"] for row in check(base, FACTS, n_boot=100)}
    assert all(v == "holds" for v in verdicts.values()), {k: v for k, v in verdicts.items() if v != "holds"}
    for f in FINDINGS:
        r, facts = _reversed(f, base)
        got = {row["finding"].key: row["verdict"] for row in check(r, facts, n_boot=100)}[f.key]
        assert got == "contradicted", (f.key, got)
    # a finding whose systems were not run says so
    del base["HMM_PH"]
    assert {row["finding"].key: row["verdict"] for row in check(base, FACTS, n_boot=100)}["t7-hmm-ph"] == "not run"


def test_findings_are_inconclusive_on_noise_and_holm_counts_the_family():
    from reports.experiments.findings import check

    rng = np.random.default_rng(5)
    # every system the same plus noise: no directional finding may hold or be contradicted
    same = {n: {"corr": 0.8 + rng.normal(0, 0.01, N_UTT), "nrmse": 7 + rng.normal(0, 0.1, N_UTT),
                "gv": 1000 + rng.normal(0, 10, N_UTT)} for n in {**paper_means(), **sweep_means()}}
    rows = check(same, FACTS, n_boot=100)
    directional = [row for row in rows if all(c.kind == "better" for c in row["finding"].components)]
    assert directional and all(row["verdict"] == "inconclusive" for row in directional)
    comps = [c for row in rows for c in row["components"] if c["p"] is not None]
    assert all(c["p_holm"] >= c["p"] for c in comps)


def test_findings_count_the_seeds_when_asked():
    """Each system's every seed: a GV gain that the seed-averaged values show clearly but that swings from
    +7 to -2 times its size between training runs is decided (holds) by the averaged test and left
    inconclusive by the crossed one; with no spread over seeds the two agree."""
    from reports.experiments.findings import check

    base = per_utterance(paper_means())
    seeded = {n: {**r, **{f"{k}_per_seed": np.tile(r[k], (3, 1)) for k in ("corr", "nrmse", "gv")}}
              for n, r in base.items()}
    effect = base["LSTM_PH"]["gv"].mean() - base["DNN_PH"]["gv"].mean()
    assert effect > 0
    swing = 3 * effect * np.array([2.0, -1.0, -1.0])[:, None]           # sums to 0: the average is unchanged
    seeded["LSTM_PH"]["gv_per_seed"] = base["LSTM_PH"]["gv"] + swing

    def verdict(results, key, **kw):
        rows = {row["finding"].key: row for row in check(results, FACTS, n_boot=100, **kw)}
        return rows[key]["verdict"], rows[key]["components"][0]["test"]

    assert verdict(seeded, "t7-gv-ph") == ("holds", "wilcoxon")                       # the default: averaged
    assert verdict(seeded, "t7-gv-ph", seed_test="crossed") == ("inconclusive", "crossed-t")
    assert verdict(seeded, "t7-gv-dv", seed_test="crossed") == ("holds", "crossed-t")  # no spread: decided
    assert verdict(base, "t7-gv-ph", seed_test="crossed") == ("holds", "wilcoxon")    # results of one seed
    with pytest.raises(ValueError, match="seed_test"):
        check(base, FACTS, seed_test="pooled")


def test_table_has_the_papers_cells():
    res = {n: {f"{k}_{s}": v[i] for k, v in cells.items() for i, s in enumerate(("mean", "sd"))}
           for n, cells in paper_means().items()}
    md, csv = table("table7", {n: res[n] for n in TABLES["table7"]})
    assert "| HMM_PH | HMM_PH | 0.780 (0.080) | 0.78 (0.08) | 8.17 (1.88) | 8.17 (1.88) | 849 (166) | 849 (166) |" in md
    assert csv.splitlines()[1].startswith('HMM_PH,"HMM_PH",0.78,0.08,0,8.17,1.88,0,849.22,165.91,0,1,0.78,0.08')
    md5, _ = table("table5", {n: {**res.get(n, res["DNN_PH"])} for n in TABLES["table5"]})
    assert "| UNIT_DNN_PH_SV | ours, not in the paper |" in md5
    # several seeds: the sd over seeds follows each cell
    seeded = {n: {**r, "n_seeds": 3, "corr_seed_sd": 0.004, "nrmse_seed_sd": 0.05, "gv_seed_sd": 12.0}
              for n, r in res.items()}
    md3, _ = table("table7", {n: seeded[n] for n in TABLES["table7"]})
    assert "| HMM_PH | HMM_PH | 0.780 (0.080) ±0.004 | 0.78 (0.08) | 8.17 (1.88) ±0.05 |" in md3
    assert "mean over 3 seeds" in md3


@pytest.mark.slow
def test_report_end_to_end_and_cached(small_corpus, isolated_cache, tmp_path):
    out = tmp_path / "rep"
    rep = Report(small_corpus, "fast", out, overrides=TINY, log=lambda *a: None, progress=False)
    rep.run(["table7", "table3"], figures=["3", "7", "8"])
    for f in ("table7.md", "table7.csv", "table3.md", "fig3_features.png", "fig7_trajectories.png",
              "fig8_frames.png", "findings.md", "README.md", "results.json"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    summary = json.loads((out / "results.json").read_text())
    assert set(summary["results"]) == set(TABLES["table7"]) | set(TABLES["table3"])
    for name, res in summary["results"].items():
        assert np.isfinite(res["corr_mean"]), name
        assert len(res["corr"]) == len(small_corpus.split("test"))
    # FEAT_G is DNN_PH: one model, so one training
    assert summary["timing"]["FEAT_G"]["0"]["model"] == summary["timing"]["DNN_PH"]["0"]["model"]
    readme = (out / "README.md").read_text()
    assert "The paper's findings, tested here" in readme and "| LSTM_PH_DV_PRED |" in readme
    assert "| t7-hmm-ph | 7.1, Table 7 |" in readme and "not run" in readme      # the sweeps were not run
    verdicts = {k: f["verdict"] for k, f in summary["findings"].items()}
    assert verdicts["f4-nrmse-dnn"] == "not run" and verdicts["t3-context-a"] in ("holds", "inconclusive",
                                                                                     "contradicted")
    assert all(np.isfinite(c["p"]) for c in summary["findings"]["t7-phdv-dnn"]["components"])
    assert 0 < summary["corpus_facts"]["first5_share"] <= 1
    assert "Table 6 gives DNN as the model of LSTM_PH_DV_PRED" in readme
    # a rerun trains nothing and gives the same numbers
    again = Report(small_corpus, "fast", tmp_path / "rep2", overrides=TINY, log=lambda *a: None, progress=False)
    again.run(["table7"], figures=[])
    s2 = json.loads((tmp_path / "rep2" / "results.json").read_text())
    assert all(t["cached"] for seeds in s2["timing"].values() for t in seeds.values() if "cached" in t)
    assert s2["results"]["DNN_PH"]["corr_mean"] == summary["results"]["DNN_PH"]["corr_mean"]
    with pytest.raises(VsynthError, match="unknown table 'table9'"):
        again.run(["table9"])
    with pytest.raises(VsynthError, match="unknown figure '6'"):
        again.run(["table7"], figures=["6"])


@pytest.mark.slow
def test_report_over_seeds_in_parallel(small_corpus, isolated_cache, tmp_path):
    """Two seeds, two worker processes: each stochastic system is trained once per seed (different models,
    different numbers), HMM_PH once for both; tables print the sd over seeds."""
    rep = Report(small_corpus, "fast", tmp_path / "seeds", overrides=TINY, log=lambda *a: None, progress=False,
                 seeds=(0, 1), n_jobs=2)
    rep.run(["table4"], figures=[])
    summary = json.loads((tmp_path / "seeds" / "results.json").read_text())
    assert summary["seeds"] == [0, 1]
    for name in TABLES["table4"]:
        res, tm = summary["results"][name], summary["timing"][name]
        assert res["n_seeds"] == 2 and res["corr_by_seed"][0] != res["corr_by_seed"][1], name
        assert tm["0"]["model"] != tm["1"]["model"] and res["corr_seed_sd"] > 0, name
    assert "±" in (tmp_path / "seeds" / "table4.md").read_text()
    # the findings' tests took every seed's per-utterance values (kept in results.json for a re-check)
    res = summary["results"]["WIN_DNN_WIDE"]
    assert np.allclose(np.mean(res["corr_per_seed"], 0), res["corr"]) and len(res["corr_per_seed"]) == 2
    assert summary["seed_test"] == "averaged"
    assert all(c["test"] == "wilcoxon" for c in summary["findings"]["t4-m2m"]["components"])
    assert "averaged over seeds" in (tmp_path / "seeds" / "findings.md").read_text()
    # asked to count the seeds, the same run's cached results are re-checked on every seed's values
    Report(small_corpus, "fast", tmp_path / "crossed", overrides=TINY, log=lambda *a: None, progress=False,
           seeds=(0, 1), seed_test="crossed").run(["table4"], figures=[])
    crossed = json.loads((tmp_path / "crossed" / "results.json").read_text())
    comps = crossed["findings"]["t4-m2m"]["components"]
    assert comps and all(c["test"] == "crossed-t" and c["n_seeds"] == 2 for c in comps)
    assert crossed["results"]["WIN_DNN_WIDE"]["corr"] == res["corr"]
    assert "the 2 seeds a second sample" in (tmp_path / "crossed" / "findings.md").read_text()
    assert "--seed-test crossed" in (tmp_path / "crossed" / "README.md").read_text()
    with pytest.raises(VsynthError, match="seed_test must be one of"):
        Report(small_corpus, seed_test="pooled")
    keys = {s: model_key("HMM_PH", "fast", small_corpus, TINY, seed=s) for s in (0, 1)}
    assert keys[0] == keys[1]                        # no random element: one model serves every seed
    assert model_key("DNN_PH", "fast", small_corpus, TINY, seed=0) != model_key("DNN_PH", "fast", small_corpus,
                                                                                TINY, seed=1)
    with pytest.raises(VsynthError, match="seeds must be distinct"):
        Report(small_corpus, seeds=(1, 1))


@pytest.mark.slow
def test_grid_search_over_contexts(small_corpus, isolated_cache):
    from reports.experiments.gridsearch import context_search

    res, _ = context_search(small_corpus, "DNN_PH", {"features__context": [1, 5]}, cv=2, n_jobs=2,
                            overrides=TINY["DNNRegressor"], log=lambda *a: None)
    assert list(res["param_features__context"]) == [1, 5]
    assert np.isfinite(res["mean_test_corr"]).all() and (res["mean_test_nrmse"] > 0).all()
    with pytest.raises(VsynthError, match="no parameter features__window; searchable ones: .*features__context"):
        context_search(small_corpus, "DNN_PH", {"features__window": [1]}, log=lambda *a: None)
    with pytest.raises(VsynthError, match="at least 2 folds"):
        context_search(small_corpus, "DNN_PH", cv=1, log=lambda *a: None)


@pytest.mark.parametrize("system,grid", [
    ("HMM_PH", {"features__units": ["ph", "sv"]}),
    ("LSTM_DV", {"features__units": ["dv", "ph+dv"], "dvs__n_classes": [12]}),
    ("DNN_PH_DV_PRED", {"first__features__context": [1, 3], "second__dvs__n_classes": [12]}),
])
@pytest.mark.slow
def test_grid_search_for_every_model_family(small_corpus, isolated_cache, system, grid):
    """The units of the HSMM are searched like the deep mappers' (one featurizer parameter), and a _PRED
    system's stages are searchable through the meta-estimator."""
    from reports.experiments.gridsearch import context_search

    ov = {"HMM_PH": TINY["HSMMRegressor"], "LSTM_DV": TINY["LSTMRegressor"]}.get(system, TINY["DNNRegressor"])
    res, _ = context_search(small_corpus, system, grid, cv=2, overrides=ov, log=lambda *a: None)
    param, values = next(iter(grid.items()))
    assert list(res[f"param_{param}"]) == values and np.isfinite(res["mean_test_corr"]).all()


@pytest.mark.slow
def test_grid_search_on_a_dask_local_cluster(small_corpus, isolated_cache):
    pytest.importorskip("distributed")
    from reports.experiments.gridsearch import context_search

    res, _ = context_search(small_corpus, "DNN_PH", {"features__context": [1, 3]}, cv=2, n_jobs=2,
                            backend="dask", overrides=TINY["DNNRegressor"], log=lambda *a: None)
    assert len(res) == 2 and np.isfinite(res["mean_test_corr"]).all()


def test_cli_report_and_gridsearch_errors(capsys):
    assert main(["gridsearch", "--grid", "features__context"]) == 2
    assert "--grid takes PARAM=V1,V2" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    assert "--preset" in capsys.readouterr().out


def test_the_committed_report_renders_again_byte_for_byte_from_its_results(tmp_path, capsys):
    """Every text file of the committed built-in report is what its own results.json renders (the findings
    decided again from the per-utterance values it keeps): the text says what the numbers say."""
    from reports.cli import main
    from reports.experiments.render import render_folder

    committed = ROOT / "reports" / "builtin-fast"
    texts = render_folder(json.loads((committed / "results.json").read_text()))
    assert set(texts) == {p.name for p in committed.iterdir() if p.suffix in (".md", ".csv")}
    for name, body in texts.items():
        assert body == (committed / name).read_text(), name
    assert main(["report", "--render", str(committed), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "README.md").read_text() == (committed / "README.md").read_text()
    (tmp_path / "none").mkdir()
    assert main(["report", "--render", str(tmp_path / "none")]) == 2
    assert "not a report's results" in capsys.readouterr().err
