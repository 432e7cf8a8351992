"""The lip-sync command: ``vsynth lipsync AUDIO... --format ... -o OUT`` (see :mod:`reports.lipsync`)."""

from __future__ import annotations

import sys
from pathlib import Path

from common.errors import VsynthError


def cmd_lipsync(args) -> int:
    from reports.lipsync import Options, run
    from reports.model_folder import default_lipsync_model

    model = args.model or default_lipsync_model(lambda m: print(m, flush=True))
    if not (Path(model) / "system.json").is_file():
        raise VsynthError(f"{model}: no trained system there; train one (vsynth train DNN_PH --corpus CORPUS -o DIR)")
    if args.format == "livelinkface" and args.fps is not None and not float(args.fps).is_integer():
        raise VsynthError(f"--format livelinkface takes a whole frame rate (30 or 60, as the app records), got "
                          f"--fps {args.fps:g}")
    if args.format == "dat" and not 24 <= args.dat_fps <= 100:
        raise VsynthError(f"--dat-fps must be between 24 and 100 (Moho's range), got {args.dat_fps}")
    opts = Options(fmt=args.format, fps=args.fps, dat_fps=args.dat_fps, preston_blair=args.preston_blair)
    results = run(args.audio, model, Path(args.output), opts, text_dir=args.text_dir, jobs=args.jobs,
                  progress=not args.no_progress)
    failed = 0
    for r in results:
        if "error" in r:
            failed += 1
            print(f"vsynth: error: {r['error']}", file=sys.stderr)
            continue
        notes = "".join(f"; {n}" for n in r["notes"])
        print(f"{r['file']} -> {r['output']} ({r['seconds']:.2f} s, timing from {r['timing']}{notes})")
    done = len(results) - failed
    print(f"lip-synced {done} of {len(results)} files" + (f"; {failed} failed (above)" if failed else ""))
    return 2 if failed else 0


def add_parsers(sub) -> None:
    from reports.lipsync import FORMATS

    p = sub.add_parser("lipsync", help="recordings -> Rhubarb mouth cues, ARKit blendshapes or landmarks",
                       description="Batch lip-sync: each recording is timed (its transcript from --text-dir, "
                                   "or phone recognition) and mapped by a trained system; tsv/json/xml/dat are "
                                   "Rhubarb Lip Sync's formats, csv/blendshapes/livelinkface per-frame ARKit weights "
                                   "(livelinkface: Live Link Face's CSV), "
                                   "landmarks the lip and jaw points in image coordinates.")
    p.add_argument("audio", nargs="+", help="recordings (wav, mp3, mp4, ... anything ffmpeg reads)")
    p.add_argument("--format", required=True, choices=list(FORMATS))
    p.add_argument("-o", "--output", required=True, help="output folder (or, for one recording, the file)")
    p.add_argument("--text-dir", help="folder of transcripts STEM.txt (a recording without one is recognised)")
    p.add_argument("--model", type=Path, help="trained system folder (default: the shipped AUDIO_DNN learnt from GRID s1, "
                                                 "which maps the sound itself)")
    p.add_argument("--fps", type=float, help="frame rate of csv/blendshapes/livelinkface/landmarks, interpolated (default the "
                                              "model's; livelinkface: a whole number, 30 if the model's is not)")
    p.add_argument("--dat-fps", type=float, default=24.0, help="frame rate of .dat files (24-100, default 24)")
    p.add_argument("--preston-blair", action="store_true", help=".dat shape names MBP, etc, E, AI, O, U, FV, L, rest")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_lipsync)
