import json

import numpy as np
import pytest

from common.errors import ModelFileError, VsynthError
from reports.cli import main
from reports.pipeline import TrainedSystem, train, utterance_from_audio

TINY = dict(hidden=16, n_layers=1, max_epochs=2, batch_size=128)


@pytest.fixture(scope="module")
def trained(small_corpus, tmp_path_factory, isolated_cache):
    return train("DNN_PH", small_corpus, "fast", tmp_path_factory.mktemp("m") / "dnn", log=lambda *a: None, **TINY)


def test_train_evaluate_say(trained, small_corpus, tmp_path):
    system = TrainedSystem(trained)
    assert system.info["system"] == "DNN_PH" and system.info["epochs"] == 2
    res = system.evaluate(small_corpus, "test", log=lambda *a: None)
    assert len(res["ids"]) == len(small_corpus.split("test")) and np.isfinite(res["corr_mean"])
    out = tmp_path / "say.mp4"
    r = system.say("Bob saw five thin moons.", out)
    from common.video import video_info
    assert video_info(out)["n_frames"] == r["frames"] and r["real_time_factor"] > 0


def test_cli_say_and_export(trained, tmp_path, capsys):
    out = tmp_path / "s.mp4"
    assert main(["say", "Hello there.", "-o", str(out), "--model", str(trained), "--silent",
                 "--export", str(tmp_path / "t.csv")]) == 0
    assert "timing from the duration model" in capsys.readouterr().out
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0].startswith("frame,time,aam0") and len(lines) > 10
    assert main(["say", "Hello.", "-o", str(out), "--model", str(trained), "--silent",
                 "--export", str(tmp_path / "l.json")]) == 0
    data = json.loads((tmp_path / "l.json").read_text())
    assert len(data["landmarks"][0]) == 34
    assert main(["say", "", "-o", str(out), "--model", str(trained), "--silent"]) == 2
    assert "give the text to say" in capsys.readouterr().err
    assert main(["say", "?!", "-o", str(out), "--model", str(trained), "--silent"]) == 2
    assert "no speakable words" in capsys.readouterr().err


def test_model_dir_errors(trained, tmp_path):
    with pytest.raises(ModelFileError, match="not a trained system .*missing system.json"):
        TrainedSystem(tmp_path)
    import shutil
    broken = tmp_path / "b"
    shutil.copytree(trained, broken)
    cfg = json.loads((broken / "features.json").read_text())
    cfg["context"] = 5
    cfg["n_onehot"] = 1
    (broken / "features.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelFileError, match="other feature settings"):
        TrainedSystem(broken)


def test_audio_path_on_grid(trained, grid_dir, tmp_path):
    from common.video import read_audio
    samples = read_audio(grid_dir / "video" / "bbaf2n.mp4")
    utt, how = utterance_from_audio(samples, "bin blue at f two now", 29.97)
    assert how == "forced alignment" and [w.label for w in utt.words] == "bin blue at f two now".split()
    assert abs(utt.words[0].start / 29.97 - 0.92) < 0.05
    with pytest.raises(VsynthError, match="does the transcript match the audio"):
        utterance_from_audio(samples, "seven strange birds flew over london bridge", 29.97)
    with pytest.raises(VsynthError, match="silent"):
        utterance_from_audio(np.zeros(16000, np.int16), "hello", 29.97)


def test_hmm_systems_train_evaluate_say(small_corpus, tmp_path, isolated_cache, capsys):
    """HMM_PH and HMM_DV go through the same train / evaluate / say path as the deep systems."""
    out = train("HMM_PH", small_corpus, "fast", tmp_path / "hmm", log=lambda *a: None, n_mono_iter=1,
                n_tied_iter=1)
    system = TrainedSystem(out)
    assert system.info["system"] == "HMM_PH" and len(system.info["leaves"]) == 5
    res = system.evaluate(small_corpus, "test", log=lambda *a: None)
    assert np.isfinite(res["corr_mean"]) and res["corr_mean"] > 0.3
    r = system.say("Bob saw five thin moons.", tmp_path / "say.mp4")
    assert r["track"].shape == (r["frames"], system.aam.dims_["combined"])
    assert main(["evaluate", str(out), "--corpus", str(small_corpus.root)]) == 0
    assert "HMM_PH (fast)" in capsys.readouterr().out

    dv = TrainedSystem(train("HMM_DV", small_corpus, "fast", tmp_path / "hmmdv", log=lambda *a: None,
                             n_mono_iter=1, n_tied_iter=1))
    assert dv.needs_dvs and (tmp_path / "hmmdv" / "dv.npz").is_file()
    assert np.isfinite(dv.evaluate(small_corpus, "test", log=lambda *a: None)["corr_mean"])
    with pytest.raises(VsynthError, match="dynamic-viseme labels, which come from video"):
        dv.say("Hello.", tmp_path / "x.mp4")
    (tmp_path / "hmmdv" / "dv.npz").unlink()
    with pytest.raises(ModelFileError, match="missing dv.npz"):
        TrainedSystem(tmp_path / "hmmdv")


def test_pred_system_chains_its_stages(small_corpus, tmp_path, isolated_cache):
    """DNN_PH_DV_PRED: DNN_PH synthesises, the synthesised track is labelled with DVs, DNN_PH_DV runs on
    them; it can therefore speak text, which DNN_PH_DV alone cannot."""
    out = train("DNN_PH_DV_PRED", small_corpus, "fast", tmp_path / "pred", log=lambda *a: None, **TINY)
    pred = TrainedSystem(out)
    first, second = pred.stages
    assert (first.info["system"], second.info["system"]) == ("DNN_PH", "DNN_PH_DV")
    utts = small_corpus.utterances("test")
    labelled = [second.dvs.label(u, t) for u, t in zip(utts, first.predict(utts))]
    for a, b in zip(pred.predict(utts), second.predict(labelled)):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(pred.evaluate(small_corpus, "test", log=lambda *a: None)["corr_mean"])
    assert pred.say("Bob saw five thin moons.", tmp_path / "p.mp4")["frames"] > 10
    with pytest.raises(VsynthError, match="dynamic-viseme labels"):
        second.say("Hello.", tmp_path / "x.mp4")
    same = TrainedSystem.from_stages("DNN_PH_DV_PRED", first, second)
    np.testing.assert_array_equal(same.predict(utts[:1])[0], pred.predict(utts[:1])[0])
