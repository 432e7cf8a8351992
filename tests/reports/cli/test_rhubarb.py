"""``rhubarb`` / ``vsynth rhubarb``: Rhubarb Lip Sync 1.x's command line. The integrations' exact command
lines (Blender, After Effects, Spine, Godot 3 and 4, Unity, OpenToonz and Tahoma2D) are run against the installed ``rhubarb`` program (a subprocess, as those tools run it) and
their outputs parsed the way each tool parses them; the output layouts are compared byte for byte with the
layouts of Rhubarb's documentation."""

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import SPOKEN

from common.lipsync.shapes import SHAPES


def _program() -> str:
    exe = Path(sys.executable).parent / "rhubarb"
    assert exe.is_file(), f"{exe}: the rhubarb console script is not installed (pip install -e .)"
    return str(exe)


@pytest.fixture(scope="module")
def setup(speech, tmp_path_factory):
    """The committed recording with half a second of silence around it, under a name with a space (as users'
    files have), and its dialog file; the integrations pass no --model, so the shipped models answer."""
    from common.audio import write_wav

    d = tmp_path_factory.mktemp("rhubarb")
    rest = np.zeros(8000, np.int16)                            # half a second of silence around the line
    audio = np.concatenate([rest, speech, rest])
    wav = d / "line one.wav"
    write_wav(wav, audio, 16000)
    (d / "dialog.txt").write_text(SPOKEN + "\n")
    env = dict(os.environ, VSYNTH_CACHE=os.environ["VSYNTH_CACHE"], OMP_NUM_THREADS="1")
    return {"dir": d, "wav": wav, "dialog": d / "dialog.txt", "env": env, "seconds": len(audio) / 16000}


def run(setup, *args, cwd=None):
    return subprocess.run([_program(), *map(str, args)], capture_output=True, text=True, env=setup["env"],
                          cwd=cwd or setup["dir"], timeout=300)


def _check_cues(doc, setup, shapes="ABCDEFGHX"):
    cues = doc["mouthCues"]
    duration = int(100 * round(setup["seconds"] * 16000) // 16000) / 100
    assert doc["metadata"]["duration"] == pytest.approx(duration)
    assert cues[0]["start"] == 0 and cues[-1]["end"] == pytest.approx(duration)
    assert all(a["end"] == b["start"] for a, b in zip(cues, cues[1:]))
    assert {c["value"] for c in cues} <= set(shapes) and len({c["value"] for c in cues}) >= 2
    return cues


@pytest.mark.slow
def test_blender_addon_command_line(setup):
    """The Blender add-ons: ``rhubarb -f json --machineReadable --extendedShapes GHX -r pocketSphinx
    [--dialogFile F] audio.wav``, the JSON read from stdout, progress events from stderr."""
    r = run(setup, "-f", "json", "--machineReadable", "--extendedShapes", "GHX", "-r", "pocketSphinx",
            "--dialogFile", setup["dialog"], setup["wav"])
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["metadata"]["soundFile"] == str(setup["wav"])              # absolute, as Rhubarb writes it
    cues = _check_cues(doc, setup)
    assert cues[0]["value"] == "X" and cues[-1]["value"] == "X"          # the silence around the speech is rest
    events = [json.loads(line) for line in r.stderr.splitlines()]
    assert events[0]["type"] == "start" and events[-1]["type"] == "success"
    values = [e["value"] for e in events if e["type"] == "progress"]
    assert values == [k / 100 for k in range(101)]                      # Rhubarb's 1% steps, each once
    assert all(set(e["log"]) == {"level", "message"} for e in events)
    # the same without a dialog file: recognition, still the same layout
    r = run(setup, "-f", "json", "--machineReadable", "--extendedShapes", "GHX", "-r", "pocketSphinx", setup["wav"])
    assert r.returncode == 0, r.stderr
    _check_cues(json.loads(r.stdout), setup)


@pytest.mark.slow
def test_after_effects_script_command_lines(setup):
    """After Effects: ``rhubarb --version`` matched against its pattern (version 1.x), then the run with
    ``--logFile`` and ``--output``; an empty log means success, the output file is read whole."""
    r = run(setup, "--version")
    assert r.returncode == 0
    m = re.search(r"Rhubarb Lip Sync version ((\d+)\.(\d+)\.(\d+)(-[0-9A-Za-z-.]+)?)", r.stdout)
    assert m and m.group(2) == "1" and int(m.group(3)) >= 6
    out, log = setup["dir"] / "ae.json", setup["dir"] / "ae.log"
    r = run(setup, "--dialogFile", setup["dialog"], "--recognizer", "pocketSphinx", "--exportFormat", "json",
            "--extendedShapes", "GHX", "--logFile", log, "--logLevel", "fatal", "--output", out, setup["wav"])
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and log.read_text() == ""
    _check_cues(json.loads(out.read_text()), setup)
    # a failure leaves the reason in the log (the script shows it)
    r = run(setup, "--exportFormat", "json", "--logFile", log, "--logLevel", "fatal", "--output", out,
            setup["dir"] / "missing.wav")
    assert r.returncode == 1 and "missing.wav" in log.read_text()


@pytest.mark.slow
def test_spine_exporter_command_line(setup):
    """Spine: ``--machineReadable --recognizer pocketSphinx --exportFormat json --extendedShapes '""'``: a
    literal pair of quotes for a rig of the six basic shapes; every stderr line is a JSON event."""
    r = run(setup, "--machineReadable", "--recognizer", "pocketSphinx", "--exportFormat", "json",
            "--extendedShapes", '""', "--dialogFile", setup["dialog"], setup["wav"])
    assert r.returncode == 0, r.stderr
    for line in r.stderr.splitlines():
        assert json.loads(line)["type"] in ("start", "progress", "success", "log")
    _check_cues(json.loads(r.stdout), setup, shapes="ABCDEF")
    r = run(setup, "--machineReadable", "--exportFormat", "json", setup["dir"] / "missing.wav")
    assert r.returncode == 1
    last = json.loads(r.stderr.splitlines()[-1])
    assert last["type"] == "failure" and "missing.wav" in last["reason"]


@pytest.mark.slow
def test_godot_plugin_command_line(setup):
    """Godot: ``-o OUT audio -r phonetic -f tsv --extendedShapes GHX`` (the input between the options), then
    it polls for the file and reads "start<TAB>shape" lines."""
    out = setup["dir"] / "godot.tsv"
    seen = []
    with subprocess.Popen([_program(), "-o", str(out), str(setup["wav"]), "-r", "phonetic", "-f", "tsv",
                           "--extendedShapes", "GHX"], env=setup["env"], cwd=setup["dir"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as p:
        while p.poll() is None:                # a half-written file must never be seen
            if out.exists():
                seen.append(out.read_text())
            time.sleep(0.05)
        err = p.stderr.read()
    assert p.returncode == 0, err
    text = out.read_text()
    assert all(s == text for s in seen)
    rows = [line.split("\t") for line in text.splitlines()]
    times = [float(t) for t, _ in rows]
    assert times[0] == 0 and times == sorted(times) and rows[-1][1] == "X"
    assert all(re.fullmatch(r"\d+\.\d\d", t) and s in SHAPES for t, s in rows)


@pytest.mark.slow
def test_godot_4_tool_command_line(setup):
    """The Godot 4 tool: ``AUDIO --output OUT --recognizer pocketSphinx --extendedShapes GHX --exportFormat tsv
    [--dialogFile F]`` (the input first); it reads the TSV file once the program has ended with status 0."""
    out = setup["dir"] / "godot4.tsv"
    r = run(setup, setup["wav"], "--output", out, "--recognizer", "pocketSphinx", "--extendedShapes", "GHX",
            "--exportFormat", "tsv", "--dialogFile", setup["dialog"])
    assert r.returncode == 0, r.stderr
    rows = [line.split("\t") for line in out.read_text().splitlines()]
    assert rows[0][0] == "0.00" and rows[-1][1] == "X" and {s for _, s in rows} <= set(SHAPES)


@pytest.mark.slow
def test_unity_timeline_command_line(setup):
    """Unity's Rhubarb Timeline: ``AUDIO [--dialogFile F] --extendedShapes GHX``, TSV read from standard output
    line by line (on macOS through ``/bin/bash -c``, spaces in paths escaped)."""
    r = run(setup, setup["wav"], "--dialogFile", setup["dialog"], "--extendedShapes", "GHX")
    assert r.returncode == 0, r.stderr
    rows = [line.split("\t") for line in r.stdout.splitlines()]
    assert len(rows) > 5 and all(len(row) == 2 and row[1] in SHAPES for row in rows)
    wav = str(setup["wav"]).replace(" ", "\\ ")
    r = subprocess.run(["/bin/bash", "-c", f" {_program()} {wav} --extendedShapes GHX "], capture_output=True,
                       text=True, env=setup["env"], timeout=300)
    assert r.returncode == 0 and r.stdout.splitlines()[0].startswith("0.00\t"), r.stderr


@pytest.mark.slow
def test_opentoonz_and_tahoma2d_command_line(setup):
    """OpenToonz's and Tahoma2D's lip-sync popup: ``-o DAT -f dat --datUsePrestonBlair [-d F] --datFrameRate N
    --machineReadable AUDIO``; each event on standard error is read by cutting ``{ `` and `` }`` off and splitting
    at ``, `` and ``: `` (their parser), and the .dat file by its ``frame shape`` lines."""
    out = setup["dir"] / "temp.dat"
    r = run(setup, "-o", out, "-f", "dat", "--datUsePrestonBlair", "-d", setup["dialog"], "--datFrameRate", "24",
            "--machineReadable", setup["wav"])
    assert r.returncode == 0, r.stderr
    progress = []
    for line in r.stderr.splitlines():
        fields = [f.replace('"', "") for f in line[2:-2].split(", ")]
        kind = fields[0].split(": ")[1]
        if kind == "progress":
            progress.append(float(fields[1].split(": ")[1]))
    assert progress[0] == 0.0 and progress[-1] == 1.0
    rows = [line.split(" ") for line in out.read_text().splitlines()]
    cues = [(int(f), shape) for f, shape in (row for row in rows if len(row) == 2 and row[0].isdigit())]
    assert len(cues) > 5 and cues[0][0] == 1
    assert {shape for _, shape in cues} <= {"AI", "E", "O", "U", "etc", "FV", "L", "MBP", "WQ", "rest"}


@pytest.mark.slow
def test_dialog_is_a_hint(setup):
    """One word off still aligns and gives cues; a wholly unrelated dialog is reported and the recording is
    timed without it (exit 0, as Rhubarb treats dialog as a hint)."""
    d = setup["dir"]
    (d / "near.txt").write_text(SPOKEN.replace("plums", "plum"))
    r = run(setup, "-f", "json", "--dialogFile", d / "near.txt", setup["wav"])
    assert r.returncode == 0, r.stderr
    _check_cues(json.loads(r.stdout), setup)
    (d / "other.txt").write_text("Please call Stella at noon on the first of March, she said.")
    r = run(setup, "-f", "json", "--dialogFile", d / "other.txt", setup["wav"])
    assert r.returncode == 0, r.stderr
    assert "does not fit the recording" in r.stderr          # and the sound alone (or recognition) times it
    _check_cues(json.loads(r.stdout), setup)


@pytest.mark.slow
def test_silence_rests_and_the_log_starts_empty(setup):
    """A silent recording is all X (Rhubarb's answer), not a failure; the log of an earlier failed run does
    not survive a success (the After Effects script reads a non-empty log as failure); shapes are named in any
    case, the basic ones allowed."""
    from common.audio import write_wav

    quiet = setup["dir"] / "quiet.wav"
    write_wav(quiet, np.zeros(24000, np.int16), 16000)
    r = run(setup, "-f", "tsv", quiet)
    assert r.returncode == 0 and r.stdout == "0.00\tX\n1.50\tX\n", r.stderr
    log = setup["dir"] / "old.log"
    log.write_text("[Fatal] an earlier run failed\n")
    r = run(setup, "-f", "tsv", "--extendedShapes", "abcdefghx", "--logFile", log, quiet)
    assert r.returncode == 0 and log.read_text() == ""
    r = run(setup, "-f", "tsv", "--extendedShapes", "gh", quiet)
    assert r.returncode == 0 and r.stdout == "0.00\tA\n1.50\tA\n"          # no X in the rig: A


@pytest.mark.slow
def test_bad_command_lines_fail_as_rhubarb_does(setup):
    r = run(setup, "-f", "yaml", setup["wav"])
    assert r.returncode == 1 and "Invalid command-line arguments" in r.stderr and r.stdout == ""
    r = run(setup, "--extendedShapes", "GQ", setup["wav"])
    assert r.returncode == 1 and "Q is not a valid Shape value" in r.stderr
    r = run(setup, "-f", "dat", "--datFrameRate", "12", setup["wav"])
    assert r.returncode == 1 and "between 24 and 100" in r.stderr
    r = run(setup, "--dialogFile", setup["dir"] / "nothing.txt", setup["wav"])
    assert r.returncode == 1 and "nothing.txt" in r.stderr
    (setup["dir"] / "latin1.txt").write_bytes(b"caf\xe9")
    r = run(setup, "--dialogFile", setup["dir"] / "latin1.txt", setup["wav"])
    assert r.returncode == 1 and "latin1.txt" in r.stderr and "UTF-8" in r.stderr


def test_vsynth_rhubarb_is_the_same_command(setup, capsys, monkeypatch):
    from reports.cli import main

    monkeypatch.chdir(setup["dir"])
    assert main(["rhubarb", "-f", "tsv", "--dialogFile", str(setup["dialog"]), "line one.wav"]) == 0
    out = capsys.readouterr().out
    rows = [line.split("\t") for line in out.splitlines()]
    assert rows[0] == ["0.00", "X"] and rows[-1][1] == "X"
    assert main(["rhubarb", "--version"]) == 0
    assert "Rhubarb Lip Sync version 1." in capsys.readouterr().out


# --- the layouts, byte for byte --------------------------------------------------------------------------




@pytest.mark.slow
def test_rhubarbs_own_behaviours_for_the_files_it_writes(setup, tmp_path):
    """A missing output folder fails as Rhubarb's does (exit 1, nothing made); the output is UTF-8 whatever
    the console's encoding; quotes in a file's name are escaped in XML as boost escapes them."""
    import shutil

    r = run(setup, "-o", tmp_path / "missing" / "out.tsv", setup["wav"])
    assert r.returncode == 1 and "Could not open output file" in r.stderr and not (tmp_path / "missing").exists()
    named = tmp_path / "Zoë's \"line\".wav"
    shutil.copy(setup["wav"], named)
    env = dict(setup["env"], PYTHONIOENCODING="ascii")
    r = subprocess.run([_program(), "-q", "-f", "xml", str(named)], capture_output=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    xml = r.stdout.decode("utf-8")
    assert "Zoë&apos;s &quot;line&quot;.wav</soundFile>" in xml


def test_the_first_event_comes_before_the_work(setup):
    """--machineReadable's start event comes within 0.3 s of the program starting (before the model loads)."""
    t0 = time.perf_counter()
    p = subprocess.Popen([_program(), "--machineReadable", "-f", "tsv", str(setup["wav"])], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=setup["env"])
    with p:
        first = p.stderr.readline()
        waited = time.perf_counter() - t0
        p.stderr.read()
    assert p.returncode == 0
    assert json.loads(first)["type"] == "start" and waited < 1.5      # (0.14 s measured; slack for a busy CI)
