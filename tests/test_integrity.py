"""Nothing lost, nothing stale: one test per probe of the reliability issue (output folders, caches keyed by
content, checkpoints, bad input). The study's integrity is tested in test_listen.py."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from common.errors import ModelFileError, VsynthError
from reports.cli import main

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-c", "import sys; from reports.cli import main; sys.exit(main(sys.argv[1:]))"]
TINY = dict(hidden=16, n_layers=1, max_epochs=1, batch_size=128)
QUIET = {"log": lambda *a: None}


def _foreign(tmp_path) -> Path:
    d = tmp_path / "thesis"
    d.mkdir()
    (d / "thesis.tex").write_text("\\documentclass{article}")
    return d


@pytest.fixture(scope="module")
def trained(tiny_model):
    return tiny_model                     # the session's tiny DNN_PH (conftest.TINY); copied where it is changed


def test_train_into_a_folder_of_someone_elses_files_is_refused_and_keeps_them(small_corpus, tmp_path, capsys):
    d = _foreign(tmp_path)
    assert main(["train", "DNN_PH", "--corpus", str(small_corpus.root), "-o", str(d), "--set", "max_epochs=1"]) == 2
    err = capsys.readouterr().err
    assert f"{d}: the folder holds files vsynth did not write (thesis.tex)" in err and ".tmp" not in err
    assert sorted(p.name for p in d.iterdir()) == ["thesis.tex"]


@pytest.mark.slow
def test_retraining_into_a_model_folder_replaces_only_our_files(trained, small_corpus, tmp_path):
    import shutil

    from reports.model_folder import TrainedSystem, train

    d = tmp_path / "m"
    shutil.copytree(trained, d)
    (d / "notes.txt").write_text("mine")
    train("DNN_PH", small_corpus, "fast", d, **QUIET, **TINY)
    assert (d / "notes.txt").read_text() == "mine" and TrainedSystem.load(d).name == "DNN_PH"
    # a folder caught half-replaced (its model from another training) is refused, not used with mixed parts
    other = tmp_path / "other"
    train("FEAT_A", small_corpus, "fast", other, **QUIET, **TINY)
    shutil.copy(other / "model.npz", d / "model.npz")
    with pytest.raises(ModelFileError, match="model.npz is not the file system.json was written with"):
        TrainedSystem.load(d)


@pytest.mark.parametrize("content", ["[1, 2]", '{"format": "vsynth-system", "format_version": 2, "system": "DNN_PH", '
                                     '"fps": ' + "9" * 5000 + "}", "[" * 50000, '{"format": "vsynth-system", '
                                     '"format_version": 2, "system": "DNN_PH", "preset": "fast", "corpus": "x", '
                                     '"fps": 1e999, "train_seconds": 1}'])
def test_crafted_system_json_is_one_clear_error(trained, tmp_path, content, capsys):
    import shutil

    d = tmp_path / "m"
    shutil.copytree(trained, d)
    (d / "system.json").write_text(content)
    assert main(["evaluate", str(d)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vsynth: error: ") and err.count("\n") == 1 and "system.json" in err


def test_report_into_a_foreign_folder_is_refused_before_any_training(small_corpus, tmp_path, isolated_cache):
    from reports.experiments.report import Report

    d = _foreign(tmp_path)
    with pytest.raises(VsynthError, match="thesis: the folder holds files vsynth did not write"):
        Report(small_corpus, "fast", d, log=lambda *a: None, progress=False).run(["table7"], figures=[])
    assert sorted(p.name for p in d.iterdir()) == ["thesis.tex"]
    assert not (isolated_cache / "models" / "report").exists()          # nothing was trained


def test_lipsync_into_a_foreign_folder_or_over_a_foreign_file_is_refused(trained, tmp_path):
    from common.audio import write_wav
    from reports.lipsync.batch import MANIFEST, run
    from reports.lipsync.options import Options

    wav = tmp_path / "take1.wav"
    t = np.arange(16000) / 16000
    write_wav(wav, 0.5 * np.sin(2 * np.pi * 200 * t), 16000)
    with pytest.raises(VsynthError, match="thesis: the folder holds files vsynth did not write"):
        run([wav], trained, _foreign(tmp_path), Options("tsv"), progress=False)
    out = tmp_path / "cues"
    out.mkdir()
    run([wav], trained, out, Options("tsv"), progress=False)          # an empty folder becomes ours
    assert json.loads((out / MANIFEST).read_text())["files"] == ["take1.tsv"]
    (out / "take2.tsv").write_text("someone else's cues")
    wav2 = tmp_path / "take2.wav"
    write_wav(wav2, 0.5 * np.sin(2 * np.pi * 300 * t), 16000)
    with pytest.raises(VsynthError, match="take2.tsv: exists and was not written by vsynth lipsync"):
        run([wav, wav2], trained, out, Options("tsv"), progress=False)
    assert (out / "take2.tsv").read_text() == "someone else's cues"


def test_a_corpus_changed_in_place_is_projected_again(small_corpus, tmp_path):
    """Same path, same corpus.json: a changed landmark file changes the corpus's key, so its cached AAM and
    tracks are not reused."""
    import shutil

    from common.corpus import load_corpus
    from common.corpus.cache import corpus_key

    root = tmp_path / "c"
    shutil.copytree(small_corpus.root, root)
    before = corpus_key(load_corpus(root))
    assert corpus_key(load_corpus(root)) == before                      # stable while nothing changes
    uid = load_corpus(root).split("train")[0]
    path = root / "utterances" / uid / "landmarks.npy"
    lm = np.load(path)
    time.sleep(0.01)
    np.save(path, lm + 0.25)
    assert corpus_key(load_corpus(root)) != before


@pytest.mark.slow
def test_an_interrupted_write_leaves_nothing_behind_on_sigterm(tmp_path):
    """SIGTERM cleans up as Ctrl-C does: the corpus writer's half-written utterance is removed, the command
    says so and exits 143."""
    out = tmp_path / "vs"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "VSYNTH_CACHE": str(tmp_path / "cache")}
    proc = subprocess.Popen(CLI + ["corpus", "make", "builtin", str(out), "--n", "400", "--jobs", "1"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "utterances").is_dir():
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()[-500:]
    assert "vsynth: terminated" in err.decode()
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly_with_status_0():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    text = " ".join(["Steve collects rare and novel coins."] * 40)
    import shlex

    cmd = " ".join(shlex.quote(a) for a in CLI + ["frontend", text]) + " | head -1"
    res = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], env=env, capture_output=True, timeout=120)
    assert res.returncode == 0 and res.stderr == b"", res.stderr
    assert res.stdout.startswith(b"utterance")


def test_text_on_stdin_that_is_not_utf8_is_refused_with_the_byte(monkeypatch, capsys):
    import io

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO("caf\u00e9 au lait".encode("latin-1"))))
    assert main(["frontend", "-"]) == 2
    assert "standard input is not UTF-8 text (byte 0xe9 at offset 3)" in capsys.readouterr().err


def test_nan_audio_is_refused(tmp_path):
    from scipy.io import wavfile

    from common.lipsync.recording import read_speech

    x = np.full(16000, np.nan, dtype=np.float32)
    wavfile.write(tmp_path / "nan.wav", 16000, x)
    with pytest.raises(VsynthError, match="nan.wav: the audio holds NaN or infinite samples"):
        read_speech(tmp_path / "nan.wav")


def test_say_checks_its_outputs_and_its_length_before_any_work(tmp_path, capsys):
    (tmp_path / "out.mp4").mkdir()
    assert main(["say", "Hello.", "-o", str(tmp_path / "out.mp4"), "--silent", "--model", str(tmp_path / "none")]) == 2
    assert "out.mp4: is a folder" in capsys.readouterr().err
    long_text = "word " * 3001
    assert main(["say", long_text, "-o", str(tmp_path / "a.mp4"), "--silent", "--model", str(tmp_path / "none")]) == 2
    assert "at most 3000" in capsys.readouterr().err


@pytest.mark.parametrize("umask,mode", [(0o077, "0o600"), (0o022, "0o644")])
def test_files_keep_the_umask(tmp_path, umask, mode):
    from common.files import atomic_write_text

    old = os.umask(umask)
    try:
        atomic_write_text(tmp_path / "f.txt", "x")
    finally:
        os.umask(old)
    assert oct(os.stat(tmp_path / "f.txt").st_mode & 0o777) == mode


def test_a_training_killed_before_its_model_was_written_can_be_run_again(small_corpus, tmp_path):
    """The folder of a killed training holds only its checkpoints: it is vsynth's, so training there again is
    allowed (and resumes only when asked); a checkpoints folder holding anything else is not."""
    from reports.model_folder import claim

    out = tmp_path / "m"
    (out / "checkpoints").mkdir(parents=True)
    (out / "checkpoints" / "checkpoint-578ff74a5dfc5b5b4256e1ba.pt").write_bytes(b"x")
    (out / "checkpoints" / ".checkpoint-578ff74a5dfc5b5b4256e1ba.pt.k2j3h4.tmp.pt").write_bytes(b"x")
    assert claim(out) == out
    (out / "checkpoints" / "notes.txt").write_text("mine")
    with pytest.raises(VsynthError, match="files vsynth did not write"):
        claim(out)


def test_a_signal_during_a_held_block_lands_after_it():
    """common.files.signals_held: a SIGTERM while a temporary is being named (or a folder swapped) is delivered
    when the block ends, so the writer's cleanup always knows the temporary's name."""
    from common.files import signals_held

    steps = []

    def raise_it(signum, frame):
        raise RuntimeError("delivered")

    previous = signal.signal(signal.SIGTERM, raise_it)
    try:
        with pytest.raises(RuntimeError, match="delivered"):
            with signals_held():
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):        # bytecode enough for a handler to have run
                    steps.append(1)
                steps.append("done")
        assert steps[-1] == "done"
    finally:
        signal.signal(signal.SIGTERM, previous)
