"""Where live lip-sync's sound comes from and where its frames go (``vsynth lipsync --live``).

Sources (each an iterator of int16 chunks at 16 kHz mono):

- :func:`from_microphone`: the default input device, through ``sounddevice`` (the ``live`` extra; on Linux it
  needs PortAudio, ``apt-get install libportaudio2``);
- :func:`from_stream`: a binary stream (stdin): a WAV (read from its header; 16 kHz mono 16-bit PCM, a
  header whose data size is unknown, as a pipe writes it, is read to the end) or raw signed 16-bit
  little-endian samples at 16 kHz;
- :func:`from_file_realtime`: any recording ffmpeg reads, resampled to 16 kHz mono and fed at real speed
  against the wall clock (for demos and benchmarks).

Outputs:

- JSON lines (:func:`json_line`), one per frame, on stdout;
- :class:`FrameServer`: one local port serving a page that draws the mouth (``/``), the frames as a WebSocket
  (``/stream``, RFC 6455 text messages, one JSON object per frame; the first message is the stream's
  ``info``) and that info as JSON (``/info``). Any number of clients; one that disconnects or falls more than
  :data:`CLIENT_QUEUE` frames behind is dropped and the stream goes on;
- :class:`VMCSender`: the VMC protocol's blendshape messages over OSC/UDP (``/VMC/Ext/Blend/Val`` name
  weight, per ARKit blendshape, then ``/VMC/Ext/Blend/Apply``, one bundle per frame), as VTuber applications
  (VSeeFace, VNyan, Warudo, ...) read them for "perfect sync" ARKit models.
"""

from __future__ import annotations

import base64
import hashlib
import json
import queue
import socket
import struct
import threading
import time
from pathlib import Path

import numpy as np

from common.errors import VsynthError

RATE = 16000
CLIENT_QUEUE = 250
"""Frames a WebSocket client may fall behind (10 s at 25 fps) before it is dropped."""
PAGE = Path(__file__).parent / "live_page.html"


# --- sources -------------------------------------------------------------------------------------------------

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


def _read_exact(stream, n: int) -> bytes:
    out = b""
    while len(out) < n:
        got = stream.read(n - len(out))
        if not got:
            break
        out += got
    return out


def _wav_header(stream, head: bytes, where: str) -> int | None:
    """Reads a WAV header whose first 4 bytes (``RIFF``) are ``head``; returns the data size in bytes (None
    when unknown: a pipe's header), or a clear error for a format live lip-sync does not take."""
    rest = _read_exact(stream, 8)
    if len(rest) < 8 or rest[4:8] != b"WAVE":
        raise VsynthError(f"{where}: starts with RIFF but is not a WAV file")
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
            if tag == 0xFFFE and len(body) >= 26:          # WAVE_FORMAT_EXTENSIBLE: the sub-format's tag
                tag = struct.unpack("<H", body[24:26])[0]
            fmt = (tag, channels, rate, bits)
            if fmt != (1, 1, RATE, 16):
                kind = {1: "PCM", 3: "float"}.get(tag, f"format {tag}")
                raise VsynthError(f"{where}: a WAV of {rate} Hz, {channels} channel(s), {bits}-bit {kind}; live "
                                  f"lip-sync takes 16 kHz mono 16-bit PCM (convert on the way: ffmpeg -i IN -ar "
                                  f"16000 -ac 1 -f wav - | vsynth lipsync --live -)")
        elif cid == b"data":
            if fmt is None:
                raise VsynthError(f"{where}: a WAV whose data comes before its format")
            return None if size in (0, 0xFFFFFFFF) else size
        else:
            _read_exact(stream, size + (size & 1))


def from_stream(stream, chunk: int, where: str = "stdin"):
    """Chunks of at most ``chunk`` samples from a binary stream: a WAV or raw s16le at 16 kHz (see the module
    docstring)."""
    head = _read_exact(stream, 4)
    left = None
    pending = b""
    if head == b"RIFF":
        left = _wav_header(stream, head, where)
    elif head in (b"RF64", b"RIFX", b"FORM"):
        raise VsynthError(f"{where}: a {head.decode()} file; live lip-sync takes a plain WAV (RIFF) or raw 16 kHz "
                          f"16-bit mono PCM (convert on the way: ffmpeg -i IN -ar 16000 -ac 1 -f wav -)")
    else:
        pending = head
    while left is None or left > 0:
        want = 2 * chunk - len(pending)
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


def from_file_realtime(path, chunk: int, speed: float = 1.0, clock=time.monotonic, sleep=time.sleep):
    """``(chunk, wall time it was released)`` pairs of a recording, released at ``speed`` times real time
    against the wall clock (never drifting: each chunk at ``start + end of chunk / rate / speed``)."""
    from .lipsync import read_speech

    samples, _ = read_speech(path, str(path), quiet_ok=True)
    t0 = clock()
    for a in range(0, len(samples), chunk):
        b = min(a + chunk, len(samples))
        due = t0 + b / RATE / speed
        wait = due - clock()
        if wait > 0:
            sleep(wait)
        yield samples[a:b]


# --- outputs ------------------------------------------------------------------------------------------------

def json_line(frame: dict) -> str:
    return json.dumps(frame, separators=(",", ":"))


_GUID = b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


def ws_accept(key: str) -> str:
    """RFC 6455's Sec-WebSocket-Accept for a client's Sec-WebSocket-Key."""
    return base64.b64encode(hashlib.sha1(key.encode("ascii") + _GUID).digest()).decode("ascii")


def ws_text(payload: str) -> bytes:
    """One unmasked, final WebSocket text frame (a server's)."""
    data = payload.encode("utf-8")
    n = len(data)
    if n < 126:
        head = struct.pack("!BB", 0x81, n)
    elif n < 1 << 16:
        head = struct.pack("!BBH", 0x81, 126, n)
    else:
        head = struct.pack("!BBQ", 0x81, 127, n)
    return head + data


class FrameServer:
    """The page, the WebSocket stream and the info of a live stream on ``host:port`` (see the module
    docstring); ``port`` 0 picks a free one (:attr:`port`)."""

    def __init__(self, info: dict, host: str = "127.0.0.1", port: int = 0):
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

        self.info = info
        self._clients: list[queue.Queue] = []
        self._lock = threading.Lock()
        self._closing = False
        self.dropped = 0
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a):             # the stream's stdout is the frames; nothing else goes there
                pass

            def _send(self, code, body: bytes, kind: str):
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                path = self.path.split("?", 1)[0]
                if path == "/":
                    self._send(200, PAGE.read_bytes(), "text/html; charset=utf-8")
                elif path == "/info":
                    self._send(200, json.dumps(server.info).encode(), "application/json")
                elif path == "/stream":
                    key = self.headers.get("Sec-WebSocket-Key")
                    if not key or "websocket" not in self.headers.get("Upgrade", "").lower():
                        self._send(400, b"a WebSocket endpoint: connect with a WebSocket client\n", "text/plain")
                        return
                    origin = self.headers.get("Origin")
                    if origin and origin != f"http://{self.headers.get('Host', '')}":
                        # a page of another site in the user's browser: the microphone's motion is not its to read
                        self._send(403, b"only the page this server serves may read the stream\n", "text/plain")
                        return
                    self.send_response(101, "Switching Protocols")
                    self.send_header("Upgrade", "websocket")
                    self.send_header("Connection", "Upgrade")
                    self.send_header("Sec-WebSocket-Accept", ws_accept(key))
                    self.end_headers()
                    self.wfile.flush()
                    server._serve_client(self.connection)
                    self.close_connection = True
                else:
                    self._send(404, b"not found\n", "text/plain")

        self._httpd = ThreadingHTTPServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self.host, self.port = host, self._httpd.server_address[1]
        self._thread = threading.Thread(target=self._httpd.serve_forever, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    @property
    def n_clients(self) -> int:
        with self._lock:
            return len(self._clients)

    def _serve_client(self, conn):
        q: queue.Queue = queue.Queue(maxsize=CLIENT_QUEUE)
        q.put(ws_text(json.dumps({"info": self.info})))
        with self._lock:
            if self._closing:
                q.put(None)
            else:
                self._clients.append(q)
        conn.settimeout(5.0)
        try:
            while True:
                try:
                    msg = q.get(timeout=0.5)
                except queue.Empty:
                    with self._lock:
                        gone = q not in self._clients           # dropped for falling behind
                    if gone or self._closing:
                        msg = None
                    else:
                        continue
                if msg is None:
                    try:                                   # a close frame, status 1001 (going away)
                        conn.sendall(b"\x88\x02\x03\xe9")
                    except OSError:
                        pass
                    return
                conn.sendall(msg)
        except OSError:                                    # the client went: the stream goes on without it
            return
        finally:
            with self._lock:
                if q in self._clients:
                    self._clients.remove(q)

    def send(self, frame: dict):
        """Broadcast one frame to every client (never blocks: a client too far behind is dropped)."""
        msg = ws_text(json_line(frame))
        with self._lock:
            clients = list(self._clients)
        for q in clients:
            try:
                q.put_nowait(msg)
            except queue.Full:
                with self._lock:
                    if q in self._clients:
                        self._clients.remove(q)
                        self.dropped += 1

    def close(self, timeout: float = 2.0):
        """Tell the clients the stream has ended (a close frame after their last frames), then stop."""
        with self._lock:
            self._closing = True
            clients = list(self._clients)
        for q in clients:
            try:
                q.put(None, timeout=0.1)
            except queue.Full:
                pass
        deadline = time.monotonic() + timeout
        while self.n_clients and time.monotonic() < deadline:
            time.sleep(0.02)
        self._httpd.shutdown()
        self._httpd.server_close()


def _osc_string(s: str) -> bytes:
    b = s.encode("utf-8") + b"\0"
    return b + b"\0" * (-len(b) % 4)


def osc_message(address: str, *args) -> bytes:
    """An OSC 1.0 message with string and float32 arguments."""
    tags = "," + "".join("s" if isinstance(a, str) else "f" for a in args)
    body = b"".join(_osc_string(a) if isinstance(a, str) else struct.pack(">f", float(a)) for a in args)
    return _osc_string(address) + _osc_string(tags) + body


def osc_bundle(messages) -> bytes:
    """An OSC bundle (time tag 1: immediately) of messages."""
    return _osc_string("#bundle") + struct.pack(">Q", 1) + b"".join(struct.pack(">i", len(m)) + m for m in messages)


class VMCSender:
    """Per frame, one OSC bundle of VMC blendshape messages to ``host:port`` over UDP (see the module
    docstring); nobody listening is not an error (UDP)."""

    def __init__(self, host: str, port: int):
        try:
            self.address = (socket.gethostbyname(host), int(port))
        except (OSError, ValueError) as exc:
            raise VsynthError(f"--vmc {host}:{port}: not an address to send to ({exc})") from None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0

    def send(self, frame: dict):
        msgs = [osc_message("/VMC/Ext/Blend/Val", name, w) for name, w in frame["weights"].items()]
        msgs.append(osc_message("/VMC/Ext/Blend/Apply"))
        try:
            self._sock.sendto(osc_bundle(msgs), self.address)
            self.sent += 1
        except OSError:                    # e.g. no route for a moment: the frame is lost, the stream goes on
            pass

    def close(self):
        self._sock.close()


def parse_host_port(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        raise VsynthError(f"{text!r}: give PORT or HOST:PORT") from None
    if not 0 <= p < 65536:
        raise VsynthError(f"{text!r}: a port is 0-65535 (0: any free one)")
    return host or default_host, p


class Stopped(Exception):
    """Raised by an output whose reader has gone (stdout closed): the stream stops cleanly."""


def run_stream(live, chunks, outputs) -> dict:
    """Feed ``chunks`` to a :class:`reports.live.LiveLipSync` and hand every final frame to each of
    ``outputs`` (callables), in order; Ctrl-C or the end of the chunks ends the stream, and the frames made
    final by then are handed out too (:meth:`~reports.live.LiveLipSync.finish`). An output raising
    :class:`Stopped` ends it the same way. Ctrl-C never cuts a frame in half: arriving while a chunk is
    processed or its frames handed out, it takes effect after them. Returns what was done: frames, seconds
    of audio, how it ended, per-frame wall-clock compute times."""
    import signal

    from collections import deque

    ended, frames, compute, failed = "the end of the input", 0, deque(maxlen=100_000), None
    busy = {"now": False, "stop": False}

    def on_sigint(signum, frame):
        if busy["now"] and not busy["stop"]:        # a second Ctrl-C does not wait (a stalled reader of stdout)
            busy["stop"] = True
        else:
            raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)

    def hand(batch):
        nonlocal frames
        for f in batch:
            for out in outputs:
                out(f)
            frames += 1
    try:
        try:
            for chunk in chunks:
                busy["now"] = True
                t0 = time.perf_counter()
                batch = live.push(chunk)
                if batch:
                    compute.append((time.perf_counter() - t0) / len(batch))
                hand(batch)
                busy["now"] = False
                if busy["stop"]:
                    raise KeyboardInterrupt
        except KeyboardInterrupt:
            busy["now"] = True                     # from here on a (first) Ctrl-C waits for the last frames
            ended = "Ctrl-C"
        except VsynthError as exc:                 # the source failed (e.g. a stream cut mid-sample): what it
            busy["now"] = True                     # gave is still lip-synced, then the error is reported
            ended, failed = f"an error of the input ({exc})", exc
        finally:
            busy["now"] = True
            close = getattr(chunks, "close", None)
            if close is not None:
                close()
        hand(live.finish())
    except Stopped:
        ended = "the reader closed the output"
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if failed is not None:
        raise failed
    return {"frames": frames, "seconds": live.audio_seconds, "ended": ended, "compute": list(compute)}
