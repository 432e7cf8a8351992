"""Lip-sync for animation: mouth shapes from geometry, Rhubarb's file layouts, ARKit blendshapes, phone
recognition without a transcript, espeak-ng's own timing, and the batch command."""

import json

import numpy as np
import pytest
from conftest import SPOKEN

from common.lipsync.shapes import SHAPES


@pytest.fixture(scope="module")
def model(tiny_model):
    return tiny_model


def test_lipsync_command_on_a_recording(model, speech, tmp_path, capsys):
    """A batch of three files: the committed recording twice (one with its transcript, one without) and a file
    that is not audio, which is reported while the others are written."""
    from common.audio import write_wav
    from reports.cli import main

    for k in (0, 1):
        write_wav(tmp_path / f"s{k}.wav", speech, 16000)
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "s0.txt").write_text(SPOKEN)
    (tmp_path / "junk.wav").write_text("not audio")
    files = [str(tmp_path / n) for n in ("s0.wav", "s1.wav", "junk.wav")]
    out = tmp_path / "out"
    assert main(["lipsync", *files, "--format", "json", "-o", str(out), "--model", str(model),
                 "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 2
    text = capsys.readouterr()
    assert "timing from forced alignment" in text.out and "timing from phone recognition" in text.out
    assert "junk.wav: not an audio file" in text.err and "lip-synced 2 of 3 files" in text.out
    for k in (0, 1):
        doc = json.loads((out / f"s{k}.json").read_text())
        assert doc["mouthCues"][0]["start"] == 0 and {c["value"] for c in doc["mouthCues"]} <= set(SHAPES)
    for fmt, name in (("csv", "b.csv"), ("landmarks", "p.json"), ("dat", "m.dat"), ("livelinkface", "l.csv")):
        assert main(["lipsync", files[1], "--format", fmt, "-o", str(tmp_path / name), "--model", str(model),
                     "--fps", "30", "--no-progress"]) == 0
    assert (tmp_path / "b.csv").read_text().startswith("frame,time,jawOpen")
    pts = json.loads((tmp_path / "p.json").read_text())
    assert pts["layout"]["outer_lip"] == [0, 12] and len(pts["points"][0]) == 34 and pts["image_size"] == [128, 112]
    assert (tmp_path / "m.dat").read_text().startswith("MohoSwitch1\n1 ")
    llf = (tmp_path / "l.csv").read_text().splitlines()
    assert llf[0].startswith("Timecode,BlendShapeCount,EyeBlinkLeft,") and llf[1].startswith("00:00:00:00.000,61,")
    assert llf[2].startswith("00:00:00:01.000,61,")                     # at --fps 30


def test_bad_recordings(model, tmp_path):
    from common.audio import write_wav
    from common.errors import VsynthError
    from common.lipsync.recording import read_speech

    write_wav(tmp_path / "quiet.wav", np.zeros(16000, np.int16), 16000)
    with pytest.raises(VsynthError, match="quiet.wav: the recording is silent"):
        read_speech(tmp_path / "quiet.wav")
    t = np.arange(44100) / 44100
    loud = np.clip(3 * np.sin(2 * np.pi * 220 * t), -1, 1)
    write_wav(tmp_path / "loud.wav", loud, 44100)
    _, notes = read_speech(tmp_path / "loud.wav")
    assert any("resampled from 44100 Hz" in n for n in notes) and any("clipped" in n for n in notes)
    from reports.lipsync.batch import run
    from reports.lipsync.options import Options

    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    for d in ("a", "b"):
        write_wav(tmp_path / d / "x.wav", loud, 44100)
    with pytest.raises(VsynthError, match="would both be written to"):
        run([tmp_path / "a" / "x.wav", tmp_path / "b" / "x.wav"], model, tmp_path / "o", Options("tsv"),
            progress=False)
    with pytest.raises(VsynthError, match="--text-dir .*: no such folder"):
        run([tmp_path / "a" / "x.wav"], model, tmp_path / "o", Options("tsv"), text_dir=tmp_path / "none",
            progress=False)
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "x.txt").write_bytes(b"\xff\xfe bad")
    res = run([tmp_path / "a" / "x.wav"], model, tmp_path / "o", Options("tsv"), text_dir=tmp_path / "t",
              progress=False)
    assert "x.txt: the transcript is not UTF-8 text" in res[0]["error"]


def test_by_default_a_transcript_picks_the_shipped_model_that_reads_it(speech, tmp_path, capsys):
    """No --model: a recording with a transcript goes to AUDIO_PH_DNN (the sound and the aligned phones),
    one without to the model on the sound alone."""
    from common.audio import write_wav
    from reports.cli import main
    from reports.lipsync.build import SHIPPED
    from reports.lipsync.defaults import SOUND_DIR as SHIPPED_DIR
    from reports.lipsync.defaults import TEXT_DIR

    for k in (0, 1):
        write_wav(tmp_path / f"s{k}.wav", speech, 16000)
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "s0.txt").write_text(SPOKEN)
    assert main(["lipsync", str(tmp_path / "s0.wav"), str(tmp_path / "s1.wav"), "--format", "tsv", "-o",
                 str(tmp_path / "out"), "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 0
    lines = {ln.split(" -> ")[0].rsplit("/", 1)[-1]: ln for ln in capsys.readouterr().out.splitlines() if " -> " in ln}
    assert f"{SHIPPED[TEXT_DIR.name]}, timing from forced alignment" in lines["s0.wav"]
    assert f"{SHIPPED[SHIPPED_DIR.name]}, timing from the sound itself" in lines["s1.wav"]
    # a transcript that does not fit is a hint, as Rhubarb's dialog is: said, and the sound times the file
    (tmp_path / "texts" / "s1.txt").write_text("Please call Stella at noon on the first of March, she said.")
    assert main(["lipsync", str(tmp_path / "s1.wav"), "--format", "tsv", "-o", str(tmp_path / "one.tsv"),
                 "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 0
    line = capsys.readouterr().out
    assert "the transcript does not fit the recording" in line and "the sound alone times it" in line
    assert f"{SHIPPED[SHIPPED_DIR.name]}, timing from the sound itself" in line
    assert (tmp_path / "one.tsv").read_text().startswith("0.00\t")




@pytest.mark.slow
def test_two_workers_write_what_one_writes_in_input_order(model, speech, tmp_path):
    """``--jobs 2``: the files are shared out to two worker processes, each loading the model once; every
    output is the same, byte for byte, as one process writes, and the results come back in input order."""
    from common.audio import write_wav
    from reports.lipsync.batch import run
    from reports.lipsync.options import Options

    rng = np.random.default_rng(5)
    files = []
    for k in range(4):                  # the line, louder and quieter, and with a different room around it
        room = np.round(rng.normal(0, 30, 1600 * (k + 1))).astype(np.int16)
        audio = np.concatenate([room, np.clip(speech * (0.5 + 0.3 * k), -32768, 32767).astype(np.int16), room])
        files.append(tmp_path / f"line{k}.wav")
        write_wav(files[-1], audio, 16000)
    one = run(files, model, tmp_path / "one", Options("json"), progress=False)
    two = run(files, model, tmp_path / "two", Options("json"), jobs=2, progress=False)
    assert [r["file"] for r in two] == [str(f) for f in files] and not any("error" in r for r in one + two)
    for f in files:
        assert (tmp_path / "two" / f"{f.stem}.json").read_bytes() == (tmp_path / "one" / f"{f.stem}.json").read_bytes()
