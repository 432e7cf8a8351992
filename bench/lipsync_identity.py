"""Before/after identity of the lip-sync outputs, for refactors that must change nothing a user sees.

Runs the commands animators and tools run on the committed recording (``tests/data/speech.wav``, with and
without its transcript ``tests/data/speech.txt``), each in a fresh process, and prints a sha256 of what
each wrote: ``rhubarb`` in each export format and option that changes its output, ``vsynth lipsync`` in
each format, and ``vsynth lipsync --live -`` (the JSON lines)::

    python bench/lipsync_identity.py [--model-args ...] > hashes.txt

Run it on the code before and after a change (``git worktree add /tmp/before REF``, then
``python /tmp/before/bench/lipsync_identity.py``: each checkout runs its own code) and ``diff`` the outputs.
The recording is copied to one fixed folder and named there by a relative path, so the absolute path Rhubarb
writes (``soundFile``) is the same for both.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WAV = ROOT / "tests" / "data" / "speech.wav"
TEXT = ROOT / "tests" / "data" / "speech.txt"

RHUBARB = {
    "tsv": ["-f", "tsv"], "json": ["-f", "json"], "xml": ["-f", "xml"], "dat": ["-f", "dat"],
    "dat-pb-30": ["-f", "dat", "--datUsePrestonBlair", "--datFrameRate", "30"],
    "tsv-basic": ["-f", "tsv", "--extendedShapes", ""],
}
LIPSYNC = ("tsv", "json", "xml", "dat", "csv", "blendshapes", "livelinkface", "landmarks")


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _run(args, cwd, stdin=None, env=None) -> bytes:
    module, *rest = args                # a package's main() (no __main__ module needed)
    call = f"import sys; from {module} import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", call, *rest], input=stdin, capture_output=True, env=env, cwd=cwd,
                          check=False)
    if done.returncode != 0:
        return f"exit {done.returncode}: {done.stderr.decode(errors='replace').strip()[-200:]}".encode()
    return done.stdout


def main() -> int:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    work = Path(tempfile.gettempdir()) / "vsynth-lipsync-identity"
    shutil.rmtree(work, ignore_errors=True)
    (work / "texts").mkdir(parents=True)
    shutil.copy(WAV, work / "speech.wav")
    shutil.copy(TEXT, work / "texts" / "speech.txt")
    for dialog in (False, True):
        for name, opts in RHUBARB.items():
            args = ["reports.cli.rhubarb", *opts, *(["-d", "texts/speech.txt"] if dialog else []), "speech.wav"]
            print(f"rhubarb {name:12s} dialog={dialog!s:5s} {_digest(_run(args, work, env=env))}", flush=True)
    for dialog in (False, True):
        for fmt in LIPSYNC:
            out = work / f"{fmt}-{dialog}"
            args = ["reports.cli", "lipsync", "speech.wav", "--format", fmt, "-o", out.name, "--no-progress",
                    *(["--text-dir", "texts"] if dialog else [])]
            said = _run(args, work, env=env)
            files = sorted(p for p in out.glob("*") if not p.name.startswith(".")) if out.is_dir() else []
            body = b"".join(p.read_bytes() for p in files) if files else said
            print(f"lipsync {fmt:12s} dialog={dialog!s:5s} {_digest(body)}", flush=True)
    live = _run(["reports.cli", "lipsync", "--live", "-", "-q"], work, stdin=WAV.read_bytes(), env=env)
    frames = live.count(b"\n")
    print(f"live    jsonl        dialog=False {_digest(live)}  ({frames} frames)", flush=True)
    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
