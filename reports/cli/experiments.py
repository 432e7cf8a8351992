"""The experiment commands: ``vsynth report`` (the paper's tables and figures) and ``vsynth gridsearch``."""

from __future__ import annotations

from pathlib import Path

from common.errors import VsynthError


def _number(text: str):
    text = text.strip()
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _device(device: str) -> str | None:
    """``--device``: checked now (a clear error before any training), None for ``auto``."""
    if device in (None, "auto"):
        return None
    from dnn.device import resolve_device

    resolve_device(device)
    return device


def cmd_report(args) -> int:
    from common.corpus import load_corpus
    from reports.experiments.report import Report

    if args.render is not None:
        return render_report(args.render, args.out)
    tables = [f"table{t.strip().removeprefix('table')}" for t in args.tables.split(",") if t.strip()]
    figures = [] if args.no_figures else [f.strip() for f in args.figures.split(",") if f.strip()]
    device = _device(args.device)
    seeds = parse_seeds(args.seeds)
    out = Report(load_corpus(args.corpus, args.cache), args.preset, args.out, progress=not args.no_progress,
                 device=device, seeds=seeds, n_jobs=args.jobs, backend=args.backend,
                 scheduler=args.scheduler, cache=args.cache, seed_test=args.seed_test).run(tables, figures=figures)
    print(f"report: {out / 'README.md'}")
    return 0


def render_report(folder: Path, out: Path | None) -> int:
    """``vsynth report --render DIR [--out OUT]``: a report's text files rendered again from its results.json
    alone (in place, or into ``OUT``), no model trained or loaded."""
    import json

    from common.files import atomic_write_text, claim_output_dir
    from reports.experiments.render import render_folder
    from reports.experiments.report import is_report_folder

    source = Path(folder) / "results.json"
    if not is_report_folder(folder):
        raise VsynthError(f"{source}: not a report's results (give the folder vsynth report wrote)")
    try:
        summary = json.loads(source.read_text(encoding="utf-8"))
        texts = render_folder(summary)
    except (KeyError, TypeError, ValueError) as exc:
        raise VsynthError(f"{source}: cannot be rendered ({type(exc).__name__}: {exc}); regenerate the report") \
            from None
    out = Path(out) if out is not None else Path(folder)
    if out != Path(folder):
        claim_output_dir(out, is_report_folder, "a report")
        atomic_write_text(out / "results.json", source.read_text(encoding="utf-8"))
    for name, body in texts.items():
        atomic_write_text(out / name, body)
    print(f"report: {out / 'README.md'} ({len(texts)} files rendered from {source})")
    return 0


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: a count N (seeds 0 .. N-1), a list ``3,4,5`` or a range ``3-5``."""
    text = str(text).strip()
    try:
        if "," in text:
            seeds = [int(x) for x in text.split(",") if x.strip()]
        elif "-" in text.lstrip("-"):
            a, b = (int(x) for x in text.split("-", 1))
            seeds = list(range(a, b + 1))
        else:
            n = int(text)
            if n < 1:
                raise ValueError
            seeds = list(range(n))
    except ValueError:
        raise VsynthError(f"--seeds takes a count (3), a list (3,4,5) or a range (3-5) of non-negative seeds, "
                          f"got {text!r}") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise VsynthError(f"--seeds must name distinct non-negative seeds, got {text!r}")
    return seeds


def cmd_gridsearch(args) -> int:
    from common.corpus import load_corpus
    from reports.experiments.gridsearch import context_search

    grid = {}
    for item in args.grid or ["features__context=1,5,11,17"]:
        if "=" not in item:
            raise VsynthError(f"--grid takes PARAM=V1,V2,... (e.g. features__context=1,5,11), got {item!r}")
        k, v = item.split("=", 1)
        grid[k.strip()] = [_number(x) for x in v.split(",") if x.strip()]
    res, seconds = context_search(load_corpus(args.corpus, args.cache), args.system, grid, args.preset, args.cv, args.jobs,
                                  args.backend, args.scheduler, cache=args.cache)
    print(res.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    print(f"{len(res)} settings x {args.cv} folds in {seconds:.0f} s")
    if args.output:
        from common.files import atomic_write_text

        atomic_write_text(args.output, res.to_csv(index=False))
        print(f"wrote {args.output}")
    return 0


def add_parsers(sub) -> None:
    from reports.systems import PRESETS

    rp = sub.add_parser("report", help="the paper's experiments: tables, figures, findings and a README")
    rp.add_argument("--corpus", default="builtin", help="corpus folder or 'builtin'")
    rp.add_argument("--preset", default="fast", choices=PRESETS)
    rp.add_argument("--out", type=Path, help="output folder (default reports/CORPUS-PRESET)")
    rp.add_argument("--tables", default="7,3,4,5", help="which tables (default 7,3,4,5)")
    rp.add_argument("--figures", default="3,4,5,7,8", help="which figures (default 3,4,5,7,8; 4 and 5 are the "
                                                          "K and L sweeps, 30 models more)")
    rp.add_argument("--no-figures", action="store_true", help="no figures (and so no sweeps)")
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.add_argument("--device", default="auto", help="where the DNN/LSTM mappers train: auto, cpu, cuda, cuda:N, "
                    "mps (models are cached whatever the device)")
    rp.add_argument("--seeds", default="1", help="train every system with N seeds (0..N-1), or the seeds listed "
                    "(3,4,5) or in a range (3-5); default 1 (seed 0)")
    rp.add_argument("--seed-test", default="averaged", choices=["averaged", "crossed"],
                    help="how the findings' tests take the seeds: averaged (default; each utterance's value "
                    "averaged over the seeds, Wilcoxon) or crossed (every seed's per-utterance values, the seeds "
                    "a second sample crossed with the utterances: a test of training again with new seeds; needs "
                    "more seeds for the same power); the same with one seed")
    rp.add_argument("--jobs", type=int, default=1, help="(system, seed) jobs at a time (default 1; -1: one per core)")
    rp.add_argument("--backend", default="loky", choices=["loky", "dask"],
                    help="loky: worker processes here; dask: a dask.distributed cluster (--scheduler)")
    rp.add_argument("--scheduler", help="dask scheduler address tcp://HOST:8786 (default: a LocalCluster of --jobs "
                    "workers); the workers must share the cache folder and see the corpus at the same path")
    rp.add_argument("--render", type=Path, metavar="DIR", help="render the text files of the report in DIR again "
                    "from its results.json (into --out if given), training nothing")
    rp.set_defaults(func=cmd_report)
    gs = sub.add_parser("gridsearch", help="GridSearchCV over contexts (folds by utterance; joblib or dask)")
    gs.add_argument("--corpus", default="builtin")
    gs.add_argument("--system", default="DNN_PH", help="a DNN or LSTM system whose Pipeline is searched")
    gs.add_argument("--grid", action="append", metavar="PARAM=V1,V2",
                    help="a parameter and its values (repeatable; default features__context=1,5,11,17)")
    gs.add_argument("--preset", default="fast", choices=PRESETS)
    gs.add_argument("--cv", type=int, default=3, help="folds (default 3)")
    gs.add_argument("--jobs", type=int, default=1, help="parallel fits (default 1)")
    gs.add_argument("--backend", default="loky", choices=["loky", "threading", "dask"])
    gs.add_argument("--scheduler", help="dask scheduler address (default: a LocalCluster of --jobs workers)")
    gs.add_argument("-o", "--output", help="CSV of the results")
    gs.set_defaults(func=cmd_gridsearch)
