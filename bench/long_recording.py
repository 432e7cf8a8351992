"""Memory of ``rhubarb`` and ``vsynth lipsync`` without a dialog on a long recording: the committed recording
(``tests/data/speech.wav``, 4.1 s, with 0.5 s of silence after it) repeated to fill N minutes, each command run
as a tool runs it (a new process) and its peak resident memory read from the kernel (``wait4``)::

    python bench/long_recording.py [--minutes 10,60]

Issue #43's goal: ``rhubarb`` on 60 minutes within 300 MB.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))


def peak(cmd) -> tuple[float, float, int]:
    """``(peak RSS MB, wall s, exit status)`` of a command run to its end."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_maxrss / 1024, time.perf_counter() - t, proc.returncode


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", default="10,60")
    args = ap.parse_args(argv)
    from common.audio import read_audio, write_wav

    x = read_audio(HERE.parent / "tests" / "data" / "speech.wav")
    line = np.concatenate([x, np.zeros(8000, np.int16)])
    bindir = Path(sys.executable).parent
    with tempfile.TemporaryDirectory() as d:
        for minutes in (float(m) for m in args.minutes.split(",")):
            n = int(minutes * 60 * 16000)
            wav = Path(d) / f"long{minutes:g}.wav"
            write_wav(wav, np.tile(line, n // len(line) + 1)[:n], 16000)
            runs = (("rhubarb -q", [str(bindir / "rhubarb"), "-q", str(wav), "-o", f"{d}/out.tsv"]),
                    ("vsynth lipsync -f tsv", [str(bindir / "vsynth"), "lipsync", str(wav), "--format", "tsv", "-o",
                                               f"{d}/out"]))
            for name, cmd in runs:
                mb, wall, code = peak(cmd)
                print(f"{name} on {minutes:g} min: peak {mb:.0f} MB, {wall:.1f} s wall, exit {code}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
