"""Latency of ``vsynth say`` as a whole process: from process start to the written video.

    python bench/say_latency.py [N_RUNS] [TEXT]

Runs ``vsynth say TEXT -o tmp.mp4`` (default "hello world") N times (default 5), after one run to warm the
disk cache, with the default model (the shipped fast DNN_PH of the built-in speaker), speech from
espeak-ng when it is installed, and prints the wall time of each run and their median, then where the time of one run goes
(imports, loading the model, speech and timing, prediction, rendering and encoding) from ``-X importtime``
and the command's own report. A long text (about 60 s of speech) is run once for its peak memory.
"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LONG = ("Seven strange birds flew over London on a bright yellow morning, and nobody knew why. " * 12).strip()


def _vsynth():
    return [sys.executable, "-c", "import sys; from reports.cli import main; sys.exit(main(sys.argv[1:]))"]


def main(n=5, text="hello world"):
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "x.mp4")
        subprocess.run(_vsynth() + ["say", "warm up", "-o", out], check=True, capture_output=True)
        walls = []
        for _ in range(int(n)):
            t0 = time.perf_counter()
            done = subprocess.run(_vsynth() + ["say", text, "-o", out], capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            if done.returncode:
                print(f"say_latency: vsynth say failed: {done.stderr.strip()[-300:]}")
                return
        print(f"vsynth say {text!r}: median {statistics.median(walls):.2f} s over {len(walls)} runs "
              f"(min {min(walls):.2f}, max {max(walls):.2f}); {done.stdout.strip()}")
        imp = subprocess.run([sys.executable, "-X", "importtime"] + _vsynth()[1:] + ["say", text, "-o", out],
                             capture_output=True, text=True).stderr
        top = {}
        for line in imp.splitlines():
            parts = line.split("|")
            if len(parts) == 3 and parts[1].strip().isdigit():
                name = parts[2].strip()
                if name in ("sklearn", "scipy", "numpy", "torch", "pandas", "pocketsphinx", "PIL"):
                    top[name] = int(parts[1]) / 1e6
        print("  imports (s, cumulative, overlapping): " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(
            top.items(), key=lambda kv: -kv[1])) + ("; torch not imported" if "torch" not in top else ""))
        t0 = time.perf_counter()
        done = subprocess.run(["/usr/bin/time", "-f", "%M"] + _vsynth() + ["say", LONG, "-o", out],
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak = done.stderr.strip().splitlines()[-1] if done.returncode == 0 else "?"
        print(f"  a long text ({len(LONG.split())} words): {wall:.1f} s, peak memory {int(peak) / 1024:.0f} MB; "
              f"{done.stdout.strip()}" if peak != "?" else f"  long text failed: {done.stderr[-300:]}")


if __name__ == "__main__":
    main(*sys.argv[1:])
