"""``rhubarb`` / ``vsynth rhubarb``: Rhubarb Lip Sync 1.x's command line. The four integrations' exact
command lines are run against the installed ``rhubarb`` program (a subprocess, as those tools run it) and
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

from common.errors import LipSyncError
from common.lipsync import exporters as lf
from common.lipsync.shapes import SHAPES, clip_cues

SPOKEN = (Path(__file__).parent / "data" / "speech.txt").read_text().strip()     # the committed recording's line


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
    assert values == sorted(values) and values[-1] == 1.0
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
CUES = [(0.0, 0.05, "X"), (0.05, 0.27, "D"), (0.27, 0.31, "C"), (0.31, 0.43, "B"), (0.43, 0.47, "X"),
        (0.47, 0.51, "G"), (0.51, 0.66, "H"), (0.66, 0.92, "X")]
SOUND = r"C:\Users\Daniel\Desktop\av\test & demo.wav"


def test_tsv_layout():
    assert lf.export_cues(CUES, "tsv", sound_file=SOUND, duration=0.92) == (
        "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tG\n0.51\tH\n0.66\tX\n0.92\tX\n")


def test_json_layout():
    assert lf.export_cues(CUES, "json", sound_file=SOUND, duration=0.92) == (
        '{\n'
        '  "metadata": {\n'
        '    "soundFile": "C:\\\\Users\\\\Daniel\\\\Desktop\\\\av\\\\test & demo.wav",\n'
        '    "duration": 0.92\n'
        '  },\n'
        '  "mouthCues": [\n'
        '    { "start": 0.00, "end": 0.05, "value": "X" },\n'
        '    { "start": 0.05, "end": 0.27, "value": "D" },\n'
        '    { "start": 0.27, "end": 0.31, "value": "C" },\n'
        '    { "start": 0.31, "end": 0.43, "value": "B" },\n'
        '    { "start": 0.43, "end": 0.47, "value": "X" },\n'
        '    { "start": 0.47, "end": 0.51, "value": "G" },\n'
        '    { "start": 0.51, "end": 0.66, "value": "H" },\n'
        '    { "start": 0.66, "end": 0.92, "value": "X" }\n'
        '  ]\n'
        '}\n')


def test_xml_layout():
    assert lf.export_cues(CUES[:2], "xml", sound_file=SOUND, duration=0.27) == (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<rhubarbResult>\n'
        '  <metadata>\n'
        '    <soundFile>C:\\Users\\Daniel\\Desktop\\av\\test &amp; demo.wav</soundFile>\n'
        '    <duration>0.27</duration>\n'
        '  </metadata>\n'
        '  <mouthCues>\n'
        '    <mouthCue start="0.00" end="0.05">X</mouthCue>\n'
        '    <mouthCue start="0.05" end="0.27">D</mouthCue>\n'
        '  </mouthCues>\n'
        '</rhubarbResult>\n')


def test_dat_layout():
    # Moho's switch file: frame numbers from 1 at --datFrameRate; Preston Blair's names on request
    assert lf.export_cues(CUES, "dat", duration=0.92) == (
        "MohoSwitch1\n1 X\n2 D\n7 C\n8 B\n11 X\n12 G\n13 H\n16 X\n23 X\n")
    assert lf.export_cues(CUES[:4], "dat", duration=0.43, preston_blair=True) == (
        "MohoSwitch1\n1 rest\n2 AI\n7 E\n8 etc\n11 rest\n")


def test_six_shape_rig_gets_rhubarbs_fallbacks():
    """``--extendedShapes ""``: G -> A, H -> C, X -> A, merged with a neighbour of the same shape; the
    closing line of the TSV is A, as Rhubarb's is without X."""
    assert lf.export_cues(CUES, "tsv", duration=0.92, shapes="") == (
        "0.00\tA\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tA\n0.51\tC\n0.66\tA\n0.92\tA\n")
    only_x = lf.export_cues(CUES, "json", duration=0.92, shapes="X")
    assert {c["value"] for c in json.loads(only_x)["mouthCues"]} == {"X", "D", "C", "B", "A"}
    with pytest.raises(LipSyncError, match="not a valid"):
        lf.export_cues(CUES, "tsv", duration=0.92, shapes="GQ")


def test_cues_end_with_the_sound():
    """The last cue is clipped to the recording's duration (Rhubarb states it in whole centiseconds), and a
    cue that would start after it is dropped."""
    from common.lipsync.recording import sound_duration

    assert sound_duration(47648) == 2.97                        # 2.978 s: truncated, not rounded
    c = clip_cues([(0.0, 1.0, "X"), (1.0, 2.9, "B"), (2.9, 3.0, "X"), (3.0, 3.1, "A")], 2.97)
    assert c[-1] == (2.9, 2.97, "X") and len(c) == 3
