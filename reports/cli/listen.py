"""The preference-test commands: ``vsynth listen prepare | serve | results``."""

from __future__ import annotations

from pathlib import Path

from common.errors import VsynthError


def cmd_listen_prepare(args) -> int:
    from common.corpus import load_corpus
    from reports.listen.study import DEFAULT_PAIRS, parse_pairs, prepare

    wanted = {s.strip() for s in args.systems.split(",") if s.strip()} if args.systems else None
    if args.pairs:
        pairs = parse_pairs(args.pairs)
        missing = sorted({s for p in pairs for s in p} - wanted) if wanted is not None else []
        if missing:
            raise VsynthError(f"the pairs use {', '.join(missing)}, which --systems does not list")
    else:   # the default pairs, or those of them whose two systems --systems lists
        pairs = [p for p in DEFAULT_PAIRS if wanted is None or set(p) <= wanted]
        if not pairs:
            raise VsynthError("none of the default pairs has both systems in --systems; give --pairs A:B,...")
    study = prepare(load_corpus(args.corpus), pairs, args.output, args.preset, args.sentences, args.per_pair,
                    args.seed)
    print(f"study in {args.output}: {len(study.pairs)} pairs, {len(study.sentences)} sentences, "
          f"{len(study.stimuli)} stimuli; {len(study.pairs) * study.per_pair} trials per participant. "
          f"Serve it with 'vsynth listen serve {args.output}'")
    return 0


def cmd_listen_serve(args) -> int:
    from reports.listen.server import serve

    try:
        serve(args.study, args.host, args.port)
    except KeyboardInterrupt:
        print("stopped; every answer given so far is in responses.sqlite")
    return 0


def cmd_listen_results(args) -> int:
    from reports.listen.results import results, table8

    rows, out = results(args.study, args.output)
    print(table8(rows)[0], end="")
    print(f"wrote {out / 'table8.md'}, table8.csv and responses.csv "
          f"({sum(r['n'] for r in rows)} judgments)")
    return 0


def add_parsers(sub) -> None:
    from reports.systems import PRESETS

    ls = sub.add_parser("listen", help="the preference test: prepare a study, serve it, analyse it")
    lsub = ls.add_subparsers(dest="listen_command", required=True)
    lp = lsub.add_parser("prepare", help="render the systems' animations of test sentences into a study")
    lp.add_argument("--systems", help="systems in the study, e.g. ORIG,HMM_PH,LSTM_PH_DV: checked against --pairs, "
                                      "or without --pairs, the default pairs of these systems")
    lp.add_argument("--pairs", help="A:B,C:D,... (default: the eight pairs of the paper's Table 8)")
    lp.add_argument("--corpus", default="builtin")
    lp.add_argument("--preset", default="fast", choices=PRESETS)
    lp.add_argument("--sentences", type=int, default=12, help="test sentences to render (default 12)")
    lp.add_argument("--per-pair", type=int, default=4, help="sentences per pair per participant (default 4)")
    lp.add_argument("--seed", type=int, default=0)
    lp.add_argument("-o", "--output", required=True, type=Path, help="study folder")
    lp.set_defaults(func=cmd_listen_prepare)
    lv = lsub.add_parser("serve", help="serve a study to participants")
    lv.add_argument("study", type=Path)
    lv.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    lv.add_argument("--port", type=int, default=8000)
    lv.set_defaults(func=cmd_listen_serve)
    lr = lsub.add_parser("results", help="Table 8 and the raw responses")
    lr.add_argument("study", type=Path)
    lr.add_argument("-o", "--output", type=Path, help="folder for the tables (default the study folder)")
    lr.set_defaults(func=cmd_listen_results)
