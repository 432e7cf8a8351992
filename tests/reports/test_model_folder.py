"""Model folders (vsynth train / evaluate / say), and the trained systems' behaviour on held-out data."""

import json

import numpy as np
import pytest

from common.errors import ModelFileError, VsynthError
from common.speech.timing import utterance_from_audio
from reports.cli import main
from reports.model_folder import TrainedSystem, train

TINY = dict(hidden=16, n_layers=1, max_epochs=2, batch_size=128)
QUIET = {"log": lambda *a: None}


@pytest.fixture(scope="module")
def trained(tiny_model):
    return tiny_model                     # the session's tiny DNN_PH (conftest.TINY); copied where it is changed


def test_train_evaluate_say(trained, small_corpus, tmp_path):
    system = TrainedSystem.load(trained)
    assert system.info["system"] == "DNN_PH" and system.info["epochs"] == 2
    assert sorted(p.name for p in trained.iterdir()) == ["aam.npz", "model.npz", "system.json"]
    res = system.evaluate(small_corpus, "test", log=lambda *a: None)
    assert len(res["ids"]) == len(small_corpus.split("test")) and np.isfinite(res["corr_mean"])
    out = tmp_path / "say.mp4"
    r = system.say("Bob saw five thin moons.", out)
    from common.video import video_info
    info = video_info(out)
    assert info["n_frames"] == r["frames"] and r["real_time_factor"] > 0
    assert (info["width"], info["height"]) == (256, 224)     # the 128x112 built-in frame, doubled


def test_cli_say_and_export(trained, tmp_path, capsys):
    out = tmp_path / "s.mp4"
    assert main(["say", "Hello there.", "-o", str(out), "--model", str(trained), "--silent",
                 "--export", str(tmp_path / "t.csv")]) == 0
    assert "timing from the duration model" in capsys.readouterr().out
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0].startswith("frame,time,aam0") and len(lines) > 10
    assert main(["say", "Hello.", "-o", str(out), "--model", str(trained), "--silent",
                 "--export", str(tmp_path / "l.json")]) == 0
    data = json.loads((tmp_path / "l.json").read_text())      # image coordinates, the layout named
    assert len(data["points"][0]) == 34 and data["layout"]["outer_lip"] == [0, 12] and "pixels" in data["units"]
    assert main(["say", "", "-o", str(out), "--model", str(trained), "--silent"]) == 2
    assert "give the text to say" in capsys.readouterr().err
    assert main(["say", "?!", "-o", str(out), "--model", str(trained), "--silent"]) == 2
    assert "no speakable words" in capsys.readouterr().err


def test_model_dir_errors(trained, tmp_path, capsys):
    import shutil

    with pytest.raises(ModelFileError, match="not a trained system .*missing system.json"):
        TrainedSystem.load(tmp_path)
    old = tmp_path / "old"
    shutil.copytree(trained, old)
    info = json.loads((old / "system.json").read_text())
    (old / "system.json").write_text(json.dumps({**info, "format_version": 1}))
    with pytest.raises(ModelFileError, match="not a model folder of this vsynth; train it again"):
        TrainedSystem.load(old)
    broken = tmp_path / "b"
    shutil.copytree(trained, broken)
    raw = (broken / "model.npz").read_bytes()
    (broken / "model.npz").write_bytes(raw[: len(raw) // 3])
    assert main(["evaluate", str(broken)]) == 2
    assert "truncated" in capsys.readouterr().err
    (broken / "model.npz").unlink()
    with pytest.raises(ModelFileError, match="missing model.npz"):
        TrainedSystem.load(broken)


def test_audio_path_on_grid(trained, grid_dir, tmp_path):
    from common.audio import read_audio
    samples = read_audio(grid_dir / "video" / "bbaf2n.mp4")
    utt, how = utterance_from_audio(samples, "bin blue at f two now", 29.97)
    assert how == "forced alignment" and [w.label for w in utt.words] == "bin blue at f two now".split()
    assert abs(utt.words[0].start / 29.97 - 0.92) < 0.05
    with pytest.raises(VsynthError, match="does the transcript match the audio"):
        utterance_from_audio(samples, "seven strange birds flew over london bridge", 29.97)
    with pytest.raises(VsynthError, match="silent"):
        utterance_from_audio(np.zeros(16000, np.int16), "hello", 29.97)


@pytest.mark.slow
def test_hmm_systems_train_evaluate_say(small_corpus, tmp_path, isolated_cache, capsys):
    """HMM_PH and HMM_DV go through the same train / evaluate / say path as the deep systems."""
    out = train("HMM_PH", small_corpus, "fast", tmp_path / "hmm", **QUIET, n_mono_iter=1, n_tied_iter=1)
    system = TrainedSystem.load(out)
    assert system.info["system"] == "HMM_PH" and len(system.info["leaves"]) == 5
    res = system.evaluate(small_corpus, "test", log=lambda *a: None)
    assert np.isfinite(res["corr_mean"]) and res["corr_mean"] > 0.3
    r = system.say("Bob saw five thin moons.", tmp_path / "say.mp4")
    assert r["track"].shape == (r["frames"], system.aam.dims_["combined"])
    assert main(["evaluate", str(out), "--corpus", str(small_corpus.root)]) == 0
    assert "HMM_PH (fast)" in capsys.readouterr().out
    dv = TrainedSystem.load(train("HMM_DV", small_corpus, "fast", tmp_path / "hmmdv", **QUIET, n_mono_iter=1,
                                  n_tied_iter=1))
    assert dv.needs_reference
    assert np.isfinite(dv.evaluate(small_corpus, "test", log=lambda *a: None)["corr_mean"])
    with pytest.raises(VsynthError, match="dynamic-viseme labels read from video"):
        dv.say("Hello.", tmp_path / "x.mp4")
    with pytest.raises(VsynthError, match="utterance vs0001: no reference track"):
        dv.predict([small_corpus.utterance("vs0001")])


@pytest.mark.slow
def test_pred_system_chains_its_stages(small_corpus, tmp_path, isolated_cache):
    """DNN_PH_DV_PRED: DNN_PH synthesises, the synthesised track is labelled with DVs, DNN_PH_DV runs on
    them; it can therefore speak text, which DNN_PH_DV alone cannot."""
    from common.corpus.cache import corpus_data

    pred = TrainedSystem.load(train("DNN_PH_DV_PRED", small_corpus, "fast", tmp_path / "pred", **QUIET, **TINY))
    model = pred.model
    X, _ = corpus_data(small_corpus, "test", pred.aam, log=lambda *a: None)
    synth = model.first_.predict(X)
    chained = model.second_.predict([u.with_reference(t) for u, t in zip(X, synth)])
    for a, b in zip(pred.predict(X), chained):
        np.testing.assert_array_equal(a, b)
    assert pred.info["stages"][0]["epochs"] == 2
    assert np.isfinite(pred.evaluate(small_corpus, "test", log=lambda *a: None)["corr_mean"])
    assert pred.say("Bob saw five thin moons.", tmp_path / "p.mp4")["frames"] > 10


@pytest.mark.slow
def test_trained_systems_beat_the_mean_track(small_corpus, isolated_cache):
    """A DNN, an LSTM and the HSMM, trained on the 12 training utterances of the small corpus, each predict
    the 4 held-out utterances (val and test) with less error than the training mean does (mean squared error
    on the first 5 AAM dimensions; measured: DNN 0.69, LSTM 0.88, HSMM 0.65 of the mean track's)."""
    from common.corpus.cache import corpus_data
    from reports.systems import estimator

    X, y = corpus_data(small_corpus, "train", log=lambda *a: None)
    held = [corpus_data(small_corpus, s, log=lambda *a: None) for s in ("val", "test")]
    Xh, yh = held[0][0] + held[1][0], held[0][1] + held[1][1]
    mean = np.concatenate(y).mean(0)

    def mse(pred):
        return np.mean([((p - t)[:, :5] ** 2).mean() for p, t in zip(pred, yh)])
    baseline = mse([np.tile(mean, (len(t), 1)) for t in yh])
    for name, kw in (("DNN_PH", dict(hidden=64, n_layers=2, max_epochs=15)),
                     ("LSTM_PH", dict(hidden=64, context=64, max_epochs=20, patience=20, learning_rate=5e-3)),
                     ("HMM_PH", dict(n_mono_iter=1, n_tied_iter=1))):
        err = mse(estimator(name, "fast", **kw).fit(X, y).predict(Xh))
        assert err < 0.95 * baseline, (name, err, baseline)


def test_device_choice_reaches_the_mappers_and_bad_devices_are_refused(small_corpus, tmp_path, capsys):
    import torch

    from reports.systems import estimator

    assert estimator("LSTM_PH_DV_PRED", device="cpu").second.named_steps["model"].device == "cpu"
    assert estimator("DNN_PH").named_steps["model"].device == "auto"
    assert "device" not in estimator("HMM_PH", device="cpu").named_steps["model"].get_params()
    out = train("DNN_PH", small_corpus, "fast", tmp_path / "m", device="cpu", **QUIET, **TINY)
    info = json.loads((out / "system.json").read_text())
    assert info["device"] == "cpu" and TrainedSystem.load(out).model.named_steps["model"].device == "auto"
    if not torch.cuda.is_available():
        assert main(["train", "DNN_PH", "--device", "cuda", "-o", str(tmp_path / "g")]) == 2
        assert "no CUDA" in capsys.readouterr().err and not (tmp_path / "g").exists()
    assert main(["report", "--device", "tpu", "--out", str(tmp_path / "r")]) == 2
    assert "device must be" in capsys.readouterr().err


def test_train_set_overrides_the_model_step_and_refuses_unknown_parameters(small_corpus, tmp_path, capsys):
    out = tmp_path / "m"
    args = ["train", "DNN_PH", "--corpus", str(small_corpus.root), "-o", str(out)]
    sets = [x for k, v in TINY.items() for x in ("--set", f"{k}={v}")]
    assert main(args + sets + ["--set", "patience=none"]) == 0
    info = json.loads((out / "system.json").read_text())
    assert info["overrides"] == {**TINY, "patience": None}
    model = TrainedSystem.load(out).model.named_steps["model"]
    assert (model.hidden, model.n_layers, model.max_epochs) == (16, 1, 2)
    assert main(args[:-1] + [str(tmp_path / "bad"), "--set", "epochs=2"]) == 2
    err = capsys.readouterr().err
    assert "epochs is not a parameter of DNN_PH's DNNRegressor" in err and "max_epochs" in err
    assert not (tmp_path / "bad").exists()
    assert main(args[:-1] + [str(tmp_path / "bad"), "--set", "max_epochs"]) == 2
    assert "PARAM=VALUE" in capsys.readouterr().err
    assert main(args[:-1] + [str(tmp_path / "bad"), "--set", "device=cpu"]) == 2
    assert "--set device: use --device" in capsys.readouterr().err and not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_the_cache_given_is_the_one_used(small_corpus, tmp_path, monkeypatch):
    """What a training and an evaluation keep (the corpus's AAM, its tracks) goes to the cache they are given,
    nothing to the default one (here pointed at a folder of its own)."""
    from common.files import Cache

    default = tmp_path / "default"
    monkeypatch.setenv("XDG_CACHE_HOME", str(default))
    monkeypatch.setenv("VSYNTH_CACHE", str(default / "vsynth"))
    mine = Cache(tmp_path / "mine")
    out = train("DNN_PH", small_corpus, "fast", tmp_path / "m", log=lambda *a: None, cache=mine, hidden=16,
                n_layers=1, max_epochs=1)
    TrainedSystem.load(out).evaluate(small_corpus, "test", log=lambda *a: None, cache=mine)
    assert {p.name for p in mine.root.iterdir()} == {"aam", "tracks"} and not default.exists()
