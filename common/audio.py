"""Sound as vsynth takes it: mono 16-bit samples at :data:`RATE` (16 kHz), from a file or a stream.

Files: a 16-bit PCM WAV is read from its header and data by :func:`wav_format` (the one WAV reader, for files
and streams alike); anything else (other sample formats, several channels, another rate, compressed audio,
the audio track of a video) is decoded, mixed down and resampled by the ffmpeg that the ``imageio-ffmpeg``
wheel ships. Streams (:func:`stream_chunks`): a WAV (its header read as it comes; a pipe's header, which
cannot know the data's size, is read to the end) or raw signed 16-bit little-endian samples at 16 kHz.
"""

from __future__ import annotations

import re
import struct
import subprocess
import wave
from pathlib import Path

import numpy as np

from common.errors import MediaError, VsynthError

RATE = 16000
"""The sample rate of every recording vsynth works on, Hz (the systems on sound were trained at it)."""
PCM, FLOAT, EXTENSIBLE = 1, 3, 0xFFFE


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


def _read_exact(stream, n: int) -> bytes:
    out = b""
    while len(out) < n:
        got = stream.read(n - len(out))
        if not got:
            break
        out += got
    return out


def wav_format(stream, where: str, head: bytes | None = None):
    """The format of a WAV file or stream, read up to the start of its samples.

    Parameters
    ----------
    stream : binary file or stream, at the start of the WAV (or just after its first 4 bytes, given as ``head``)
    where : str, what the error messages name
    head : bytes, optional, the 4 bytes already read (``b"RIFF"``)

    Returns
    -------
    ((tag, channels, rate, bits), data_size)
        ``tag`` 1 for PCM, 3 for float (WAVE_FORMAT_EXTENSIBLE read as its sub-format's tag); ``data_size`` in
        bytes, None where the header does not know it (0 or 0xFFFFFFFF, as a pipe writes it).

    Raises
    ------
    VsynthError
        If it is not a RIFF WAVE, its format chunk is short, or its data has no format before it or is missing.

    Examples
    --------
    >>> import io
    >>> fmt = struct.pack("<HHIIHH", 1, 1, 16000, 32000, 2, 16)
    >>> wav = b"RIFF" + struct.pack("<I", 40) + b"WAVEfmt " + struct.pack("<I", 16) + fmt + b"data" + b"\\4\\0\\0\\0"
    >>> wav_format(io.BytesIO(wav + b"\\1\\0\\2\\0"), "x.wav")
    ((1, 1, 16000, 16), 4)
    """
    head = _read_exact(stream, 4) if head is None else head
    rest = _read_exact(stream, 8)
    if head != b"RIFF" or len(rest) < 8 or rest[4:8] != b"WAVE":
        raise VsynthError(f"{where}: starts with RIFF but is not a WAV file" if head == b"RIFF"
                          else f"{where}: not a WAV file")
    fmt = None
    while True:
        hdr = _read_exact(stream, 8)
        if len(hdr) < 8:
            raise VsynthError(f"{where}: a WAV with no data chunk")
        cid, size = hdr[:4], struct.unpack("<I", hdr[4:])[0]
        if cid == b"fmt ":
            body = _read_exact(stream, size + (size & 1))
            if len(body) < 16:
                raise VsynthError(f"{where}: a WAV whose format chunk is cut short ({len(body)} bytes)")
            tag, channels, rate, _, _, bits = struct.unpack("<HHIIHH", body[:16])
            if tag == EXTENSIBLE and len(body) >= 26:          # the sub-format's tag
                tag = struct.unpack("<H", body[24:26])[0]
            fmt = (tag, channels, rate, bits)
        elif cid == b"data":
            if fmt is None:
                raise VsynthError(f"{where}: a WAV whose data comes before its format")
            return fmt, None if size in (0, 0xFFFFFFFF) else size
        else:
            _read_exact(stream, size + (size & 1))


def _pcm16_wav(path: Path, read_at: int | None = None):
    """``(rate, channels, samples or None)`` of an uncompressed 16-bit PCM WAV file, or None for any other file;
    the samples are read only from a mono file at ``read_at`` Hz (the header alone otherwise).

    The samples of a mono one at the rate asked for are what ffmpeg's decoding returns (int16 to float and
    back is exact), so those files skip starting ffmpeg twice (about 0.04 s each, most of the cost of
    reading a short line of dialog); anything else goes to ffmpeg."""
    try:
        with open(path, "rb") as f:
            (tag, channels, rate, bits), size = wav_format(f, str(path))
            if tag != PCM or bits != 16 or channels < 1:
                return None
            data = None
            if (rate, channels) == (read_at, 1):
                data = f.read() if size is None else _read_exact(f, size)
    except (VsynthError, OSError, struct.error):
        return None
    samples = None if data is None else np.frombuffer(data[: len(data) // 2 * 2], dtype="<i2").astype(np.int16)
    return rate, channels, samples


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


def read_audio(path, rate: int = RATE) -> np.ndarray:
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


def resample(samples, rate: int, to: int = RATE, chunk: int = 1 << 16) -> np.ndarray:
    """``samples`` at ``rate`` Hz resampled to ``to`` Hz (float64): the polyphase FIR resampling of
    :func:`scipy.signal.resample_poly` with its default filter (a Kaiser-windowed sinc, beta 5, 10 zero
    crossings of the lower rate either side), in NumPy, so that speaking a text (``vsynth say``) does not
    import :mod:`scipy.signal` (half a second). Output sample ``n`` is ``sum_i x[i] h(n * down - i * up)``,
    ``h`` centred, for ``up / down = to / rate`` in lowest terms; ``ceil(len(samples) * up / down)`` samples.
    ``chunk`` output samples are computed at a time (memory: ``chunk`` times the taps per phase).

    Examples
    --------
    >>> y = resample(np.ones(2205), 22050)
    >>> len(y), round(float(y[len(y) // 2]), 4)
    (1600, 1.0)
    """
    from math import gcd

    x = np.asarray(samples, dtype=np.float64)
    g = gcd(int(rate), int(to))
    up, down = int(to) // g, int(rate) // g
    if up == down:
        return x.copy()
    n_out = -(-len(x) * up // down)
    top = max(up, down)
    half = 10 * top
    k = np.arange(2 * half + 1) - half
    h = np.sinc(k / top) / top * np.kaiser(2 * half + 1, 5.0)
    h = h / h.sum() * up                         # unit gain at DC, times the zeros the upsampling put in
    taps = -(-(2 * half + 1) // up) + 1
    out = np.empty(n_out)
    for a in range(0, n_out, chunk):
        n = np.arange(a, min(a + chunk, n_out))
        i = (n * down + half) // up                      # the latest input sample each output sample reaches
        idx = i[:, None] - np.arange(taps)[None, :]
        tap = n[:, None] * down + half - idx * up        # where in h each of them falls
        ok = (idx >= 0) & (idx < len(x)) & (tap < len(h))
        out[n] = (np.where(ok, h[np.where(ok, tap, 0)], 0.0) * x[np.clip(idx, 0, len(x) - 1)]).sum(1)
    return out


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


def stream_chunks(stream, chunk: int, where: str = "stdin"):
    """Chunks of at most ``chunk`` int16 samples from a binary stream: a WAV of 16 kHz mono 16-bit PCM or raw
    s16le at 16 kHz (see the module docstring), as they arrive.

    Parameters
    ----------
    stream : binary stream (stdin's ``buffer``, a socket's file, ...)
    chunk : int, samples
    where : str, what the error messages name

    Yields
    ------
    int16 array ``(<= chunk,)``

    Raises
    ------
    VsynthError
        For a WAV of another format (saying how to convert it), an RF64, RIFX or AIFF stream, or a stream that
        ends in the middle of a sample.

    Examples
    --------
    >>> import io
    >>> [c.tolist() for c in stream_chunks(io.BytesIO(np.arange(5, dtype="<i2").tobytes()), 2)]
    [[0, 1], [2, 3], [4]]
    """
    head = _read_exact(stream, 4)
    left = None
    pending = b""
    if head == b"RIFF":
        fmt, left = wav_format(stream, where, head)
        if fmt != (PCM, 1, RATE, 16):
            tag, channels, rate, bits = fmt
            kind = {PCM: "PCM", FLOAT: "float"}.get(tag, f"format {tag}")
            raise VsynthError(f"{where}: a WAV of {rate} Hz, {channels} channel(s), {bits}-bit {kind}; live "
                              f"lip-sync takes 16 kHz mono 16-bit PCM (convert on the way: ffmpeg -i IN -ar "
                              f"16000 -ac 1 -f wav - | vsynth lipsync --live -)")
    elif head in (b"RF64", b"RIFX", b"FORM"):
        raise VsynthError(f"{where}: a {head.decode()} file; live lip-sync takes a plain WAV (RIFF) or raw 16 kHz "
                          f"16-bit mono PCM (convert on the way: ffmpeg -i IN -ar 16000 -ac 1 -f wav -)")
    else:
        pending = head
    while left is None or left > 0:
        want = 2 * chunk - len(pending)
        if want <= 0:                       # (a chunk shorter than the 4 bytes read to tell WAV from raw)
            yield np.frombuffer(pending[:2 * chunk], dtype="<i2").astype(np.int16)
            pending = pending[2 * chunk:]
            continue
        if left is not None:
            want = min(want, left)
        data = stream.read1(want) if hasattr(stream, "read1") else stream.read(want)
        if not data:
            break
        if left is not None:
            left -= len(data)
        pending += data
        whole = len(pending) // 2 * 2
        if whole:
            yield np.frombuffer(pending[:whole], dtype="<i2").astype(np.int16)
            pending = pending[whole:]
    if pending:
        raise VsynthError(f"{where}: ended in the middle of a sample (an odd number of bytes): is it 16-bit PCM?")
