"""Hostile input, issue #43: absurd sizes and rates are refused up front in one line that names the option or
file, before any work (no gigabytes asked for, no minutes in the aligner, no traceback)."""

import pytest
from conftest import SPEECH_WAV, SPOKEN

from common.errors import LipSyncError
from reports.lipsync.options import FPS, Options


@pytest.mark.parametrize("fps", [1e9, 1e6, 1001, 0.5, 0, -5, float("inf"), float("nan")])
def test_a_frame_rate_outside_1_to_1000_is_refused(fps):
    with pytest.raises(LipSyncError, match="--fps must be"):
        Options(fmt="csv", fps=fps).checked()


@pytest.mark.parametrize("fps", [FPS[0], 12, 24, 29.97, 60, 120, FPS[1]])
def test_the_frame_rates_animation_uses_pass(fps):
    assert Options(fmt="csv", fps=fps).checked().fps == fps


@pytest.mark.parametrize("chunk", ["nan", "inf", "0", "-5", "1e9", "0.5"])
def test_a_live_chunk_outside_1_to_1000_ms_is_one_line(chunk, capsys):
    from reports.cli import main

    code = main(["lipsync", "--live", "--realtime", str(SPEECH_WAV), "--chunk-ms", chunk])
    err = capsys.readouterr().err
    assert code == 2 and "--chunk-ms must be from 1 to 1000 ms" in err and "Traceback" not in err, err


def test_a_transcript_far_longer_than_its_recording_is_refused_before_the_aligner(speech):
    """A transcript the recording cannot hold (60 characters a second of sound and 200 more) is a mismatch at
    once: the caller times the sound instead, as it does for any transcript that does not fit."""
    import time

    from reports.lipsync.timing import TranscriptMismatch, time_speech

    long = " ".join([SPOKEN] * 200)                                     # 12,000 characters for 4.1 s
    t = time.perf_counter()
    with pytest.raises(TranscriptMismatch, match="characters for 4.1 s of sound"):
        time_speech(speech, 25.0, long, "speech.wav")
    assert time.perf_counter() - t < 0.5
    assert time_speech(speech, 25.0, SPOKEN, "speech.wav").how == "forced alignment"      # its own: aligned


def test_rhubarb_refuses_a_dialog_too_big_or_a_folder(tmp_path):
    from reports.cli.rhubarb import MAX_DIALOG_BYTES, _dialog

    big = tmp_path / "big.txt"
    big.write_bytes(b"a " * (MAX_DIALOG_BYTES // 2 + 1))
    with pytest.raises(Exception, match=r"big.txt\. It holds 1000002 bytes"):
        _dialog(big)
    with pytest.raises(Exception, match="is a folder"):
        _dialog(tmp_path)
    small = tmp_path / "line.txt"
    small.write_text(SPOKEN)
    assert _dialog(small) == SPOKEN


def test_rhubarb_names_the_users_output_path_never_its_temporary(tmp_path, capsys, monkeypatch):
    """`-o DIR` and an output that cannot be written are said against the path the user gave (the issue saw
    the internal `.x.tsv.*.tmp` named)."""
    from common import files
    from reports.cli.rhubarb import main

    assert main(["-q", str(SPEECH_WAV), "-o", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert f"Could not open output file {tmp_path}: it is a folder" in err and ".tmp" not in err, err

    def refuse(path, text, **kw):
        raise PermissionError(13, "Permission denied", f"{path}.x1y2.tmp")
    monkeypatch.setattr(files, "atomic_write_text", refuse)
    out = tmp_path / "cues.tsv"
    assert main(["-q", str(SPEECH_WAV), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"Could not write output file {out}: Permission denied" in err and ".tmp" not in err, err
