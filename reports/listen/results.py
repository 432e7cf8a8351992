"""``vsynth listen results``: Table 8 (per pair: the share preferring each system, the binomial test, the
Holm-Bonferroni decision at the 99% level) and the raw responses, from a study's database."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from common.errors import VsynthError
from common.files import atomic_write_text

from .stats import preference_table
from .study import Study

RAW_FIELDS = ("participant", "idx", "pair", "system_a", "system_b", "sentence", "left_system", "right_system",
              "chosen_side", "chosen_system", "answered_at", "response_ms")


def counts(study: Study, judgments) -> list[tuple[str, str, int, int]]:
    """Per pair of the study, the votes for each of its systems: judgments are matched by the pair's two
    systems (either order), never by a position in a list."""
    out = []
    for a, b in study.pairs:
        rows = [j for j in judgments if {j["system_a"], j["system_b"]} == {a, b}]
        out.append((a, b, sum(j["chosen_system"] == a for j in rows), sum(j["chosen_system"] == b for j in rows)))
    return out


RULES = ("finished every trial", "fetched both videos of every trial answered",
         "no answer faster than its videos play")


def complete(study: Study, judgments, sessions) -> tuple[set, dict]:
    """The participants whose votes count under ``--complete-only``, and how many sessions each rule removed
    (in order: a session removed by an earlier rule is not counted again): they finished all their trials,
    fetched both stimuli of every trial they answered, and answered no trial sooner after it was served than
    the shorter of its two videos plays."""
    by_pid: dict[str, list] = {}
    for j in judgments:
        by_pid.setdefault(j["participant"], []).append(j)
    keep, removed = set(), {r: 0 for r in RULES}
    for pid, s in sessions.items():
        answered = by_pid.get(pid, [])
        if s["trials"] == 0 or len(answered) < s["trials"]:
            removed[RULES[0]] += 1
            continue
        if any(not set(s["keys"][j["idx"]]) <= s["fetched"] for j in answered):
            removed[RULES[1]] += 1
            continue
        too_fast = False
        for j in answered:
            served = s["served"].get(j["idx"])
            shortest = min(study.seconds(k) for k in s["keys"][j["idx"]])
            if served is None or j["answered_at"] - served < shortest:
                too_fast = True
                break
        if too_fast:
            removed[RULES[2]] += 1
            continue
        keep.add(pid)
    return keep, removed


def table8(rows, alpha: float = 0.01) -> tuple[str, str]:
    md = [f"| Pair | A (%) | B (%) | n | binomial p | Holm threshold | significant at {100 * (1 - alpha):g}% |",
          "|---|---|---|---|---|---|---|"]
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["system_a", "system_b", "n_a", "n_b", "pct_a", "pct_b", "p", "holm_threshold", "significant"])
    for r in rows:
        md.append(f"| {r['a']} vs {r['b']} | {r['pct_a']:.2f} | {r['pct_b']:.2f} | {r['n']} | {r['p']:.3g} | "
                  f"{r['holm_threshold']:.3g} | {'yes' if r['significant'] else 'no'} |")
        w.writerow([r["a"], r["b"], r["n_a"], r["n_b"], f"{r['pct_a']:.4f}", f"{r['pct_b']:.4f}", f"{r['p']:.6g}",
                    f"{r['holm_threshold']:.6g}", int(r["significant"])])
    return "\n".join(md) + "\n", out.getvalue()


def results(study_dir, out=None, alpha: float = 0.01, complete_only: bool = True) -> tuple[list[dict], Path, dict]:
    """Write ``table8.md``, ``table8.csv`` and ``responses.csv`` (every judgment, with whether it counted)
    into ``out`` (default the study folder); with ``complete_only`` only the sessions :func:`complete` keeps
    are counted. Returns the rows, the folder and ``{"sessions", "counted", "removed": {rule: n}}``."""
    from .store import Store

    study = Study.load(study_dir)
    db = Path(study_dir) / "responses.sqlite"
    if not db.is_file():
        raise VsynthError(f"{study_dir}: no responses yet (no responses.sqlite); run 'vsynth listen serve' first")
    store = Store(db, study.study_id)
    judgments = store.judgments()
    sessions = store.sessions()
    if complete_only:
        keep, removed = complete(study, judgments, sessions)
    else:
        keep, removed = set(sessions), {}
    for j in judgments:
        j["counted"] = int(j["participant"] in keep)
    rows = preference_table(counts(study, [j for j in judgments if j["counted"]]), alpha)
    out = Path(out) if out else Path(study_dir)
    out.mkdir(parents=True, exist_ok=True)
    md, csv_text = table8(rows, alpha)
    raw = io.StringIO()
    w = csv.DictWriter(raw, fieldnames=RAW_FIELDS + ("counted",), lineterminator="\n")
    w.writeheader()
    for j in judgments:
        w.writerow({k: j[k] for k in RAW_FIELDS + ("counted",)})
    for name, text in (("table8.md", md), ("table8.csv", csv_text), ("responses.csv", raw.getvalue())):
        atomic_write_text(out / name, text, mode=0o600 if name == "responses.csv" else None)
    return rows, out, {"sessions": len(sessions), "counted": len(keep), "removed": removed}
