import json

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
