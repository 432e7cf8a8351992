"""The lip-sync command: ``vsynth lipsync AUDIO... --format ... -o OUT`` (see :mod:`reports.lipsync`)."""

from __future__ import annotations

import sys
from pathlib import Path

from common.errors import VsynthError


def cmd_lipsync(args) -> int:
    from reports.lipsync import Options, run
    from reports.model_folder import default_lipsync_model

    if args.live or args.realtime:
        return cmd_live(args)
    if not args.audio:
        raise VsynthError("give at least one recording to lip-sync (or --live for a microphone or stdin)")
    if args.format is None or args.output is None:
        raise VsynthError("batch lip-sync needs --format and -o/--output (live lip-sync, --live, writes JSON lines "
                          "to stdout)")
    model = args.model
    if model is None:
        default_lipsync_model(lambda m: print(m, flush=True), args.cache)    # made here (and said) if it has to be
    elif not (Path(model) / "system.json").is_file():
        raise VsynthError(f"{model}: no trained system there; train one (vsynth train DNN_PH --corpus CORPUS -o DIR)")
    if args.format == "livelinkface" and args.fps is not None and not float(args.fps).is_integer():
        raise VsynthError(f"--format livelinkface takes a whole frame rate (30 or 60, as the app records), got "
                          f"--fps {args.fps:g}")
    if args.format == "dat" and not 24 <= args.dat_fps <= 100:
        raise VsynthError(f"--dat-fps must be between 24 and 100 (Moho's range), got {args.dat_fps}")
    opts = Options(fmt=args.format, fps=args.fps, dat_fps=args.dat_fps, preston_blair=args.preston_blair)
    results = run(args.audio, model, Path(args.output), opts, text_dir=args.text_dir, jobs=args.jobs,
                  progress=not args.no_progress, cache=args.cache)
    failed = 0
    for r in results:
        if "error" in r:
            failed += 1
            print(f"vsynth: error: {r['error']}", file=sys.stderr)
            continue
        notes = "".join(f"; {n}" for n in r["notes"])
        print(f"{r['file']} -> {r['output']} ({r['seconds']:.2f} s, {r['system']}, timing from {r['timing']}{notes})")
    done = len(results) - failed
    print(f"lip-synced {done} of {len(results)} files" + (f"; {failed} failed (above)" if failed else ""))
    return 2 if failed else 0


def cmd_live(args) -> int:
    """``vsynth lipsync --live [-]`` / ``--realtime FILE``: frames as JSON lines on stdout (see reports.live)."""
    from reports import live_io
    from reports.live import LiveLipSync
    from reports.model_folder import TrainedSystem, default_live_model

    if args.format not in (None, "jsonl"):
        raise VsynthError(f"--live writes JSON lines (one frame each); --format {args.format} is for batch files")
    if args.audio and (args.audio != ["-"] or args.realtime):
        raise VsynthError("--live reads the microphone, or stdin with '-', or a file at real speed with "
                          "--realtime FILE: one of them")
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)       # one row at a time: BLAS threads would only spin (a quarter more CPU, measured)
    model = args.model or default_live_model()
    system = TrainedSystem.load(model)
    live = LiveLipSync(system, shapes=args.extended_shapes, lips=bool(args.serve) or args.lips)
    chunk = max(1, int(round(args.chunk_ms * 16)))
    info = {"system": system.name, "model": str(model), "fps": system.fps, "lookahead_frames": live.lookahead,
            "lookahead_s": round(live.lookahead_s, 4), "chunk_s": chunk / 16000, "shapes": "ABCDEF" + args.extended_shapes}
    log = (lambda m: None) if args.quiet else (lambda m: print(f"vsynth: {m}", file=sys.stderr, flush=True))
    outputs = [_stdout_frames]
    server = vmc = None
    if args.serve:
        host, port = live_io.parse_host_port(args.serve)
        try:
            server = live_io.FrameServer(info, host, port)
        except OSError as exc:
            raise VsynthError(f"--serve {args.serve}: cannot listen there ({exc.strerror or exc})") from None
        outputs.append(server.send)
        log(f"the mouth is drawn at {server.url} (frames as a WebSocket at ws://{host}:{server.port}/stream)")
    if args.vmc:
        vmc = live_io.VMCSender(*live_io.parse_host_port(args.vmc))
        outputs.append(vmc.send)
    if args.realtime:
        chunks = live_io.from_file_realtime(args.realtime, chunk)
        what = f"{args.realtime} at real speed"
    elif args.audio:
        chunks = live_io.from_stream(sys.stdin.buffer, chunk)
        what = "stdin (WAV, or raw 16 kHz 16-bit mono PCM)"
    else:
        chunks = live_io.from_microphone(chunk, args.input_device)
        what = "the microphone"
    log(f"live lip-sync of {what} with {system.name} ({system.fps:g} fps), lookahead {1000 * live.lookahead_s:.0f} ms "
        f"({live.lookahead} frames), chunks of {1000 * chunk / 16000:.0f} ms; Ctrl-C stops")
    try:
        done = live_io.run_stream(live, chunks, outputs)
    finally:
        if server is not None:
            server.close()
        if vmc is not None:
            vmc.close()
    log(f"{done['frames']} frames from {done['seconds']:.2f} s of audio; stopped by {done['ended']}")
    return 0


def _stdout_frames(frame):
    from reports.live_io import Stopped, json_line

    from . import _quiet_stdout

    try:
        sys.stdout.write(json_line(frame) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        _quiet_stdout()                    # no second error at exit
        raise Stopped() from None


def add_parsers(sub) -> None:
    from reports.lipsync import FORMATS

    p = sub.add_parser("lipsync", help="recordings -> Rhubarb mouth cues, ARKit blendshapes or landmarks",
                       description="Batch lip-sync: each recording is timed (its transcript from --text-dir, "
                                   "or phone recognition) and mapped by a trained system; tsv/json/xml/dat are "
                                   "Rhubarb Lip Sync's formats, csv/blendshapes/livelinkface per-frame ARKit weights "
                                   "(livelinkface: Live Link Face's CSV), "
                                   "landmarks the lip and jaw points in image coordinates.")
    p.add_argument("audio", nargs="*", help="recordings (wav, mp3, mp4, ... anything ffmpeg reads); with --live, '-' "
                                             "reads stdin")
    p.add_argument("--format", choices=list(FORMATS) + ["jsonl"], help="batch: the output format (required); "
                                                                        "--live: jsonl, its only one")
    p.add_argument("-o", "--output", help="output folder (or, for one recording, the file); batch only")
    p.add_argument("--text-dir", help="folder of transcripts STEM.txt (a recording without one is recognised)")
    p.add_argument("--model", type=Path, help="trained system folder (default: the shipped models learnt from GRID s1: "
                                                 "AUDIO_PH_DNN for a recording with a transcript, AUDIO_DNN_LA2 on the "
                                                 "sound alone for one without, and live)")
    p.add_argument("--fps", type=float, help="frame rate of csv/blendshapes/livelinkface/landmarks, interpolated (default the "
                                              "model's; livelinkface: a whole number, 30 if the model's is not)")
    p.add_argument("--dat-fps", type=float, default=24.0, help="frame rate of .dat files (24-100, default 24)")
    p.add_argument("--preston-blair", action="store_true", help=".dat shape names MBP, etc, E, AI, O, U, FV, L, rest")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--no-progress", action="store_true")
    live = p.add_argument_group("live", "--live: frames as they become final, as JSON lines on stdout (see "
                                        "reports/live.py); from the microphone, stdin ('-') or --realtime FILE")
    live.add_argument("--live", action="store_true", help="lip-sync a live stream (default source: the microphone)")
    live.add_argument("--realtime", metavar="FILE", help="a recording played at real speed as the live input")
    live.add_argument("--serve", metavar="[HOST:]PORT", help="serve a page that draws the mouth and the frames as a "
                                                          "WebSocket (/stream) there")
    live.add_argument("--vmc", metavar="[HOST:]PORT", help="send VMC-protocol blendshape messages (OSC/UDP) there, "
                                                        "e.g. 39539 for VSeeFace")
    live.add_argument("--chunk-ms", type=float, default=20.0, help="audio block, ms (default 20)")
    live.add_argument("--input-device", help="sounddevice's input device (name or number; default the system's)")
    live.add_argument("--extended-shapes", default="GHX", help="the extended shapes the rig has (default GHX)")
    live.add_argument("--lips", action="store_true", help="JSON lines carry the lip points too (always with --serve)")
    live.add_argument("-q", "--quiet", action="store_true", help="no messages on stderr")
    p.set_defaults(func=cmd_lipsync)
