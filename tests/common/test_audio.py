"""Sound as vsynth takes it (common.audio): a 16 kHz mono WAV read as ffmpeg decodes it, other files through
ffmpeg, and a stream (stdin) of WAV or raw PCM, its formats refused by name."""

import numpy as np
import pytest
from conftest import wav_bytes

from common.audio import stream_chunks
from common.errors import VsynthError


def test_a_16k_mono_wav_reads_as_ffmpeg_decodes_it(tmp_path, monkeypatch):
    """The 16 kHz mono 16-bit WAV that lip-sync is usually given is read without ffmpeg, to the same samples
    ffmpeg's decoding gives (the same samples in an mp4's AAC are not bit-exact, so a FLAC copy is the check);
    a stereo or 8 kHz WAV still goes through ffmpeg and is mixed down and resampled."""
    import subprocess
    import wave

    from common.audio import audio_info, ffmpeg_exe, read_audio, write_wav

    rng = np.random.default_rng(3)
    x = np.clip(rng.normal(0, 6000, 16000), -32768, 32767).astype(np.int16)
    x[:3] = (-32768, 32767, 0)
    write_wav(tmp_path / "a.wav", x, 16000)
    subprocess.run([ffmpeg_exe(), "-v", "error", "-i", str(tmp_path / "a.wav"), str(tmp_path / "a.flac")], check=True)
    assert audio_info(tmp_path / "a.wav") == audio_info(tmp_path / "a.flac") == {"rate": 16000, "channels": 1}
    assert np.array_equal(read_audio(tmp_path / "a.wav"), x)
    assert np.array_equal(read_audio(tmp_path / "a.flac"), x)
    with monkeypatch.context() as m:                                      # and without starting ffmpeg
        m.setattr("common.video.ffmpeg_exe", lambda: pytest.fail("ffmpeg started for a 16 kHz mono WAV"))
        assert np.array_equal(read_audio(tmp_path / "a.wav"), x) and audio_info(tmp_path / "a.wav")["rate"] == 16000
    with wave.open(str(tmp_path / "st.wav"), "wb") as f:                 # the same sound on both channels
        f.setnchannels(2), f.setsampwidth(2), f.setframerate(16000)
        f.writeframes(np.repeat(x, 2).astype("<i2").tobytes())
    assert audio_info(tmp_path / "st.wav") == {"rate": 16000, "channels": 2}
    mixed = read_audio(tmp_path / "st.wav")                          # ffmpeg's down-mix (its own gain)
    assert len(mixed) == len(x) and np.corrcoef(mixed[3:], x[3:])[0, 1] > 0.99
    write_wav(tmp_path / "lo.wav", x[::2], 8000)
    assert audio_info(tmp_path / "lo.wav")["rate"] == 8000 and len(read_audio(tmp_path / "lo.wav")) == 16000


def test_stdin_reads_wav_raw_and_a_pipe_wav_alike():
    import io


    x = np.arange(-5000, 5000, 3, dtype=np.int16)
    for data in (x.tobytes(), wav_bytes(x), wav_bytes(x, pipe=True)):
        got = np.concatenate(list(stream_chunks(io.BufferedReader(io.BytesIO(data)), 320)))
        assert np.array_equal(got, x)


@pytest.mark.parametrize("kw, match", [({"rate": 44100}, "44100 Hz.*16 kHz mono"),
                                       ({"channels": 2}, "2 channel.*16 kHz mono"),
                                       ({"width": 1}, "8-bit")])
def test_stdin_in_a_format_live_does_not_take_is_refused_by_name(kw, match):
    import io


    with pytest.raises(VsynthError, match=match):
        list(stream_chunks(io.BytesIO(wav_bytes(np.zeros(1000, np.int16), **kw)), 320))
    with pytest.raises(VsynthError, match="odd number of bytes"):
        list(stream_chunks(io.BytesIO(b"\x01\x02\x03"), 320))


@pytest.mark.parametrize("data, match", [(b"RF64" + b"\0" * 60, "RF64"),
                                         (b"RIFF\0\0\0\0WAVEfmt \x0e\0\0\0" + b"\0" * 14, "format chunk is cut short")])
def test_wav_like_headers_live_does_not_read_are_refused(data, match):
    import io


    with pytest.raises(VsynthError, match=match):
        list(stream_chunks(io.BytesIO(data), 320))


@pytest.mark.parametrize("rate, to", [(22050, 16000), (44100, 16000), (8000, 16000), (48000, 16000), (16000, 16000)])
def test_resampling_is_scipys_polyphase_resampling(rate, to):
    """common.audio.resample (NumPy, so speaking a text imports no scipy.signal) gives resample_poly's samples,
    to float32 rounding (resample_poly computes float32 input in float32), whatever the length."""
    from scipy.signal import resample_poly

    from common.audio import resample

    rng = np.random.default_rng(rate)
    for n in (1, 7, 2205, 30011):
        x = (rng.standard_normal(n) * 3000).astype(np.float32)
        got, want = resample(x, rate, to), resample_poly(x, to, rate)
        assert got.shape == want.shape
        assert np.abs(got - want).max() <= 1e-6 * 3000 * 10
    assert resample(np.zeros(0), rate, to).shape == (0,)
