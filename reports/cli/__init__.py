"""The ``vsynth`` command line, one module per command group:

- :mod:`reports.cli.text`: ``frontend``, ``questions``;
- :mod:`reports.cli.corpus`: ``corpus make | import-grid | import | info``;
- :mod:`reports.cli.face`: ``aam build | eval | render``, ``dv fit | stats``;
- :mod:`reports.cli.system`: ``train``, ``evaluate``, ``say``;
- :mod:`reports.cli.lipsync`: ``lipsync``;
- :mod:`reports.cli.rhubarb`: ``rhubarb`` (Rhubarb Lip Sync's own command line; also the ``rhubarb`` program);
- :mod:`reports.cli.experiments`: ``report``, ``gridsearch``;
- :mod:`reports.cli.listen`: ``listen prepare | serve | results``.

Every subcommand has ``--help``. An error the user can cause (bad input, a missing or unwritable file, a
value scikit-learn refuses) is printed as one line, ``vsynth: error: ...``, with exit status 2; warnings are
printed as they happen, ``vsynth: warning: ...``; Ctrl-C stops with status 130 and SIGTERM with 143, both
cleaning up as they go (temporary files removed). Nothing is written unless the command succeeds (files go
through a temporary name and a rename). A closed output pipe (``vsynth frontend ... | head -1``) ends the
command quietly with status 0, as Unix tools do.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings

from common.errors import VsynthError, missing_extra
from common.files import Cache

from . import corpus, experiments, face, lipsync, listen, system, text


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vsynth", description="Visual speech synthesis: text to lip motion.")
    sub = p.add_subparsers(dest="command", required=True)
    for group in (text, corpus, face, system, lipsync, experiments, listen):
        group.add_parsers(sub)
    sub.add_parser("rhubarb", help="Rhubarb Lip Sync's command line (rhubarb [options] AUDIO; see 'vsynth rhubarb "
                                   "--help')", add_help=False)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"vsynth: warning: {message}", file=sys.stderr, flush=True)


def _from_library(exc: BaseException) -> str | None:
    """The library (sklearn, torch, numpy, scipy) a ValueError comes from, if it comes from one."""
    tb = exc.__traceback__
    last = None
    while tb is not None:
        last = tb.tb_frame.f_globals.get("__name__", "")
        tb = tb.tb_next
    for lib in ("sklearn", "torch", "numpy", "scipy", "pandas", "joblib"):
        if last and (last == lib or last.startswith(lib + ".")):
            return lib
    return None


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process is, so that what cleans up after Ctrl-C cleans up after it too."""


def _terminate(signum, frame):
    raise Terminated()


def _quiet_stdout() -> None:
    """After a broken pipe: send what is left of stdout nowhere, so the interpreter's final flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["rhubarb"]:                 # Rhubarb's own command line, parsed as Rhubarb parses it
        from . import rhubarb

        return rhubarb.main(argv[1:], prog="vsynth rhubarb")
    parser = build_parser()
    args = parser.parse_args(argv)
    args.cache = Cache.from_env()        # the command line's cache: $VSYNTH_CACHE, else the user cache folder
    try:
        previous_term = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:                  # not the main thread (an embedding application): leave signals alone
        previous_term = None
    fps = getattr(args, "fps", None)
    if fps is not None and not fps > 0:                  # zero, negative or NaN
        parser.error(f"--fps must be positive, got {args.fps}")
    old = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            return args.func(args)
    except VsynthError as exc:
        print(f"vsynth: error: {exc}", file=sys.stderr)
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except ModuleNotFoundError as exc:
        hint = missing_extra(exc)
        if hint is None:
            raise
        print(f"vsynth: error: {hint}", file=sys.stderr)
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"vsynth: error: {where}{exc.strerror or exc}; check the path and its permissions", file=sys.stderr)
    except ValueError as exc:
        lib = _from_library(exc)
        if lib is None:
            raise
        print(f"vsynth: error: {lib} refused the input ({exc}); check the command's values (--help)",
              file=sys.stderr)
    except KeyboardInterrupt as exc:
        print(f"vsynth: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}; what was complete is kept "
              f"(files are written whole or not at all)", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    finally:
        warnings.showwarning = old
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    return 2


if __name__ == "__main__":
    sys.exit(main())
