"""What one call of ``rhubarb`` costs, as an animation tool makes it (a new process per line of dialog):
CPU seconds (user + system, the child's) and wall seconds per call, with and without the dialog file, the
wait for the first ``--machineReadable`` event, and the speed on a 60 s recording::

    python bench/rhubarb_speed.py [RECORDING.wav TRANSCRIPT.txt] [--runs 5]

By default the committed recording (``tests/data/speech.wav``, 4.1 s of espeak-ng's voice) and its line; the
60 s recording is it repeated. Medians over ``--runs`` calls.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _call(args) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime, wall


def _first_event(exe, wav) -> float:
    t0 = time.perf_counter()
    with subprocess.Popen([exe, "--machineReadable", str(wav)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True) as p:
        p.stderr.readline()
        first = time.perf_counter() - t0
        p.stderr.read()
    return first


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("wav", nargs="?", default=str(ROOT / "tests" / "data" / "speech.wav"))
    ap.add_argument("text", nargs="?", default=str(ROOT / "tests" / "data" / "speech.txt"))
    ap.add_argument("--runs", type=int, default=5)
    a = ap.parse_args(argv)
    from common.audio import read_audio, write_wav

    exe = str(Path(sys.executable).parent / "rhubarb")
    samples = read_audio(a.wav)
    seconds = len(samples) / 16000
    for label, extra in (("without the dialog", []), ("with the dialog", ["-d", a.text])):
        runs = [_call([exe, "-q", *extra, a.wav]) for _ in range(a.runs)]
        cpu, wall = np.median([r[0] for r in runs]), np.median([r[1] for r in runs])
        print(f"rhubarb -q {label}, {seconds:.1f} s recording: {cpu:.2f} s CPU, {wall:.2f} s wall (median of {a.runs})")
    firsts = [_first_event(exe, a.wav) for _ in range(a.runs)]
    print(f"first --machineReadable event after {np.median(firsts):.3f} s (median of {a.runs})")
    with tempfile.TemporaryDirectory() as d:
        long = Path(d) / "minute.wav"
        reps = int(np.ceil(60 / seconds))
        write_wav(long, np.tile(samples, reps)[: 60 * 16000], 16000)
        cpu, wall = _call([exe, "-q", str(long)])
        print(f"rhubarb -q without the dialog on 60 s: {cpu:.2f} s CPU, {wall:.2f} s wall: {60 / wall:.0f}x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
