"""``rhubarb`` (and ``vsynth rhubarb``): Rhubarb Lip Sync 1.x's command line, answered by vsynth.

The tools animators use run the ``rhubarb`` program and read what it prints; none reads a file of its own
choosing. This command takes the same arguments and writes the same outputs, so pointing such a tool at it
(or putting it first on ``PATH`` as ``rhubarb``) is all a switch takes::

    rhubarb [options] <input file>

==============================  ===========================================================================
``-o``, ``--output FILE``       where the result goes (default: standard output); written whole, then
                                renamed, so a tool polling for the file never reads half of it
``-f``, ``--exportFormat F``    ``tsv`` (default), ``json``, ``xml`` or ``dat``, Rhubarb's layouts byte for byte
``-d``, ``--dialogFile FILE``   the recording's text, as a hint: the sound is aligned to it; where it does
                                not fit (another text), the phones are recognised instead and a note says so
``-r``, ``--recognizer R``      ``pocketSphinx`` (default) or ``phonetic``: both mean vsynth's own timing of
                                speech without a transcript
``--extendedShapes S``          the extended shapes the rig has (default ``GHX``; ``""`` for none): others
                                take Rhubarb's fallbacks G -> A, H -> C, X -> A
``--datFrameRate N``            ``.dat`` frame rate (24-100, default 24); ``--datUsePrestonBlair`` its names
``--machineReadable``           Rhubarb's JSON events on standard error, one per line: ``start``,
                                ``progress``, ``success`` / ``failure``
``-q``, ``--quiet``             nothing on standard error but errors (wins over ``--machineReadable``)
``--logFile F``                 a log: empty after a success, ``[Fatal] reason`` after a failure
``--logLevel``, ``--consoleLevel``, ``--threads``  accepted and not needed (vsynth logs only failures and runs
                                one file on one thread)
``--version``                   ``Rhubarb Lip Sync version 1.13.0-vsynth.<version>``: the Rhubarb release whose
                                command line and formats this follows, marked as vsynth's
``--model DIR``                 vsynth's own: the lip-sync model folder (default: vsynth's default model)
==============================  ===========================================================================

The input may be any recording ffmpeg reads (Rhubarb's ``.wav`` and ``.ogg`` among them). Exit status 0 on
success, 1 on failure, as Rhubarb's. Tested with the exact command lines of the Blender add-ons, the After
Effects script, Spine's exporter and the Godot plug-in (``tests/test_rhubarb.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from common.errors import VsynthError, missing_extra
from reports.lipsync.options import CUE_FORMATS, Options

RHUBARB_VERSION = "1.13.0"
FORMATS = CUE_FORMATS
RHUBARB_NAMES = {"fmt": "--exportFormat", "dat_fps": "--datFrameRate", "shapes": "--extendedShapes"}
"""Rhubarb's names of the options :meth:`reports.lipsync.options.Options.checked` checks."""
RECOGNIZERS = ("pocketsphinx", "phonetic")
LEVELS = ("trace", "debug", "info", "warn", "error", "fatal")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _BadArguments(message)


class _BadArguments(Exception):
    pass


def _choice(values, what):
    def parse(text):
        t = str(text).lower()
        if t not in values:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {what} (one of {', '.join(values)})")
        return t
    return parse


def build_parser(prog: str = "rhubarb") -> argparse.ArgumentParser:
    p = _Parser(prog=prog, add_help=False, description="Rhubarb Lip Sync's command line, answered by vsynth.")
    p.add_argument("input", nargs="?", help="the recording (anything ffmpeg reads)")
    p.add_argument("-o", "--output")
    p.add_argument("-f", "--exportFormat", type=_choice(FORMATS, "export format"), default="tsv")
    p.add_argument("-d", "--dialogFile")
    p.add_argument("-r", "--recognizer", type=_choice(RECOGNIZERS, "recognizer"), default="pocketsphinx")
    p.add_argument("--extendedShapes", default="GHX")
    p.add_argument("--datFrameRate", type=float, default=24.0)
    p.add_argument("--datUsePrestonBlair", action="store_true")
    p.add_argument("--machineReadable", action="store_true")
    p.add_argument("-q", "--quiet", action="store_true")
    p.add_argument("--logFile")
    p.add_argument("--logLevel", type=_choice(LEVELS, "log level"), default="debug")
    p.add_argument("--consoleLevel", type=_choice(LEVELS, "log level"), default="error")
    p.add_argument("--threads", type=int)
    p.add_argument("--version", action="store_true")
    p.add_argument("-h", "--help", action="store_true")
    p.add_argument("--model", type=Path, help="vsynth's lip-sync model folder")
    return p


class Events:
    """What Rhubarb writes on standard error: JSON events (``--machineReadable``), a short note, or nothing."""

    def __init__(self, machine: bool, quiet: bool, stream=None):
        self.machine, self.quiet = machine and not quiet, quiet
        self.stream = stream or sys.stderr
        self.percent = -1

    def _emit(self, event: dict, level: str, message: str) -> None:
        body = ", ".join(f"{json.dumps(k)}: {json.dumps(v) if not isinstance(v, float) else f'{v:.2f}'}"
                         for k, v in event.items())
        log = f'"log": {{ "level": {json.dumps(level)}, "message": {json.dumps(message)} }}'
        print("{ " + body + ", " + log + " }", file=self.stream, flush=True)

    def start(self, path: str) -> None:
        if self.machine:
            self._emit({"type": "start", "file": path}, "Info", f"Application startup. Input file: {path}.")
        elif not self.quiet:
            print(f"Generating lip sync data for {path}.", file=self.stream, flush=True)

    def progress(self, value: float) -> None:
        """Progress up to ``value`` (0-1), in Rhubarb's 1% steps: every percent not yet reported."""
        pct = int(value * 100 + 1e-9)
        if self.machine:
            for step in range(self.percent + 1, pct + 1):
                self._emit({"type": "progress", "value": step / 100}, "Trace", f"Progress: {step}%")
        self.percent = max(self.percent, pct)

    def info(self, message: str) -> None:
        """A routine note: on standard error for people, not among the machine-readable events (Rhubarb logs
        only errors there by default)."""
        if not self.machine and not self.quiet:
            print(f"Note: {message}", file=self.stream, flush=True)

    def note(self, message: str) -> None:
        if self.machine:
            self._emit({"type": "log"}, "Warn", message)
        elif not self.quiet:
            print(f"Note: {message}", file=self.stream, flush=True)

    def success(self) -> None:
        if self.machine:
            self._emit({"type": "success"}, "Info", "Application terminating normally.")
        elif not self.quiet:
            print("Done.", file=self.stream, flush=True)

    def failure(self, reason: str) -> None:
        if self.machine:
            self._emit({"type": "failure", "reason": reason}, "Fatal",
                       f"Application terminating with error: {reason}")
        else:
            print(f"[Fatal] {reason}", file=self.stream, flush=True)


MAX_DIALOG_BYTES = 1_000_000
"""A dialog file longer than this is refused before it is read (an hour of speech is about 60 kB of text)."""


def _dialog(path) -> str:
    p = Path(path)
    if p.is_dir():
        raise VsynthError(f"Error reading file {path}. {path} is a folder: give the dialog's text file.")
    if not p.is_file():
        raise VsynthError(f"Error reading file {path}. File {path} does not exist.")
    size = p.stat().st_size
    if size > MAX_DIALOG_BYTES:
        raise VsynthError(f"Error reading file {path}. It holds {size} bytes; a dialog is the recording's text "
                          f"(an hour of speech is about 60 kB), at most {MAX_DIALOG_BYTES}.")
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise VsynthError(f"Error reading file {path}. File encoding is not ASCII or UTF-8.") from None


def _log(path, level: str, message: str, fresh: bool = False) -> None:
    """Append to the log file (``fresh``: start it empty, as Rhubarb does on every run)."""
    if not path:
        return
    try:
        with open(path, "w" if fresh else "a", encoding="utf-8") as f:
            if message:
                f.write(f"[{time.strftime('%Y-%m-%d %H:%M:%S')}] main [{level}] {message}\n")
    except OSError:
        pass


def lip_sync(args, events: Events) -> str:
    """The output text for the parsed arguments (raises VsynthError with Rhubarb-style reasons)."""
    # the arguments first: a bad one fails before the imports
    opts = Options(fmt=args.exportFormat, dat_fps=args.datFrameRate, preston_blair=args.datUsePrestonBlair,
                   shapes=args.extendedShapes).checked(RHUBARB_NAMES)
    if args.threads is not None and args.threads < 1:
        raise VsynthError("Thread count must be 1 or higher.")
    text = _dialog(args.dialogFile) if args.dialogFile else None
    events.start(args.input)             # before the imports: a tool sees the run begin at once
    events.progress(0.0)

    from common.lipsync.exporters import export_cues
    from common.lipsync.recording import read_speech, silence, sound_duration
    from reports.lipsync.batch import absolute
    from reports.lipsync.defaults import choose
    from reports.lipsync.outputs import output_text
    from reports.lipsync.timing import NoSpeech, time_with_hint

    where = str(args.input)
    try:
        samples, notes = read_speech(args.input, where, quiet_ok=True)
    except VsynthError as exc:
        raise VsynthError(f"Error processing file {args.input}. Could not open sound file {args.input}. {exc}") \
            from None
    for n in notes:
        events.note(f"{where}: {n}")
    events.progress(0.1)
    duration = sound_duration(len(samples))

    def resting(why: str) -> str:            # as Rhubarb: no speech, so the mouth rests throughout
        events.note(f"{where}: {why}: the mouth rests throughout")
        return export_cues([(0.0, duration, "X")], opts.fmt, sound_file=absolute(args.input), duration=duration,
                           dat_fps=opts.dat_fps, preston_blair=opts.preston_blair, shapes=opts.shapes)

    why = silence(samples)
    if why is not None:
        return resting(f"no speech in the recording ({why})")
    systems = choose(args.model).load()
    try:
        system, timed = time_with_hint(samples, systems, text if text and text.strip() else None, where,
                                       events.note, what="dialog", id=Path(args.input).stem)
    except NoSpeech:
        return resting("no speech found in the recording")
    events.info(f"{where}: timing from {timed.how}")
    events.progress(0.6)
    track = system.animate(timed.utterance)
    events.progress(0.9)
    return output_text(system, track, timed, opts, sound_file=absolute(args.input), sound_seconds=duration)


def main(argv=None, prog: str = "rhubarb") -> int:
    """Rhubarb's command line; exit status 0 or 1 as Rhubarb's (a closed standard output ends quietly with 0,
    an interrupt or SIGTERM is a failure, 1)."""
    import signal
    import warnings

    from . import Terminated, _quiet_stdout, _terminate

    try:
        previous_term = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:                  # not the main thread: leave signals alone
        previous_term = None
    started = []                        # the run's Events, once it has them
    if hasattr(sys.stderr, "reconfigure"):       # a console that cannot show a file's name still gets the rest
        sys.stderr.reconfigure(errors="backslashreplace")
    old_show = warnings.showwarning
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            return _main(argv, prog, started.append)
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except KeyboardInterrupt as exc:
        why = "terminated" if isinstance(exc, Terminated) else "interrupted"
        (started[-1] if started else Events(False, False)).failure(why)
        return 1
    finally:
        warnings.showwarning = old_show
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)


def _information(args, parser) -> None:
    """--version or --help, as Rhubarb prints them."""
    if args.version:
        from importlib.metadata import PackageNotFoundError, version

        try:
            ours = version("vsynth")
        except PackageNotFoundError:
            ours = "dev"
        print(f"\nRhubarb Lip Sync version {RHUBARB_VERSION}-vsynth.{ours}\n")
    else:
        print("\n" + parser.format_help() + "\n" + (__doc__ or ""))


def _check_output(args) -> None:
    """``-o``'s file, refused before any work if it cannot be written there, naming the user's path."""
    if not args.output:
        return
    out = Path(args.output)
    why = None
    if out.is_dir():
        why = "it is a folder: give the file to write, e.g. FOLDER/cues.tsv"
    elif not out.resolve().parent.is_dir():
        why = f"its folder {out.resolve().parent} does not exist"
    elif not os.access(out.resolve().parent, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
        why = "it cannot be written there (permissions): choose another path"
    if why:
        raise VsynthError(f"Error processing file {args.input}. Could not open output file {args.output}: {why}.")


def _write(output, text: str) -> None:
    """The cues to the output file (atomically) or to standard output; a failure names ``output``."""
    if output:
        from common.files import atomic_write_text

        try:
            atomic_write_text(output, text)
        except OSError as exc:
            raise VsynthError(f"Could not write output file {output}: {exc.strerror or exc}.") from None
    else:                       # UTF-8 whatever the console's encoding, as Rhubarb writes it
        sys.stdout.flush()
        sys.stdout.buffer.write(text.encode("utf-8"))
        sys.stdout.buffer.flush()


def _reason(exc: Exception, input_path) -> str:
    """A failure's one-line reason, naming the file."""
    if isinstance(exc, VsynthError):
        return str(exc)
    if isinstance(exc, ModuleNotFoundError) and missing_extra(exc):
        return f"{input_path}: {missing_extra(exc)}"
    if isinstance(exc, OSError):
        return f"{exc.filename or input_path}: {exc.strerror or exc}"
    return f"{input_path}: failed ({type(exc).__name__}: {exc})"


def _main(argv, prog: str, keep_events) -> int:
    import warnings

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(prog)
    try:
        args = parser.parse_args(argv)
    except _BadArguments as exc:
        print(f"Invalid command-line arguments. {exc}\n\nShort usage:\n{parser.format_usage()}\nFor complete usage "
              f"and help, type `{prog} --help`\n", file=sys.stderr)
        return 1
    if args.version or args.help:
        _information(args, parser)
        return 0
    events = Events(args.machineReadable, args.quiet)
    keep_events(events)
    _log(args.logFile, "Info", "", fresh=True)
    # a library's warning is one of our notes (a JSON event with --machineReadable), never a stray line
    warnings.showwarning = lambda message, category, *a, **k: events.note(f"{category.__name__}: {message}")
    if args.input is None:
        events.failure("Invalid command line: no input file.")
        _log(args.logFile, "Fatal", "Application terminating with error: Invalid command line.")
        return 1
    try:
        _check_output(args)
        _write(args.output, lip_sync(args, events))
    except BrokenPipeError:
        raise
    except Exception as exc:  # noqa: BLE001 - Rhubarb's contract: a failure event and exit 1, never a traceback
        reason = _reason(exc, args.input)
        events.failure(reason)
        _log(args.logFile, "Fatal", f"Application terminating with error: {reason}")
        return 1
    _log(args.logFile, "Info", "")           # an empty log: the After Effects script reads a non-empty one as failure
    events.progress(1.0)
    events.success()
    return 0


if __name__ == "__main__":
    sys.exit(main())
