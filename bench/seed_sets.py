"""Verdict reproducibility over disjoint seed sets, re-checked from one report of many seeds.

    python bench/seed_sets.py REPORT_DIR [SET_SIZE]

REPORT_DIR is a ``vsynth report ... --seeds 0-5`` folder (its ``results.json`` keeps every seed's
per-utterance values; reports written before session 10 do not). For every way of splitting its seeds into
two disjoint sets of SET_SIZE (default 3), the findings are re-checked on each set's seeds
(:func:`reports.experiments.findings.check`, the function the report calls, on those seeds' values), under both seed
tests (``averaged``, the default, and ``crossed``). It prints, per test: the share of findings (of those
tested) with the same verdict in both sets for the first split and the mean, min and max over all splits;
the mean number decided (holds or contradicted) per set; how often a decided verdict is the same in the other
set; how many verdicts reverse (holds <-> contradicted); the findings that flip on the first split, with
their two verdicts; and, for every finding that flips on some split, on how many. Without arguments (``make
bench``) it says what it needs and returns.
"""

import itertools
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

METRICS = ("corr", "nrmse", "gv")


def _subset(summary: dict, seeds) -> dict:
    idx = [summary["seeds"].index(s) for s in seeds]
    out = {}
    for name, r in summary["results"].items():
        if "corr_per_seed" not in r:
            raise SystemExit(f"seed_sets: {name} in this results.json has no per-seed values; re-run the report")
        row = {}
        for k in METRICS:
            v = np.asarray(r[f"{k}_per_seed"], dtype=np.float64)[idx]
            row[f"{k}_per_seed"], row[k] = v, v.mean(0)
        out[name] = row
    return out


def main(report_dir=None, size="3"):
    if report_dir is None:
        print("seed_sets: skipped; give REPORT_DIR [SET_SIZE] (a report of two sets' worth of seeds, see the docstring)")
        return
    from reports.experiments.findings import SEED_TESTS, check

    summary = json.loads((Path(report_dir) / "results.json").read_text())
    seeds, size = summary["seeds"], int(size)
    if len(seeds) < 2 * size:
        raise SystemExit(f"seed_sets: {report_dir} has {len(seeds)} seeds, two sets of {size} need {2 * size}")
    splits = []
    for a in itertools.combinations(seeds, size):
        for b in itertools.combinations([s for s in seeds if s not in a], size):
            if (b, a) not in splits:
                splits.append((a, b))
    print(f"{summary['corpus']}, seeds {seeds}: {len(splits)} splits into two sets of {size}")
    for rule in SEED_TESTS:
        verdicts = {}
        for sel in {s for pair in splits for s in pair}:
            rows = check(_subset(summary, sel), summary["corpus_facts"], n_boot=2000, seed_test=rule)
            verdicts[sel] = {r["finding"].key: r["verdict"] for r in rows if r["verdict"] != "not run"}
        same, decided, kept, reversed_ = [], [], [], 0
        flips = {}
        for a, b in splits:
            va, vb = verdicts[a], verdicts[b]
            same.append(np.mean([va[k] == vb[k] for k in va]))
            for k in va:
                if va[k] != vb[k]:
                    flips[k] = flips.get(k, 0) + 1
            for x, y in ((va, vb), (vb, va)):
                d = [k for k in x if x[k] != "inconclusive"]
                decided.append(len(d))
                kept.append(np.mean([y[k] == x[k] for k in d]) if d else np.nan)
            reversed_ += sum({va[k], vb[k]} == {"holds", "contradicted"} for k in va)
        first = splits[0]
        n = len(verdicts[first[0]])
        print(f"{rule:>9}: seeds {first[0]} vs {first[1]} {round(same[0] * n)} of {n} the same ({same[0]:.1%}); "
              f"all splits mean {np.mean(same):.1%} (min {np.min(same):.1%}, max {np.max(same):.1%}); "
              f"decided per set {np.mean(decided):.1f}; a decided verdict the same in the other set "
              f"{np.nanmean(kept):.1%}; reversed {reversed_}")
        va, vb = verdicts[first[0]], verdicts[first[1]]
        named = [f"{k} ({va[k]} -> {vb[k]})" for k in va if va[k] != vb[k]]
        print(f"{'':>9}  flips on seeds {first[0]} vs {first[1]}: {', '.join(named) or 'none'}")
        every = [f"{k} {n}" for k, n in sorted(flips.items(), key=lambda kv: (-kv[1], kv[0]))]
        print(f"{'':>9}  splits (of {len(splits)}) on which a finding flips: {', '.join(every) or 'none'}")


if __name__ == "__main__":
    main(*sys.argv[1:])
