"""Lip-sync's runtime (reports.lipsync.runtime): a model folder read into NumPy objects predicts (and, for
``vsynth say``, draws) what its estimators predict, bit for bit, and ``rhubarb``, ``vsynth lipsync``,
``--live`` and ``vsynth say`` import neither scikit-learn nor torch nor pandas."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, SPEECH_WAV, SPOKEN

from common.errors import ModelFileError
from reports.lipsync.defaults import SOUND_DIR, TEXT_DIR
from reports.lipsync.runtime import RuntimeSystem
from reports.lipsync.timing import time_sound
from reports.model_folder import TrainedSystem


@pytest.mark.parametrize("folder, text", [(SOUND_DIR, None), (TEXT_DIR, SPOKEN)])
def test_the_runtime_predicts_what_the_estimators_predict(folder, text, speech):
    runtime, trained = RuntimeSystem.load(folder), TrainedSystem.load(folder)
    assert (runtime.name, runtime.needs_audio, runtime.needs_phones) == \
        (trained.name, trained.needs_audio, trained.needs_phones)
    utt = time_sound(speech, runtime, text, "speech.wav").utterance
    track = runtime.predict([utt])[0]
    _same(track, trained.predict([utt])[0])
    assert np.array_equal(runtime.aam.inverse_transform([track])[0], trained.aam.inverse_transform([track])[0])
    assert np.array_equal(runtime.aam.shapes_in_image(track), trained.aam.shapes_in_image(track))


def test_a_folder_the_runtime_cannot_run_is_refused_by_name(tiny_model, small_aam, tmp_path):
    """A phoneme DNN runs (its features and mapper have NumPy halves); an LSTM is refused by name, and the
    folder's own checks come first."""
    from reports.model_folder import FORMAT, FORMAT_VERSION, write_folder
    from reports.systems import estimator

    dnn = RuntimeSystem.load(tiny_model)
    assert dnn.needs_phones and not dnn.needs_audio
    _same(dnn.predict([_utterance()])[0], TrainedSystem.load(tiny_model).predict([_utterance()])[0])
    info = {"format": FORMAT, "format_version": FORMAT_VERSION, "system": "LSTM_PH", "preset": "fast",
            "corpus": "vs16", "fps": 25.0, "train_seconds": 0.0}
    write_folder(tmp_path / "lstm", estimator("LSTM_PH"), small_aam, info)
    with pytest.raises(ModelFileError, match="LSTMRegressor has no lip-sync runtime.*TrainedSystem.load"):
        RuntimeSystem.load(tmp_path / "lstm")
    (tmp_path / "lstm" / "aam.npz").unlink()
    with pytest.raises(ModelFileError, match="missing aam.npz"):
        RuntimeSystem.load(tmp_path / "lstm")


def _same(runtime, estimator):
    """Bit for bit where the estimator predicts with NumPy too (torch not imported in this process); to float32
    rounding where it predicts through torch."""
    if "torch" in sys.modules:
        assert np.allclose(runtime, estimator, rtol=0, atol=1e-5 * np.abs(estimator).max())
    else:
        assert np.array_equal(runtime, estimator)


def _utterance():
    from common.text.frontend import FrontEnd

    return FrontEnd(fps=25.0)("Bob made maps for Pam.", id="bob")


def test_the_runtime_says_what_the_trained_system_says(tiny_model, tmp_path):
    """``vsynth say``'s runtime (the model's NumPy halves and the AAM's renderer): the same track and the same
    frames as the trained system's."""
    from common.video import read_video

    runtime, trained = RuntimeSystem.load(tiny_model, render=True), TrainedSystem.load(tiny_model)
    a = runtime.say("Bob made maps.", tmp_path / "runtime.mp4")
    b = trained.say("Bob made maps.", tmp_path / "trained.mp4")
    _same(a["track"], b["track"])
    track = b["track"][:6]
    assert np.array_equal(runtime.aam.render_frames(track), trained.aam.render_frames(track))
    assert np.array_equal(runtime.aam.render(track, scale=2), trained.aam.render(track, scale=2))
    assert read_video(tmp_path / "runtime.mp4").shape == read_video(tmp_path / "trained.mp4").shape


def test_the_shipped_default_of_say_is_the_built_in_speakers_and_runs_without_training(speech):
    from reports.model_folder import SAY_DIR, default_model

    assert default_model() == SAY_DIR
    runtime, trained = RuntimeSystem.load(SAY_DIR, render=True), TrainedSystem.load(SAY_DIR)
    assert (runtime.name, runtime.info["corpus"], runtime.info["preset"]) == ("DNN_PH", "builtin", "fast")
    utt = _utterance()
    _same(runtime.predict([utt])[0], trained.predict([utt])[0])
    assert runtime.aam.colour == trained.aam.colour and runtime.aam.image_size_ == trained.aam.image_size_


PROGRAMS = {
    "rhubarb": ["-q", "-d", str(SPEECH_WAV.with_suffix(".txt")), str(SPEECH_WAV)],
    "say": ["say", "hello world", "-o", "OUT/hello.mp4"],
    "lipsync": ["lipsync", str(SPEECH_WAV), "--format", "json", "-o", "OUT/speech.json", "--no-progress"],
    "live": ["lipsync", "--live", "--realtime", str(SPEECH_WAV), "-q"],
}


@pytest.mark.slow
@pytest.mark.parametrize("what", list(PROGRAMS))
def test_lip_sync_imports_no_training_stack(what, tmp_path):
    """Each command run as its users run it, then the modules it loaded: none of scikit-learn, torch, pandas."""
    args = [a.replace("OUT", str(tmp_path)) for a in PROGRAMS[what]]
    entry = "reports.cli.rhubarb" if what == "rhubarb" else "reports.cli"
    code = (f"import sys; sys.argv = ['x'] + {args!r}; from {entry} import main; rc = main(); "
            f"heavy = sorted(m for m in ('sklearn', 'torch', 'pandas') if m in sys.modules); "
            f"print('HEAVY', heavy, file=sys.stderr); sys.exit(rc)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "HEAVY []" in r.stderr, r.stderr[-500:]
