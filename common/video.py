"""Video files through the ffmpeg that the ``imageio-ffmpeg`` wheel ships (H.264 + AAC in mp4); sound files
are :mod:`common.audio`'s.

Why imageio-ffmpeg: it bundles a static ffmpeg with libx264 in its wheel, so writing and reading mp4 needs no
system package. We take only the executable from it and drive ffmpeg through pipes ourselves (its frame
generators leave pipes open when closed early).
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from common.audio import audio_info, ffmpeg_exe, write_wav  # noqa: F401  (audio_info: the examples)
from common.errors import MediaError
from common.files import atomic_path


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
