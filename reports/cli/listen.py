"""The preference-test commands: ``vsynth listen prepare | serve | results``."""

from __future__ import annotations

from pathlib import Path

from common.errors import VsynthError


def cmd_listen_prepare(args) -> int:
    from common.corpus import load_corpus
    from common.files import writable
    from reports.listen.study import DEFAULT_PAIRS, claim, make_codes, parse_pairs, prepare, read_codes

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
    if args.codes is not None and args.codes_file is not None:
        raise VsynthError("give --codes N or --codes-file FILE, not both")
    codes = make_codes(args.codes) if args.codes is not None else read_codes(args.codes_file) if args.codes_file \
        else None
    claim(args.output)                    # before any rendering
    if args.codes_out is not None:
        writable(args.codes_out)
    study = prepare(load_corpus(args.corpus, args.cache), pairs, args.output, args.preset, args.sentences, args.per_pair,
                    args.seed, codes=codes, cache=args.cache)
    print(f"study in {args.output}: {len(study.pairs)} pairs, {len(study.sentences)} sentences, "
          f"{len(study.stimuli)} stimuli; {len(study.pairs) * study.per_pair} trials per participant. "
          f"Serve it with 'vsynth listen serve {args.output}'")
    if codes and args.codes is not None:
        if args.codes_out is not None:
            from common.files import atomic_write_text

            atomic_write_text(args.codes_out, "\n".join(codes) + "\n", mode=0o600)
            print(f"{len(codes)} participant codes written to {args.codes_out} (give one to each participant; the "
                  f"study keeps only their hashes)")
        else:
            print(f"{len(codes)} participant codes (give one to each participant; they are not stored, only their "
                  f"hashes):")
            print("\n".join(codes))
    elif codes:
        print(f"{len(codes)} participant codes from {args.codes_file} (stored as hashes)")
    return 0


def cmd_listen_serve(args) -> int:
    from reports.listen.server import serve

    try:
        serve(args.study, args.host, args.port, start_rate=args.start_rate, allow=args.allow_host or ())
    except KeyboardInterrupt:
        print("stopped; every answer given so far is in responses.sqlite")
    return 0


def cmd_listen_results(args) -> int:
    from reports.listen.results import results, table8

    rows, out, kept = results(args.study, args.output, complete_only=not args.all)
    print(table8(rows)[0], end="")
    if args.all:
        print(f"every session counted ({kept['sessions']}), complete or not (--all)")
    else:
        removed = "; ".join(f"{n} removed: not {rule}" for rule, n in kept["removed"].items())
        print(f"{kept['counted']} of {kept['sessions']} sessions counted ({removed}; --all counts every one)")
    print(f"wrote {out / 'table8.md'}, table8.csv and responses.csv "
          f"({sum(r['n'] for r in rows)} judgments counted)")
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
    lp.add_argument("-o", "--output", required=True, type=Path, help="study folder (new, empty, or a study of "
                                                                        "vsynth's without responses)")
    lp.add_argument("--codes", type=int, help="make N single-use participant codes: only their holders can take "
                                              "part (printed once; the study keeps their hashes)")
    lp.add_argument("--codes-file", type=Path, help="participant codes of your own, one per line")
    lp.add_argument("--codes-out", type=Path, help="write the codes --codes makes to this file (mode 0600) "
                                                   "instead of printing them")
    lp.set_defaults(func=cmd_listen_prepare)
    lv = lsub.add_parser("serve", help="serve a study to participants")
    lv.add_argument("study", type=Path)
    lv.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    lv.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free one)")
    lv.add_argument("--allow-host", action="append", metavar="NAME", help="a name more the study answers to (e.g. "
                    "this machine's name on a LAN; repeat for more); it always answers the address it is bound to, "
                    "localhost, 127.0.0.1 and [::1] (see reports/hosts.py)")
    lv.add_argument("--start-rate", type=float, default=10.0, help="new participants per minute per client "
                                                                   "address (default 10)")
    lv.set_defaults(func=cmd_listen_serve)
    lr = lsub.add_parser("results", help="Table 8 and the raw responses")
    lr.add_argument("study", type=Path)
    lr.add_argument("-o", "--output", type=Path, help="folder for the tables (default the study folder)")
    lr.add_argument("--all", action="store_true", help="count every session, also those --complete-only (the "
                    "default) removes: unfinished, stimuli not fetched, answers faster than the videos play")
    lr.set_defaults(func=cmd_listen_results)
