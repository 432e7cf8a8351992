import json

import pytest

from reports.cli import main


def test_frontend_table(capsys):
    assert main(["frontend", "Steve collects rare and novel coins."]) == 0
    out = capsys.readouterr().out
    assert "6 word(s), 8 syllable(s)" in out and "oy1" in out and "ends with a major break" in out


def test_frontend_json_and_textgrid(capsys, tmp_path):
    assert main(["frontend", "Hello, world.", "--format", "json", "--fps", "25"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fps"] == 25 and [w["label"] for w in data["words"]] == ["hello", "world"]
    out = tmp_path / "x.TextGrid"
    assert main(["frontend", "Hello, world.", "--format", "textgrid", "-o", str(out)]) == 0
    assert out.read_text().startswith('File type = "ooTextFile"')


@pytest.mark.parametrize("fps", ["0", "-25", "nan"])
def test_frontend_refuses_a_frame_rate_that_is_not_positive(fps, capsys):
    with pytest.raises(SystemExit):
        main(["frontend", "hi", "--fps", fps])
    assert "--fps must be positive" in capsys.readouterr().err


def test_frontend_error_is_one_line(capsys):
    assert main(["frontend", "?!"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vsynth: error: no speakable words") and err.count("\n") == 1


def test_frontend_warns_about_dropped_characters(capsys):
    assert main(["frontend", "hi 😀"]) == 0
    assert "vsynth: warning: dropped 1 character" in capsys.readouterr().err


def test_questions_file(tmp_path, capsys):
    out = tmp_path / "q.hed"
    assert main(["questions", "-o", str(out)]) == 0
    assert 'QS "C-Vowel" {' in out.read_text()


def test_corpus_make_and_info(tmp_path, capsys):
    out = tmp_path / "vs"
    assert main(["corpus", "make", "builtin", str(out), "--n", "3", "--jobs", "1"]) == 0
    text = capsys.readouterr().out
    assert "3 utterances" in text and "34 landmarks" in text and "mean phone duration" in text
    assert main(["corpus", "info", str(out)]) == 0
    assert "lip aperture" in capsys.readouterr().out
    assert main(["corpus", "info", str(tmp_path / "missing")]) == 2
    assert "not found" in capsys.readouterr().err


@pytest.mark.slow
def test_aam_build_eval_render(tmp_path, capsys, small_corpus):
    model = tmp_path / "aam.npz"
    assert main(["aam", "build", str(small_corpus.root), "-o", str(model)]) == 0
    out = capsys.readouterr().out
    assert "dimensions kept at 98%: shape" in out and model.is_file()
    assert main(["aam", "eval", str(model), str(small_corpus.root), "--split", "train", "--max-utterances", "2",
                 "--fit", "1"]) == 0
    out = capsys.readouterr().out
    assert "shape reconstruction RMS error" in out and "fitting without landmarks" in out
    video = tmp_path / "sbs.mp4"
    uid = small_corpus.split("test")[0]
    assert main(["aam", "render", str(model), str(small_corpus.root), uid, "-o", str(video)]) == 0
    from common.video import video_info
    assert video_info(video)["width"] == 256
    model.write_bytes(b"junk")
    assert main(["aam", "eval", str(model), str(small_corpus.root)]) == 2
    assert "not a readable AAM file" in capsys.readouterr().err


def test_dv_fit_and_stats(tmp_path, capsys, small_corpus, small_aam):
    aam = tmp_path / "aam.npz"
    small_aam.save(aam)
    dv = tmp_path / "dv.npz"
    assert main(["dv", "fit", str(small_corpus.root), str(aam), "-o", str(dv), "--classes", "12"]) == 0
    assert "into 12 dynamic visemes" in capsys.readouterr().out
    assert main(["dv", "stats", str(dv), str(small_corpus.root), "--aam", str(aam), "--sweep", "4,8",
                 "--noise", "0.5", "--noise-utterances", "2"]) == 0
    out = capsys.readouterr().out
    assert "mean DV" in out and "leave-one-out" in out and "V=   8" in out and "stability:" in out
