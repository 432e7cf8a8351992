"""The corpus commands: ``vsynth corpus make | import-grid | import | info``."""

from __future__ import annotations


from common.errors import VsynthError


def _print_corpus_info(corpus, max_utterances=None) -> None:
    from common.corpus.stats import describe

    d = describe(corpus, max_utterances=max_utterances)
    info = corpus.info
    print(f"corpus {info.name} at {corpus.root}")
    print(f"  {d['utterances']} utterances, {d['frames']} frames, {d['hours'] * 60:.1f} min at {d['fps']:g} fps; "
          f"splits " + ", ".join(f"{k} {v}" for k, v in d["splits"].items()))
    print(f"  {info.n_points} landmarks, groups " + ", ".join(f"{k} {v[0]}-{v[1] - 1}"
                                                            for k, v in info.landmark_groups.items()))
    print(f"  images {info.image_size[0]}x{info.image_size[1]}, {'gray' if info.channels == 1 else 'RGB'}, "
          f"audio: {info.audio}")
    if d["mean_phone_ms"] is not None:
        print(f"  mean phone duration {d['mean_phone_ms']:.0f} ms")
    if "aperture_p5" in d:
        print(f"  lip aperture (inner gap / mouth width): 5-95% range {d['aperture_p5']:.3f}-{d['aperture_p95']:.3f}, "
              f"mean in /aa/ {d['aperture_aa']:.3f}, in /p b m/ {d['aperture_pbm']:.3f}, "
              f"in silence {d['aperture_pause']:.3f}")
    print(f"  provenance: {info.provenance}")
    print(f"  licence: {info.licence}")
    for k, v in info.stats.items():
        print(f"  {k}: {v}")


def cmd_corpus_make(args) -> int:
    import time

    from common.corpus.builtin import generate

    t0 = time.perf_counter()
    print(f"generating {args.n} utterances of the virtual speaker (seed {args.seed}) into {args.out} ...",
          flush=True)
    corpus = generate(args.out, n=args.n, seed=args.seed, jobs=args.jobs)
    print(f"done in {time.perf_counter() - t0:.1f} s")
    _print_corpus_info(corpus)
    return 0


def cmd_corpus_import_grid(args) -> int:
    from common.corpus.grid import import_grid

    print(f"importing GRID clips from {args.src} into {args.out} ...", flush=True)
    corpus, report = import_grid(args.src, args.out, jobs=args.jobs, max_gap=args.max_gap,
                                 skip_bad=not args.strict, limit=args.limit)
    print(f"imported {report['imported']} clips, excluded {report['excluded']}, phone timing by fallback in "
          f"{report['fallback']}, in {report['seconds']} s (details: {args.out}/import_log.json)")
    first = report['first_word_start_error_ms']
    print(f"aligner word-boundary error vs GRID: first word start median {first['median']} ms"
          f" / p95 {first['p95']} ms; other boundaries median "
          f"{report['other_boundary_error_ms']['median']} ms / p95 {report['other_boundary_error_ms']['p95']} ms")
    return 0


def cmd_corpus_import(args) -> int:
    from common.corpus.generic import import_folder

    groups = None
    if args.groups:
        groups = {}
        for item in args.groups.split(","):
            try:
                name, rng = item.split(":")
                a, b = rng.split("-")
                groups[name] = [int(a), int(b)]
            except ValueError:
                raise VsynthError(f"--groups item {item!r}: expected name:first-end, e.g. outer_lip:0-20") from None
    corpus, report = import_folder(args.src, args.out, name=args.name, groups=groups, skip_bad=args.skip_bad,
                                   track=args.track)
    print(f"imported {report['imported']} utterances in {report['seconds']} s")
    for s in report["skipped"]:
        print(f"skipped {s['id']}: {s['reason']}")
    return 0


def cmd_corpus_info(args) -> int:
    from common.corpus import load_corpus

    _print_corpus_info(load_corpus(args.path, args.cache), max_utterances=args.max_utterances)
    return 0


def add_parsers(sub) -> None:
    c = sub.add_parser("corpus", help="make, import and describe corpora")
    csub = c.add_subparsers(dest="corpus_command", required=True)
    m = csub.add_parser("make", help="generate the built-in virtual speaker")
    m.add_argument("which", choices=["builtin"])
    m.add_argument("out", help="output corpus folder")
    m.add_argument("--n", type=int, default=600, help="number of utterances (default 600)")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    m.set_defaults(func=cmd_corpus_make)
    g = csub.add_parser("import-grid", help="import GRID clips (video, .align, landmarks) with forced alignment")
    g.add_argument("src", help="GRID folder, e.g. ../shared/data/grid_s1")
    g.add_argument("out", help="output corpus folder (not inside the read-only source)")
    g.add_argument("--jobs", type=int, default=2)
    g.add_argument("--max-gap", type=int, default=5, help="longest run of NaN landmark frames to interpolate")
    g.add_argument("--strict", action="store_true", help="stop at the first bad clip instead of skipping it")
    g.add_argument("--limit", type=int, help="import only the first N clips")
    g.set_defaults(func=cmd_corpus_import_grid)
    i = csub.add_parser("import", help="import videos + TextGrids + landmark files (CSV, npy, npz)")
    i.add_argument("src")
    i.add_argument("out")
    i.add_argument("--name")
    i.add_argument("--groups", help="landmark groups, e.g. outer_lip:0-20,inner_lip:20-40,jaw:40-61")
    i.add_argument("--skip-bad", action="store_true", help="skip bad utterances and list them")
    i.add_argument("--track", action="store_true", help="track videos without landmarks with MediaPipe")
    i.set_defaults(func=cmd_corpus_import)
    n = csub.add_parser("info", help="counts, durations, fps, splits and mouth-opening statistics")
    n.add_argument("path", help="corpus folder or 'builtin'")
    n.add_argument("--max-utterances", type=int, help="describe only the first N utterances")
    n.set_defaults(func=cmd_corpus_info)
