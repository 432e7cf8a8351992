"""The system commands: ``vsynth train``, ``vsynth evaluate`` and ``vsynth say``."""

from __future__ import annotations

from pathlib import Path

from common.audio import RATE
from common.errors import VsynthError


def cmd_train(args) -> int:
    from common.corpus import load_corpus
    from reports.cli.experiments import _device
    from reports.model_folder import claim, train

    if args.seed is not None and args.seed < 0:
        raise VsynthError(f"--seed must be a non-negative integer, got {args.seed}")
    device = _device(args.device)         # refused before anything is written
    overrides = _overrides(args.system, args.preset, args.set or [])
    claim(args.output)
    train(args.system, load_corpus(args.corpus, args.cache), preset=args.preset, out=args.output, device=device,
          seed=args.seed, resume=args.resume, cache=args.cache, **overrides)
    return 0


def _overrides(system: str, preset: str, items: list[str]) -> dict:
    """``--set PARAM=VALUE`` items as parameters of the system's model step (of both stages of a _PRED
    system), checked against the estimator now, before any training."""
    from reports.cli.experiments import _number
    from reports.systems import estimator

    model = estimator(system, preset)
    steps = [model.first, model.second] if hasattr(model, "second") else [model]
    params = set.intersection(*(set(m.steps[-1][1].get_params()) for m in steps))
    kind = type(steps[-1].steps[-1][1]).__name__
    flags = {"device": "--device", "preset": "--preset", "checkpoint_dir": "-o (checkpoints go inside it)"}
    overrides = {}
    for item in items:
        k, sep, v = (x.strip() for x in item.partition("="))
        if not sep or not k or not v:
            raise VsynthError(f"--set takes PARAM=VALUE (e.g. max_epochs=20), got {item!r}")
        if k in flags:
            raise VsynthError(f"--set {k}: use {flags[k]}")
        if k not in params:
            raise VsynthError(f"--set: {k} is not a parameter of {system}'s {kind}; its parameters: "
                              f"{', '.join(sorted(params - set(flags)))}")
        v = _number(v)
        overrides[k] = {"true": True, "false": False, "none": None}.get(v.lower(), v) if isinstance(v, str) else v
    return overrides


def _system_names():
    from reports.systems import SYSTEMS

    return list(SYSTEMS)


def cmd_evaluate(args) -> int:
    from common.corpus import load_corpus
    from common.metrics import format_row
    from reports.model_folder import TrainedSystem

    system = TrainedSystem.load(args.model)
    res = system.evaluate(load_corpus(args.corpus, args.cache), args.split, cache=args.cache)
    print(f"{system.info['system']} ({system.info['preset']}) on {args.corpus} {args.split} "
          f"({len(res['ids'])} utterances): {format_row(res)}")
    return 0


MAX_SAY_WORDS = 3000
"""The longest text ``vsynth say`` takes at once (about 17 minutes of speech): one utterance is synthesised
whole, its features and track held in memory; longer texts are refused with this limit named."""


def _check_output(path, what: str) -> None:
    """An output file the user named: refused now, before any work, if it is a folder or cannot be written."""
    from common.files import writable

    if path is None:
        return
    if Path(path).is_dir():
        raise VsynthError(f"{path}: is a folder; {what} is a file: give a file name (e.g. {Path(path) / 'out.mp4'})")
    writable(path)


def _speaker(model_dir):
    """The system that says it: the folder's runtime where it has one (no scikit-learn or torch to import),
    else the trained system itself (an LSTM, the HSMM)."""
    from reports.lipsync.runtime import NoRuntime, RuntimeSystem

    try:
        return RuntimeSystem.load(model_dir, render=True)
    except NoRuntime:
        from reports.model_folder import TrainedSystem

        return TrainedSystem.load(model_dir)


def cmd_say(args) -> int:
    from common.lipsync.recording import read_speech
    from reports.lipsync.timing import time_speech, time_text
    from reports.model_folder import default_model

    _check_output(args.output, "the video")
    _check_output(args.export, "the export")
    text = args.text_arg or args.text
    if text and len(text.split()) > MAX_SAY_WORDS:
        raise VsynthError(f"the text has {len(text.split())} words; vsynth say takes at most {MAX_SAY_WORDS} at once "
                          f"(about 17 minutes of speech): split it into parts")
    model_dir = args.model if args.model is not None else default_model()
    system = _speaker(model_dir)
    if args.audio:
        samples, notes = read_speech(args.audio)
        for n in notes:
            print(f"{args.audio}: {n}")
        timed = time_speech(samples, system.fps, args.text, str(args.audio), id=Path(args.audio).stem)
        audio = (samples, RATE)
    else:
        if not text:
            raise VsynthError('give the text to say: vsynth say "some text" -o out.mp4')
        timed, audio = time_text(text, system.fps, speak=not args.silent)
    result = system.say(text, args.output, audio=audio, utterance=timed.utterance)
    print(f"wrote {args.output}: {result['frames']} frames ({result['seconds_of_speech']:.2f} s) with "
          f"{system.info['system']}, timing from {timed.how}; real-time factor {result['real_time_factor']:.2f}")
    if args.export:
        _export(args.export, result, system)
    return 0


def _export(path, result, system) -> None:
    from common.files import atomic_write_text

    track = result["track"]
    if str(path).endswith(".csv"):
        head = "frame,time," + ",".join(f"aam{k}" for k in range(track.shape[1]))
        rows = [f"{i},{i / system.fps:.4f}," + ",".join(f"{v:.5g}" for v in row) for i, row in enumerate(track)]
        atomic_write_text(path, head + "\n" + "\n".join(rows) + "\n")
    else:
        from reports.lipsync.options import Options
        from reports.lipsync.outputs import output_text
        from reports.lipsync.system import LipSyncSystem
        from reports.lipsync.timing import Timed

        atomic_write_text(path, output_text(LipSyncSystem(system), track, Timed(result["utterance"], ""),
                                            Options(fmt="landmarks")))
    print(f"exported {path}")


def add_parsers(sub) -> None:
    from reports.systems import PRESETS

    t = sub.add_parser("train", help="train a system of the registry (HMM_PH, DNN_PH, LSTM_PH_DV_PRED, ...)",
                       description="Systems: " + ", ".join(_system_names()) + " (see reports/systems.py).")
    t.add_argument("system")
    t.add_argument("--corpus", default="builtin")
    t.add_argument("--preset", default="fast", choices=PRESETS)
    t.add_argument("-o", "--output", required=True, type=Path, help="model folder")
    t.add_argument("--device", default="auto", help="where the DNN/LSTM mappers train: auto (CUDA, then MPS, "
                   "then the CPU), cpu, cuda, cuda:N, mps")
    t.add_argument("--set", action="append", metavar="PARAM=VALUE",
                   help="a parameter of the system's model step, e.g. max_epochs=20 or patience=5 (repeatable; "
                   "recorded in system.json)")
    t.add_argument("--seed", type=int, help="every random_state of the system (mapper initialisation and data "
                   "order, the DV inventory's k-means); default: the estimators' own (0)")
    t.add_argument("--resume", action="store_true", help="go on from the checkpoint a killed run of this very "
                   "training left in MODEL_DIR/checkpoints (by default a training starts afresh)")
    t.set_defaults(func=cmd_train)
    ev = sub.add_parser("evaluate", help="Corr / NRMSE / GV of a trained system on a corpus split")
    ev.add_argument("model")
    ev.add_argument("--corpus", default="builtin")
    ev.add_argument("--split", default="test", choices=["train", "val", "test", "all"])
    ev.set_defaults(func=cmd_evaluate)
    sy = sub.add_parser("say", help="text (or a recording, with or without its transcript) -> talking face mp4")
    sy.add_argument("text_arg", nargs="?", metavar="TEXT")
    sy.add_argument("-o", "--output", required=True)
    sy.add_argument("--model", type=Path, help="trained system folder (default: fast DNN_PH on builtin)")
    sy.add_argument("--audio", help="a recording to lip-sync (with --text its transcript; without, its phones are "
                                    "recognised)")
    sy.add_argument("--text", help="the transcript of --audio (or the text to say)")
    sy.add_argument("--silent", action="store_true", help="do not synthesise speech even if espeak-ng is installed")
    sy.add_argument("--export", help="also write the AAM track (.csv) or landmarks in image coordinates (.json)")
    sy.set_defaults(func=cmd_say)
