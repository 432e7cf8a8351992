"""Video and audio files through the ffmpeg that the ``imageio-ffmpeg`` wheel ships (H.264 + AAC in mp4).

Why imageio-ffmpeg: it bundles a static ffmpeg with libx264 in its wheel, so writing and reading mp4 needs no
system package. We take only the executable from it and drive ffmpeg through pipes ourselves (its frame
generators leave pipes open when closed early).
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
import wave
from pathlib import Path

import numpy as np

from .errors import VsynthError
from .files import atomic_path


class MediaError(VsynthError):
    """A video or audio file that cannot be read or written.

    Examples
    --------
    >>> read_video("/nonexistent/x.mp4")
    Traceback (most recent call last):
    ...
    common.video.MediaError: /nonexistent/x.mp4: video file not found
    """


def ffmpeg_exe() -> str:
    """The path of the ffmpeg executable that the ``imageio-ffmpeg`` wheel ships.

    Returns
    -------
    str

    Examples
    --------
    >>> import os
    >>> os.path.isfile(ffmpeg_exe())
    True
    """
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def write_video(path, frames, fps: float, audio=None, crf: int = 14) -> Path:
    """Write frames (and optionally audio) to an H.264 mp4, through a temporary file and a rename.

    Parameters
    ----------
    path : str or Path
        Its folder is created if missing.
    frames : array-like of uint8, (n_frames, height, width) or (n_frames, height, width, 3), or an iterable
        of such frames
    fps : float
    audio : str or Path or (ndarray, int), optional
        A wav file, or mono samples (int16 or float in [-1, 1]) with their sample rate; muxed as AAC.
    crf : int
        x264 constant rate factor (lower is better quality; 14 is visually lossless for these faces).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MediaError
        If there are no frames, they are not uint8 ``(h, w)`` or ``(h, w, 3)`` all of one shape, a side is
        odd, or ffmpeg fails.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> frames = np.zeros((5, 16, 16), np.uint8)
    >>> frames[:, 4:12, 4:12] = 200
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = write_video(d + "/a.mp4", frames, 25, audio=(np.zeros(3200, np.int16), 16000))
    ...     back = read_video(path)
    ...     path.name, back.shape, int(np.abs(back.astype(int) - frames).max()), audio_info(path)
    ('a.mp4', (5, 16, 16), 0, {'rate': 16000, 'channels': 1})
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    it = iter(frames)
    try:
        first = np.asarray(next(it))
    except StopIteration:
        raise MediaError(f"{path}: no frames to write") from None
    if first.dtype != np.uint8 or first.ndim not in (2, 3) or (first.ndim == 3 and first.shape[2] != 3):
        raise MediaError(f"{path}: frames must be uint8 (h, w) or (h, w, 3), got {first.dtype} {first.shape}")
    h, w = first.shape[:2]
    if h % 2 or w % 2:
        raise MediaError(f"{path}: H.264 needs even frame sizes, got {w}x{h}")
    tmp_audio = None
    cmd = [ffmpeg_exe(), "-v", "error", "-nostdin", "-y", "-f", "rawvideo",
           "-pix_fmt", "gray" if first.ndim == 2 else "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:.6g}", "-i", "-"]
    try:
        if audio is not None:
            if isinstance(audio, (str, Path)):
                audio_path = str(audio)
            else:
                fd, tmp_audio = tempfile.mkstemp(suffix=".wav")
                os.close(fd)
                write_wav(tmp_audio, *audio)
                audio_path = tmp_audio
            cmd += ["-i", audio_path]
        cmd += ["-map", "0:v:0"] + (["-map", "1:a:0", "-c:a", "aac"] if audio is not None else [])
        cmd += ["-c:v", "libx264", "-preset", "fast", "-crf", str(crf), "-pix_fmt", "yuv420p", "-f", "mp4"]
        with atomic_path(path, suffix=".mp4") as tmp:
            _encode(cmd + [str(tmp)], first, it, path)
    finally:
        if tmp_audio and os.path.exists(tmp_audio):
            os.unlink(tmp_audio)
    return path


def _encode(cmd, first, frames, path) -> None:
    """Pipe ``first`` then ``frames`` into the ffmpeg command ``cmd``."""
    with subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        try:
            proc.stdin.write(np.ascontiguousarray(first).tobytes())
            for k, frame in enumerate(frames, 1):
                frame = np.asarray(frame)
                if frame.shape != first.shape or frame.dtype != np.uint8:
                    raise MediaError(f"{path}: frame {k} is {frame.dtype} {frame.shape}, expected uint8 "
                                     f"{first.shape}")
                proc.stdin.write(np.ascontiguousarray(frame).tobytes())
        except BrokenPipeError:
            pass
        except BaseException:
            proc.kill()
            raise
        finally:
            proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace")
        code = proc.wait()
    if code != 0:
        raise MediaError(f"{path}: ffmpeg could not write the video ({err.strip()[-300:]})")


def video_info(path) -> dict:
    """``{"n_frames", "fps", "width", "height", "duration"}`` of a video file (one ffmpeg pass, no decoding).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        ``duration`` in seconds (``n_frames / fps``).

    Raises
    ------
    MediaError
        If the file is missing or ffmpeg cannot read its video stream.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> frames = np.zeros((5, 16, 16), np.uint8)
    >>> frames[:, 4:12, 4:12] = 200
    >>> with tempfile.TemporaryDirectory() as d:
    ...     video_info(write_video(d + "/a.mp4", frames, 25))
    {'n_frames': 5, 'fps': 25.0, 'width': 16, 'height': 16, 'duration': 0.2}
    """
    path = Path(path)
    if not path.is_file():
        raise MediaError(f"{path}: video file not found")
    proc = subprocess.run([ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path), "-map", "0:v:0", "-c", "copy",
                           "-f", "null", "-"], capture_output=True)
    err = proc.stderr.decode(errors="replace")
    stream = re.search(r"Stream #\d+:\d+.*?: Video: .*?(\d{2,5})x(\d{2,5}).*?([\d.]+) (?:fps|tbr)", err)
    frames = re.findall(r"frame=\s*(\d+)", err)
    if proc.returncode != 0 or not stream or not frames:
        last = err.strip().splitlines()[-1] if err.strip() else "ffmpeg failed"
        raise MediaError(f"{path}: cannot read video ({last})")
    w, h, fps = int(stream.group(1)), int(stream.group(2)), float(stream.group(3))
    n = int(frames[-1])
    return {"n_frames": n, "fps": fps, "width": w, "height": h, "duration": n / fps if fps else 0.0}


def read_video(path, gray: bool = True) -> np.ndarray:
    """All frames of a video, uint8 ``(n_frames, height, width)`` (or ``(..., 3)`` RGB if ``gray`` is False).

    Parameters
    ----------
    path : str or Path
    gray : bool

    Returns
    -------
    uint8 array ``(n_frames, height, width)`` or ``(n_frames, height, width, 3)``

    Raises
    ------
    MediaError
        If the file is missing, cannot be decoded or holds no frames.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> frames = np.zeros((5, 16, 16), np.uint8)
    >>> frames[:, 4:12, 4:12] = 200
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = write_video(d + "/a.mp4", frames, 25)
    ...     read_video(path).shape, read_video(path, gray=False).shape
    ((5, 16, 16), (5, 16, 16, 3))
    """
    path = Path(path)
    if not path.is_file():
        raise MediaError(f"{path}: video file not found")
    proc = subprocess.run([ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path), "-map", "0:v:0",
                           "-f", "rawvideo", "-pix_fmt", "gray" if gray else "rgb24", "-"], capture_output=True)
    err = proc.stderr.decode(errors="replace")
    size = re.search(r"Video: .*?(\d{2,5})x(\d{2,5})", err)
    if proc.returncode != 0 or not size:
        last = err.strip().splitlines()[-1] if err.strip() else "ffmpeg failed"
        raise MediaError(f"{path}: cannot decode video ({last})")
    w, h = int(size.group(1)), int(size.group(2))
    depth = 1 if gray else 3
    n = len(proc.stdout) // (w * h * depth)
    if n == 0:
        raise MediaError(f"{path}: video holds no frames")
    frames = np.frombuffer(proc.stdout, np.uint8, count=n * w * h * depth)
    return frames.reshape((n, h, w) if gray else (n, h, w, 3)).copy()


def audio_info(path) -> dict:
    """``{"rate", "channels"}`` of a file's first audio track (one ffmpeg probe, no decoding).

    A 16-bit PCM WAV file is read from its header, without ffmpeg.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        ``rate`` in Hz, ``channels``.

    Raises
    ------
    MediaError
        If the file is missing or has no audio track.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_wav(d + "/a.wav", np.zeros(1600), 16000)
    ...     audio_info(d + "/a.wav")
    {'rate': 16000, 'channels': 1}
    """
    path = Path(path)
    if not path.is_file():
        raise MediaError(f"{path}: audio file not found")
    head = _pcm16_wav(path)
    if head is not None:
        return {"rate": head[0], "channels": head[1]}
    proc = subprocess.run([ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path)], capture_output=True)
    err = proc.stderr.decode(errors="replace")
    m = re.search(r"Stream #\d+:\d+.*?: Audio: [^,]+(?:\([^)]*\))?[^,]*, (\d+) Hz, ([^,]+)", err)
    if not m:
        last = err.strip().splitlines()[-1] if err.strip() else "no audio stream"
        raise MediaError(f"{path}: no audio track ({last})")
    layout = m.group(2).strip()
    named = {"mono": 1, "stereo": 2, "2.1": 3, "quad": 4, "5.0": 5, "5.1": 6, "7.1": 8}
    count = re.match(r"(\d+)", layout)
    ch = named[layout] if layout in named else int(count.group(1)) if count else 1
    return {"rate": int(m.group(1)), "channels": ch}


def _pcm16_wav(path: Path, read_at: int | None = None):
    """``(rate, channels, samples or None)`` of an uncompressed 16-bit PCM WAV file, or None for any other file;
    the samples are read only from a mono file at ``read_at`` Hz (the header alone otherwise).

    The samples of a mono one at the rate asked for are what ffmpeg's decoding returns (int16 to float and
    back is exact), so those files skip starting ffmpeg twice (about 0.04 s each, most of the cost of
    reading a short line of dialog); anything else (other sample formats, several channels, resampling,
    WAVE_FORMAT_EXTENSIBLE headers) goes to ffmpeg."""
    try:
        with wave.open(str(path), "rb") as f:
            if f.getsampwidth() != 2 or f.getcomptype() != "NONE":
                return None
            rate, channels = f.getframerate(), f.getnchannels()
            data = f.readframes(f.getnframes()) if (rate, channels) == (read_at, 1) else None
    except (wave.Error, EOFError, OSError):
        return None
    samples = None if data is None else np.frombuffer(data[: len(data) // 2 * 2], dtype="<i2").astype(np.int16)
    return rate, channels, samples


def read_audio(path, rate: int = 16000) -> np.ndarray:
    """The first audio track of a file, mono int16 at ``rate`` Hz (empty if the file has no audio).

    A mono 16-bit PCM WAV file already at ``rate`` is read directly; anything else is decoded (mixed down,
    resampled) by ffmpeg.

    Parameters
    ----------
    path : str or Path
    rate : int

    Returns
    -------
    int16 array ``(n_samples,)``

    Raises
    ------
    MediaError
        If the file is missing, ffmpeg cannot read it, or the decoded samples hold NaN or inf.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_wav(d + "/a.wav", np.sin(np.arange(1600) / 10), 16000)
    ...     x, half = read_audio(d + "/a.wav"), read_audio(d + "/a.wav", rate=8000)
    >>> x.dtype, x.shape, half.shape
    (dtype('int16'), (1600,), (800,))
    """
    path = Path(path)
    if not path.is_file():
        raise MediaError(f"{path}: audio file not found")
    wav = _pcm16_wav(path, read_at=rate)
    if wav is not None and wav[2] is not None:
        return wav[2]
    proc = subprocess.run([ffmpeg_exe(), "-v", "error", "-i", str(path), "-vn", "-f", "f32le", "-ac", "1",
                           "-ar", str(rate), "-"], capture_output=True)
    if proc.returncode != 0:
        msg = proc.stderr.decode(errors="replace").strip().splitlines()
        raise MediaError(f"{path}: cannot read audio ({msg[-1] if msg else 'ffmpeg failed'})")
    x = np.frombuffer(proc.stdout, dtype="<f4")
    bad = ~np.isfinite(x)
    if bad.any():
        raise MediaError(f"{path}: the audio holds NaN or infinite samples ({int(bad.sum())} of {len(x)}, the first "
                         f"at {np.flatnonzero(bad)[0] / rate:.2f} s): not a usable recording")
    return np.round(np.clip(x, -1.0, 32767 / 32768) * 32768).astype(np.int16)


def write_wav(path, samples, rate: int) -> None:
    """Mono 16-bit wav; float samples are taken to lie in [-1, 1].

    Float samples are clipped to [-1, 1] and scaled by 32767; other samples are cast to int16.

    Parameters
    ----------
    path : str or Path
    samples : array ``(n_samples,)``
    rate : int
        Hz.

    Returns
    -------
    None

    Raises
    ------
    MediaError
        If float samples hold NaN or inf.

    Examples
    --------
    >>> import tempfile, wave
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_wav(d + "/a.wav", np.array([0.0, 0.5, -2.0]), 16000)
    ...     with wave.open(d + "/a.wav") as f:
    ...         f.getnframes(), f.getframerate(), f.getsampwidth()
    ...     read_audio(d + "/a.wav").tolist()
    (3, 16000, 2)
    [0, 16383, -32767]
    """
    x = np.asarray(samples)
    if x.dtype.kind == "f":
        if not np.isfinite(x).all():
            raise MediaError(f"{path}: the samples to write hold NaN or infinite values")
        x = np.clip(x, -1, 1) * 32767
    x = x.astype("<i2")
    with wave.open(str(path), "wb") as f:
        f.setnchannels(1)
        f.setsampwidth(2)
        f.setframerate(int(rate))
        f.writeframes(x.tobytes())
