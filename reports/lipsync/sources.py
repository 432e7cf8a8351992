"""Where live lip-sync's sound comes from (``vsynth lipsync --live``): each source an iterator of int16 chunks
at 16 kHz mono.

- :func:`from_microphone`: the default input device, through ``sounddevice`` (the ``live`` extra; on Linux it
  needs PortAudio, ``apt-get install libportaudio2``);
- :func:`from_stream`: a binary stream (stdin): a WAV (read from its header; 16 kHz mono 16-bit PCM, a
  header whose data size is unknown, as a pipe writes it, is read to the end) or raw signed 16-bit
  little-endian samples at 16 kHz (:func:`common.audio.stream_chunks`);
- :func:`from_file_realtime`: any recording ffmpeg reads, resampled to 16 kHz mono and fed at real speed
  against the wall clock (for demos and benchmarks).
"""

from __future__ import annotations

import queue
import time

from common.audio import RATE, stream_chunks
from common.errors import VsynthError
from common.lipsync.recording import read_speech


def from_microphone(chunk: int, device=None):
    """Chunks of ``chunk`` samples from the default (or the given) input device, as they are recorded."""
    try:
        import sounddevice as sd
    except ImportError:
        raise VsynthError("live lip-sync from a microphone needs the sounddevice package: pip install "
                          "'vsynth[live]' (on Linux also PortAudio: apt-get install libportaudio2); or pipe "
                          "16 kHz PCM to 'vsynth lipsync --live -'") from None
    except OSError as exc:                     # the package is there, PortAudio is not
        raise VsynthError(f"live lip-sync from a microphone: PortAudio is not installed ({exc}); "
                          f"apt-get install libportaudio2") from None
    q: queue.Queue = queue.Queue()

    def callback(indata, frames, t, status):
        q.put(indata[:, 0].copy())
    try:
        stream = sd.InputStream(samplerate=RATE, channels=1, dtype="int16", blocksize=chunk, device=device,
                                callback=callback)
        stream.start()
    except Exception as exc:                   # sounddevice raises PortAudioError or ValueError for no device
        raise VsynthError(f"no audio input device to record from ({exc}); check that a microphone is "
                          f"connected, or pipe 16 kHz PCM to 'vsynth lipsync --live -'") from None
    try:
        while True:
            yield q.get()
    finally:
        stream.stop()
        stream.close()


def from_stream(stream, chunk: int, where: str = "stdin"):
    """Chunks of at most ``chunk`` samples from a binary stream: a WAV or raw s16le at 16 kHz (see the module
    docstring)."""
    return stream_chunks(stream, chunk, where)


def from_file_realtime(path, chunk: int, speed: float = 1.0, clock=time.monotonic, sleep=time.sleep):
    """``(chunk, wall time it was released)`` pairs of a recording, released at ``speed`` times real time
    against the wall clock (never drifting: each chunk at ``start + end of chunk / rate / speed``)."""
    samples, _ = read_speech(path, str(path), quiet_ok=True)
    t0 = clock()
    for a in range(0, len(samples), chunk):
        b = min(a + chunk, len(samples))
        due = t0 + b / RATE / speed
        wait = due - clock()
        if wait > 0:
            sleep(wait)
        yield samples[a:b]
