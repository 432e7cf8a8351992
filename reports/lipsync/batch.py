"""``vsynth lipsync``: recordings -> mouth cues, blendshape weights or landmarks (the formats of
:mod:`reports.lipsync.outputs`), many files at once.

Per file: the audio is read (any format ffmpeg reads, resampled to 16 kHz mono, which is said:
:func:`common.lipsync.recording.read_speech`), timed (:mod:`reports.lipsync.timing`: forced alignment to its
transcript when ``--text-dir`` has ``STEM.txt``, else from the sound; a transcript that does not fit is a hint,
as Rhubarb's dialog: said in the file's notes, and the sound times the file), mapped to a track by the
system for it (:mod:`reports.lipsync.defaults`: chosen once by the command, loaded once per worker) and
written in the chosen format.

Files are processed by ``jobs`` worker processes, each loading the models once; one failing file is reported
(one line naming it) and the others are still written.

A folder ``-o`` must be new, empty, or one this command wrote before: its :data:`MANIFEST` lists the files
it wrote, and only those are ever replaced (a file of the same name that vsynth did not write is refused
before any work).
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import as_completed
from pathlib import Path

from tqdm import tqdm

from common.audio import RATE
from common.errors import VsynthError
from common.files import atomic_write_text, claim_output_dir, writable
from common.lipsync.recording import read_speech, sound_duration
from common.workers import process_pool
from reports.lipsync.defaults import Choice, choose
from reports.lipsync.options import FORMATS, Options
from reports.lipsync.outputs import output_text
from reports.lipsync.timing import time_with_hint

MANIFEST = ".vsynth-lipsync.json"


def _manifest(folder: Path) -> dict | None:
    try:
        m = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError, UnicodeDecodeError):
        return None
    return m if isinstance(m, dict) and isinstance(m.get("files"), list) else None


def _claim_folder(out: Path, targets) -> dict:
    """Refuse, before any work, a folder ``out`` that holds files vsynth did not write, or a target among
    them; returns the folder's manifest (empty for a new folder)."""
    claim_output_dir(out, lambda p: _manifest(p) is not None, "a folder of lip-sync outputs")
    manifest = _manifest(out) or {"format": "vsynth-lipsync", "files": []}
    ours = set(manifest["files"])
    for t in targets:
        if t.exists() and t.name not in ours:
            raise VsynthError(f"{t}: exists and was not written by vsynth lipsync; remove it or choose another -o")
    return manifest


def absolute(path) -> str:
    """The path as Rhubarb writes ``soundFile``: made absolute, not normalised."""
    p = str(path)
    return p if os.path.isabs(p) else os.path.join(os.getcwd(), p)


_worker = {}


def _init(choice: Choice):
    _worker["systems"] = choice.load()


def _transcript(path) -> str | None:
    """The text of a transcript file (None if there is none), refused with its name if it cannot be read."""
    if path is None or not Path(path).is_file():
        return None
    try:
        return Path(path).read_text(encoding="utf-8").strip()
    except UnicodeDecodeError as exc:
        raise VsynthError(f"{path}: the transcript is not UTF-8 text (byte {exc.start})") from None


def process(path, out_path, text, opts: Options, system=None) -> dict:
    """One recording -> one output file; returns what was done (or raises :class:`VsynthError`). ``text``
    is the transcript, or a :class:`~pathlib.Path` of one (read here, so a bad one fails only this file);
    ``system`` the system to use, else the worker's: the one for recordings with a transcript when there is
    one (:meth:`reports.lipsync.defaults.LipSyncSystems.for_transcript`)."""
    where = str(path)
    t0 = time.perf_counter()
    if isinstance(text, Path):
        text = _transcript(text)
    samples, notes = read_speech(path, where)
    system, timed = time_with_hint(samples, _worker.get("systems"), text, where, notes.append, given=system,
                                   id=Path(path).stem)
    track = system.animate(timed.utterance)
    atomic_write_text(out_path, output_text(system, track, timed, opts, sound_file=absolute(path),
                                            sound_seconds=sound_duration(len(samples))))
    return {"file": where, "output": str(out_path), "timing": timed.how, "notes": notes,
            "seconds": len(samples) / RATE, "wall": time.perf_counter() - t0, "system": system.name}


def _safe(args):
    path, out_path, text, opts = args
    try:
        return process(path, out_path, text, opts)
    except VsynthError as exc:
        return {"file": str(path), "error": str(exc)}
    except OSError as exc:
        return {"file": str(path), "error": f"{path}: {exc.strerror or exc}"}
    except Exception as exc:      # one file's failure must not stop the batch: reported, the others go on
        return {"file": str(path), "error": f"{path}: failed ({type(exc).__name__}: {exc})"}


def run(paths, choice, out, opts: Options, text_dir=None, jobs: int = 1, progress: bool = True):
    """Lip-sync every file of ``paths`` with the systems of ``choice`` (a :class:`~reports.lipsync.defaults.Choice`,
    or a model folder, or None for the defaults: :func:`reports.lipsync.defaults.choose`) (see the module
    docstring); returns one result dict per file (with ``error`` for those that failed), in input order.
    ``opts`` are checked here (:meth:`~reports.lipsync.options.Options.checked`) before any work."""
    opts = opts.checked()
    if not isinstance(choice, Choice):
        choice = choose(choice)
    if opts.fmt not in FORMATS:
        raise VsynthError(f"--format must be one of {', '.join(FORMATS)} for files, got {opts.fmt!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise VsynthError(f"--jobs must be at least 1, got {jobs}")
    paths = [Path(p) for p in paths]
    if not paths:
        raise VsynthError("give at least one recording to lip-sync")
    out = Path(out)
    if text_dir is not None and not Path(text_dir).is_dir():
        raise VsynthError(f"--text-dir {text_dir}: no such folder")
    single = len(paths) == 1 and out.suffix.lower() == FORMATS[opts.fmt]
    tasks, seen = [], {}
    for p in paths:
        target = out if single else out / (p.stem + FORMATS[opts.fmt])
        if target in seen:
            raise VsynthError(f"{seen[target]} and {p} would both be written to {target} (outputs and "
                              f"transcripts are named by the file's stem): lip-sync them into different folders")
        seen[target] = p
        text = None if text_dir is None else Path(text_dir) / f"{p.stem}.txt"
        tasks.append((p, target, text, opts))
    if single:
        if out.is_dir():
            raise VsynthError(f"{out}: is a folder; give a file name for one recording's output, or a folder name "
                              f"without the {FORMATS[opts.fmt]} suffix")
        writable(out)
    else:
        manifest = _claim_folder(out, [t[1] for t in tasks])
        # listed before any is written, so that an interrupted batch's files are still known as ours
        manifest["files"] = sorted(set(manifest["files"]) | {t[1].name for t in tasks})
        atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    bar = tqdm(total=len(tasks), desc="lip-sync", unit="file", disable=not progress or None)
    results = [None] * len(tasks)
    if jobs == 1:
        _init(choice)
        for k, t in enumerate(tasks):
            results[k] = _safe(t)
            bar.update()
    else:
        with process_pool(jobs, initializer=_init, initargs=(choice,)) as pool:
            futures = {pool.submit(_safe, t): k for k, t in enumerate(tasks)}
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                bar.update()
    bar.close()
    return results
