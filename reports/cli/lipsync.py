"""The lip-sync command: ``vsynth lipsync AUDIO... --format ... -o OUT`` (batch: :mod:`reports.lipsync.batch`)
and ``vsynth lipsync --live`` (:mod:`reports.lipsync.live`)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from common.audio import RATE
from common.errors import VsynthError
from reports.lipsync.options import FORMATS, Options

CHUNK_MS = (1.0, 1000.0)
"""The live audio blocks ``--chunk-ms`` may ask for (a microphone delivers 5-100 ms)."""

# The lip-sync implementation is imported by the commands that use it, not here: every command's start-up
# would pay for the models' libraries (rhubarb's and --help's too).


def cmd_lipsync(args) -> int:
    from reports.lipsync import batch, defaults

    if args.live or args.realtime:
        return cmd_live(args)
    if not args.audio:
        raise VsynthError("give at least one recording to lip-sync (or --live for a microphone or stdin)")
    if args.format is None or args.output is None:
        raise VsynthError("batch lip-sync needs --format and -o/--output (live lip-sync, --live, writes JSON lines "
                          "to stdout)")
    opts = Options(fmt=args.format, fps=args.fps, dat_fps=args.dat_fps, preston_blair=args.preston_blair,
                   shapes=args.extended_shapes).checked()
    choice = defaults.choose(args.model)
    results = batch.run(args.audio, choice, Path(args.output), opts, text_dir=args.text_dir, jobs=args.jobs,
                        progress=not args.no_progress)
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


def _check_live(args) -> None:
    """``--live``'s arguments, each refused in one line before any work."""
    if args.format not in (None, "jsonl"):
        raise VsynthError(f"--live writes JSON lines (one frame each); --format {args.format} is for batch files")
    if args.audio and (args.audio != ["-"] or args.realtime):
        raise VsynthError("--live reads the microphone, or stdin with '-', or a file at real speed with "
                          "--realtime FILE: one of them")
    if not (math.isfinite(args.chunk_ms) and CHUNK_MS[0] <= args.chunk_ms <= CHUNK_MS[1]):
        raise VsynthError(f"--chunk-ms must be from {CHUNK_MS[0]:g} to {CHUNK_MS[1]:g} ms (a microphone's block; "
                          f"default 20), got {args.chunk_ms:g}")


def cmd_live(args) -> int:
    """``vsynth lipsync --live [-]`` / ``--realtime FILE``: frames as JSON lines on stdout (see reports.lipsync.live)."""
    from threadpoolctl import threadpool_limits

    from reports.lipsync import defaults, sources
    from reports.lipsync import live as engine
    from reports.lipsync.system import LipSyncSystem

    _check_live(args)
    opts = Options(fmt="jsonl", shapes=args.extended_shapes).checked()
    threadpool_limits(1)       # one row at a time: BLAS threads would only spin (a quarter more CPU, measured)
    model = defaults.live_model(args.model)
    system = LipSyncSystem.load(model)
    live = engine.LiveLipSync(system, shapes=opts.shapes, lips=bool(args.serve) or args.lips)
    chunk = max(1, int(round(args.chunk_ms * RATE / 1000)))
    info = {"system": system.name, "model": str(model), "fps": system.fps, "lookahead_frames": live.lookahead,
            "lookahead_s": round(live.lookahead_s, 4), "chunk_s": chunk / RATE, "shapes": "ABCDEF" + opts.shapes}
    log = (lambda m: None) if args.quiet else (lambda m: print(f"vsynth: {m}", file=sys.stderr, flush=True))
    outputs = [_stdout_frames]
    server = vmc = None
    if args.serve:
        from reports.lipsync.server import FrameServer, parse_host_port

        host, port = parse_host_port(args.serve)
        try:
            server = FrameServer(info, host, port, allow=args.allow_host or ())
        except OSError as exc:
            raise VsynthError(f"--serve {args.serve}: cannot listen there ({exc.strerror or exc})") from None
        outputs.append(server.send)
        if server.host.strip("[]") not in ("127.0.0.1", "::1", "localhost"):
            log(f"warning: serving on {server.host}, reachable from other machines: anyone who reaches the port "
                f"can watch the stream (its Host must still be one of {', '.join(sorted(server.hosts.names))})")
        log(f"the mouth is drawn at {server.url} (frames as a WebSocket at ws://{server.host}:{server.port}/stream)")
    if args.vmc:
        from reports.lipsync.server import parse_host_port
        from reports.lipsync.vmc import VMCSender

        vmc = VMCSender(*parse_host_port(args.vmc))
        outputs.append(vmc.send)
    if args.realtime:
        chunks = sources.from_file_realtime(args.realtime, chunk)
        what = f"{args.realtime} at real speed"
    elif args.audio:
        chunks = sources.from_stream(sys.stdin.buffer, chunk)
        what = "stdin (WAV, or raw 16 kHz 16-bit mono PCM)"
    else:
        chunks = sources.from_microphone(chunk, args.input_device)
        what = "the microphone"
    log(f"live lip-sync of {what} with {system.name} ({system.fps:g} fps), lookahead {1000 * live.lookahead_s:.0f} ms "
        f"({live.lookahead} frames), chunks of {1000 * chunk / RATE:.0f} ms; Ctrl-C stops")
    try:
        done = engine.run_stream(live, chunks, outputs)
    finally:
        if server is not None:
            server.close()
        if vmc is not None:
            vmc.close()
    log(f"{done['frames']} frames from {done['seconds']:.2f} s of audio; stopped by {done['ended']}")
    return 0


def _stdout_frames(frame):
    from reports.lipsync.live import Stopped, json_line

    from . import _quiet_stdout

    try:
        sys.stdout.write(json_line(frame) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        _quiet_stdout()                    # no second error at exit
        raise Stopped() from None


def add_parsers(sub) -> None:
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
    p.add_argument("--extended-shapes", default="GHX", help="the extended shapes the rig has, any of G, H, X (default "
                                                          "GHX; \"\" for none: G -> A, H -> C, X -> A, Rhubarb's "
                                                          "fallbacks)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--no-progress", action="store_true")
    live = p.add_argument_group("live", "--live: frames as they become final, as JSON lines on stdout (see "
                                        "reports/lipsync/live.py); from the microphone, stdin ('-') or --realtime FILE")
    live.add_argument("--live", action="store_true", help="lip-sync a live stream (default source: the microphone)")
    live.add_argument("--realtime", metavar="FILE", help="a recording played at real speed as the live input")
    live.add_argument("--serve", metavar="[HOST:]PORT", help="serve a page that draws the mouth and the frames as a "
                                                          "WebSocket (/stream) there (the live extra: websockets)")
    live.add_argument("--allow-host", action="append", metavar="NAME", help="with --serve: a name more the server "
                      "answers to (e.g. this machine's name on a LAN; repeat for more); it always answers the address "
                      "it is bound to, localhost, 127.0.0.1 and [::1] (see reports/hosts.py)")
    live.add_argument("--vmc", metavar="[HOST:]PORT", help="send VMC-protocol blendshape messages (OSC/UDP) there, "
                                                        "e.g. 39539 for VSeeFace")
    live.add_argument("--chunk-ms", type=float, default=20.0, help="audio block, ms (default 20)")
    live.add_argument("--input-device", help="sounddevice's input device (name or number; default the system's)")
    live.add_argument("--lips", action="store_true", help="JSON lines carry the lip points too (always with --serve)")
    live.add_argument("-q", "--quiet", action="store_true", help="no messages on stderr")
    p.set_defaults(func=cmd_lipsync)
