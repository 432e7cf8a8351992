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
