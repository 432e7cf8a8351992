"""Live lip-sync (reports.lipsync.live, reports.lipsync.sources, ``vsynth lipsync --live``): frames final as they come, never
revised, the same however the sound is chunked, the same track as offline; the sources' errors; the
WebSocket stream (a raw-socket client, and the page in headless Chromium); VMC over OSC."""

import base64
import hashlib
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, wav_bytes

from common.errors import VsynthError


@pytest.fixture(scope="module")
def system(shipped_sound):
    return shipped_sound


@pytest.fixture(scope="module")
def line(speech):
    """The committed recording with half a second of a quiet room (noise at RMS 30) either side."""
    rng = np.random.default_rng(0)
    room = lambda n: np.round(rng.normal(0, 30, n)).astype(np.int16)      # noqa: E731
    return np.concatenate([room(3200), speech, room(3200)])


def _stream(system, samples, sizes=None, seed=0, **kw):
    """All frames of a stream fed in chunks (random sizes 1..sizes, or one piece), and each push's frames."""
    from reports.lipsync.live import LiveLipSync

    live = LiveLipSync(system, **kw)
    rng = np.random.default_rng(seed)
    pushes, pos = [], 0
    while pos < len(samples):
        n = len(samples) if sizes is None else int(rng.integers(1, sizes + 1))
        pushes.append((pos + n, live.push(samples[pos:pos + n])))
        pos += n
    pushes.append((len(samples), live.finish()))
    return [f for _, b in pushes for f in b], pushes, live


def test_random_chunks_give_the_frames_of_one_piece_each_once_in_order(system, speech):
    one, _, _ = _stream(system, speech)
    for seed, size in ((1, 7), (2, 1000), (3, 5000)):
        chunked, _, _ = _stream(system, speech, sizes=size, seed=seed)
        assert chunked == one                                   # every key, bit for bit
    assert [f["frame"] for f in one] == list(range(len(one)))
    from reports.lipsync.live import offline_frames

    assert len(one) == offline_frames(len(speech), system.fps)


def test_a_frame_once_out_does_not_depend_on_what_comes_after(system, speech):
    """A prefix of the stream gives exactly the frames the whole stream gives for that time: nothing out is
    ever revised (the stream cut short at each of three points, its frames before the cut compared)."""
    whole, pushes, live = _stream(system, speech, sizes=3000, seed=4)
    for cut in (len(speech) // 4, len(speech) // 2, 3 * len(speech) // 4):
        _, part, _ = _stream(system, speech[:cut], sizes=3000, seed=4)
        out_before_finish = [f for _, b in part[:-1] for f in b]
        assert len(out_before_finish) >= cut / 16000 * system.fps - live.lookahead - 2
        assert out_before_finish == whole[:len(out_before_finish)]
    # each frame waited for no more than its lookahead: out once the audio clock passed its 'ready' time,
    # and 'ready' is at most the lookahead (plus the frame and half a window) after the frame's start
    for clock, batch in pushes[:-1]:
        for f in batch:
            assert f["ready"] <= clock / 16000 + 1e-9
            assert f["ready"] - f["time"] <= (live.lookahead + 1) / system.fps + 0.0125 + 0.02 + 1e-9


def test_the_live_track_is_the_offline_track(system, speech):
    from reports.lipsync.timing import time_sound

    frames, _, _ = _stream(system, speech, sizes=2000, aam=True)
    utt = time_sound(speech, system, None, "speech.wav").utterance
    offline = system.for_animation(system.predict([utt])[0])          # what the offline exports show
    live = np.array([f["aam"] for f in frames], np.float32)
    assert live.shape == offline.shape
    assert np.allclose(live, offline, atol=1e-3 * np.abs(offline).max())


@pytest.mark.parametrize("n", [100, 399, 400, 561, 16000, 16001, 23457])
def test_short_and_odd_lengths_give_the_offline_number_of_frames(system, n):
    from reports.lipsync.live import offline_frames
    from reports.lipsync.timing import time_sound

    x = np.round(np.random.default_rng(n).normal(0, 2000, n)).astype(np.int16)
    utt = time_sound(x, system, None, "x.wav").utterance
    assert offline_frames(n, system.fps) == utt.n_frames
    frames, _, _ = _stream(system, x, sizes=333)
    assert len(frames) == utt.n_frames


def test_the_quiet_room_around_the_line_is_rest(system, line):
    speech = line
    frames, _, _ = _stream(system, speech, sizes=320)
    shapes = "".join(f["shape"] for f in frames)
    fps = system.fps
    lead, tail = shapes[int(0.1 * fps):int(0.4 * fps)], shapes[-int(0.4 * fps):]
    assert set(lead) == {"X"} and set(tail) == {"X"}, shapes
    assert len(set(shapes)) >= 3
    # weights are measured from the rest seen so far: over the room's frames (those the mapper's 0.28 s of left
    # context no longer reaches from the speech) every weight's median stays low, while speech opens the jaw.
    # (The shipped model widens its motion to a real face's spread, pauses' small wobbles with it; on GRID's
    # own pauses the medians stay under 0.02, on espeak's voice in synthetic noise under 0.1.)
    seconds = len(speech) / 16000
    room = [f for f in frames if f["time"] < 0.45 or f["time"] >= seconds - 0.5 + 0.28]
    talk = [f for f in frames if 0.6 <= f["time"] < seconds - 0.6]
    assert max(np.median([f["weights"][n] for f in room]) for n in room[0]["weights"]) < 0.1
    jaw_room, jaw_talk = ([f["weights"]["jawOpen"] for f in fs] for fs in (room, talk))
    assert np.percentile(jaw_talk, 95) > 0.2 and np.percentile(jaw_talk, 95) > 2 * np.percentile(jaw_room, 95)
    assert all(0.0 <= w <= 1.0 for f in frames for w in f["weights"].values())


def test_a_system_on_phones_cannot_run_live(system):
    from reports.lipsync.live import LiveLipSync
    from reports.lipsync.system import LipSyncSystem
    from reports.model_folder import TrainedSystem
    from reports.systems import estimator

    on_phones = TrainedSystem({"system": "DNN_PH", "fps": 25.0}, estimator("DNN_PH"), system.aam)
    with pytest.raises(VsynthError, match="cannot run live.*sound"):
        LiveLipSync(LipSyncSystem(on_phones))


def test_int16_only_and_no_pushing_after_the_end(system):
    from reports.lipsync.live import LiveLipSync

    live = LiveLipSync(system)
    with pytest.raises(VsynthError, match="16-bit"):
        live.push(np.zeros(100, np.float32))
    assert live.finish() == []                    # nothing heard: no frames
    with pytest.raises(VsynthError, match="ended"):
        live.push(np.zeros(10, np.int16))


# --- sources --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("failure, match", [(ImportError("No module named 'sounddevice'"), "sounddevice.*vsynth\\[live\\]"),
                                            (OSError("PortAudio library not found"), "PortAudio is not installed")])
def test_no_microphone_is_a_clear_error(monkeypatch, failure, match):
    import builtins

    from reports.lipsync.sources import from_microphone

    real = builtins.__import__

    def no_sounddevice(name, *a, **k):
        if name == "sounddevice":
            raise failure
        return real(name, *a, **k)
    monkeypatch.setattr(builtins, "__import__", no_sounddevice)
    with pytest.raises(VsynthError, match=match):
        next(from_microphone(320))


def test_a_microphone_that_cannot_open_is_a_clear_error(monkeypatch):
    import types

    from reports.lipsync.sources import from_microphone

    def refuse(**kw):
        raise RuntimeError("Error querying device -1")
    monkeypatch.setitem(sys.modules, "sounddevice", types.SimpleNamespace(InputStream=refuse))
    with pytest.raises(VsynthError, match="no audio input device.*Error querying device -1"):
        next(from_microphone(320))


def test_realtime_file_releases_chunks_against_the_clock(tmp_path):
    from common.audio import write_wav
    from reports.lipsync.sources import from_file_realtime

    write_wav(tmp_path / "a.wav", np.zeros(16000, np.int16), 16000)
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s + 0.001                      # each wake-up a millisecond late: no drift may build up
    chunks = list(from_file_realtime(tmp_path / "a.wav", 1600, clock=lambda: now[0], sleep=sleep))
    assert sum(len(c) for c in chunks) == 16000 and len(chunks) == 10
    assert now[0] - 100.0 == pytest.approx(1.0, abs=0.002)


# --- the command line ----------------------------------------------------------------------------------------------

def _vsynth(*args, stdin=None, timeout=120):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([str(Path(sys.executable).parent / "vsynth"), "lipsync", *map(str, args)], input=stdin,
                          capture_output=True, env=env, cwd=ROOT, timeout=timeout)


@pytest.mark.slow
def test_live_from_stdin_writes_one_json_line_per_frame(speech, system):
    r = _vsynth("--live", "-", stdin=wav_bytes(speech))
    assert r.returncode == 0, r.stderr.decode()
    lines = [json.loads(x) for x in r.stdout.decode().splitlines()]
    from reports.lipsync.live import offline_frames

    assert [f["frame"] for f in lines] == list(range(offline_frames(len(speech), system.fps)))
    assert set(lines[0]) >= {"frame", "time", "shape", "weights", "ready"} and "jawOpen" in lines[0]["weights"]
    assert b"lookahead" in r.stderr
    bad = _vsynth("--live", "-", stdin=wav_bytes(np.zeros(100, np.int16), rate=8000))
    assert bad.returncode != 0 and b"stdin: a WAV of 8000 Hz" in bad.stderr and not bad.stdout


@pytest.mark.slow
def test_a_reader_that_goes_away_ends_the_stream_cleanly(speech):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.Popen([str(Path(sys.executable).parent / "vsynth"), "lipsync", "--live", "-"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT)
    p.stdin.write(wav_bytes(speech))
    p.stdin.close()
    p.stdout.readline()
    p.stdout.close()                           # e.g. `| head -1`
    err = p.stderr.read().decode()
    p.stderr.close()
    assert p.wait(timeout=120) == 0
    assert "Traceback" not in err and "reader closed" in err


# --- the socket, the page, VMC --------------------------------------------------------------------------------------

def _ws_connect(port):
    """A raw socket through the WebSocket handshake (for a client that never reads)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /stream HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    accept = base64.b64encode(hashlib.sha1((key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11").encode()).digest())
    assert b" 101 " in head.split(b"\r\n")[0] and accept in head          # RFC 6455's accept, computed here
    return s


def _ws_messages(s):
    """Text messages until the server's close frame, and its close code."""
    def exact(n):
        out = b""
        while len(out) < n:
            got = s.recv(n - len(out))
            if not got:
                raise EOFError
            out += got
        return out
    out = []
    while True:
        b0, b1 = exact(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack("!H", exact(2))[0]
        elif n == 127:
            n = struct.unpack("!Q", exact(8))[0]
        payload = exact(n)
        if b0 & 0x0F == 0x8:
            return out
        out.append(json.loads(payload))


def test_websocket_clients_get_every_frame_and_one_leaving_stops_nothing(system, speech):
    """Two clients of the websockets library (not ours): one leaves at once, the other gets the info, every
    frame, a pong for its ping and, when the stream ends, the closing handshake with code 1000."""
    from websockets.exceptions import ConnectionClosedOK
    from websockets.sync.client import connect

    from reports.lipsync.live import LiveLipSync, run_stream
    from reports.lipsync.server import FrameServer

    live = LiveLipSync(system)
    server = FrameServer({"system": system.name, "fps": system.fps}, port=0)
    url = f"ws://127.0.0.1:{server.port}/stream"
    got, ended, mine = [], [], []
    with connect(url, open_timeout=10) as stays:
        with connect(url, open_timeout=10):
            deadline = time.time() + 10
            while server.n_clients < 2 and time.time() < deadline:
                time.sleep(0.01)
        assert stays.ping().wait(timeout=5)                              # the library's pong

        def read():
            try:
                for msg in stays:
                    got.append(json.loads(msg))
            except ConnectionClosedOK:
                pass
            ended.append(stays.close_code)
        reader = threading.Thread(target=read)
        reader.start()
        chunks = (speech[a:a + 320] for a in range(0, len(speech), 320))
        done = run_stream(live, chunks, [mine.append, server.send])
        server.close()
        reader.join(timeout=20)
    assert got[0] == {"info": {"system": system.name, "fps": system.fps}}
    assert got[1:] == json.loads(json.dumps(mine)) and done["frames"] == len(mine) > 50
    assert ended == [1000]


def test_the_page_and_the_info_come_over_plain_http(system):
    import urllib.request

    from reports.lipsync.server import FrameServer

    server = FrameServer({"system": "x", "fps": 25.0}, port=0)
    try:
        page = urllib.request.urlopen(server.url, timeout=10)
        assert page.status == 200 and page.headers["Content-Type"].startswith("text/html")
        assert b"new WebSocket" in page.read()
        info = urllib.request.urlopen(server.url + "info", timeout=10)
        assert json.loads(info.read()) == {"system": "x", "fps": 25.0}
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(server.url + "nothing", timeout=10)
    finally:
        server.close()


def test_vmc_messages_are_osc_bundles_of_blendshapes():
    from reports.lipsync.vmc import VMCSender

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5)
    tx = VMCSender("127.0.0.1", rx.getsockname()[1])
    tx.send({"weights": {"jawOpen": 0.5, "mouthClose": 0.25}})
    data = rx.recv(65536)
    tx.close()
    rx.close()
    assert data.startswith(b"#bundle\0")
    pos, msgs = 16, []
    while pos < len(data):
        n = struct.unpack(">i", data[pos:pos + 4])[0]
        msgs.append(data[pos + 4:pos + 4 + n])
        pos += 4 + n

    def parse(m):
        def string(at):
            end = m.index(b"\0", at)
            return m[at:end].decode(), (end + 4) & ~3
        addr, at = string(0)
        tags, at = string(at)
        args = []
        for t in tags[1:]:
            if t == "s":
                v, at = string(at)
            else:
                v, at = struct.unpack(">f", m[at:at + 4])[0], at + 4
            args.append(v)
        return addr, args
    assert [parse(m) for m in msgs] == [("/VMC/Ext/Blend/Val", ["jawOpen", 0.5]),
                                        ("/VMC/Ext/Blend/Val", ["mouthClose", 0.25]), ("/VMC/Ext/Blend/Apply", [])]


@pytest.mark.slow
def test_the_page_draws_frames_it_receives_over_the_local_socket_in_chromium(system, speech, chromium):
    browser, driver = chromium
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from reports.lipsync.live import LiveLipSync, run_stream
    from reports.lipsync.server import FrameServer

    live = LiveLipSync(system)
    server = FrameServer({"system": system.name, "fps": system.fps, "lookahead_s": live.lookahead_s}, port=0)
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    try:
        drv.get(server.url)
        deadline = time.time() + 30
        while server.n_clients < 1 and time.time() < deadline:
            time.sleep(0.05)
        assert server.n_clients == 1, "the page did not connect"
        sent = []
        run_stream(live, (speech[a:a + 320] for a in range(0, len(speech), 320)), [sent.append, server.send])
        server.close()
        deadline = time.time() + 30
        while not drv.execute_script("return window.vsynth.closed") and time.time() < deadline:
            time.sleep(0.05)
        state = drv.execute_script("return window.vsynth")
        assert state["frames"] == len(sent) and state["last"]["frame"] == sent[-1]["frame"]
        assert state["info"]["system"] == system.name
        assert drv.find_element("id", "shape").text == sent[-1]["shape"]
        # the mouth was drawn: the canvas holds lip-coloured pixels
        lip = drv.execute_script(
            "const c = document.getElementById('mouth'), d = c.getContext('2d').getImageData(0, 0, c.width, "
            "c.height).data; let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] === 0xa8 && "
            "d[i + 1] === 0x42) n++; return n;")
        assert lip > 500
    finally:
        drv.quit()


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_flushes_what_is_final(speech, tmp_path):
    import signal

    from common.audio import write_wav

    write_wav(tmp_path / "line.wav", np.concatenate([speech] * 3), 16000)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.Popen([str(Path(sys.executable).parent / "vsynth"), "lipsync", "--live", "--realtime",
                          str(tmp_path / "line.wav")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                         cwd=ROOT)
    first = [p.stdout.readline() for _ in range(5)]
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    lines = [json.loads(x) for x in first + out.splitlines()]
    assert p.returncode == 0, err.decode()
    assert [f["frame"] for f in lines] == list(range(len(lines)))          # none lost, none twice
    assert b"stopped by Ctrl-C" in err and b"Traceback" not in err
    assert len(lines) < 3 * len(speech) / 16000 * 25 - 10                  # it did stop early


def test_the_microphone_source_yields_what_the_device_records(monkeypatch):
    """sounddevice's callback API, faked: blocks recorded on the device's thread come out in order."""
    import types

    from reports.lipsync.sources import from_microphone

    made = {}

    class FakeStream:
        def __init__(self, samplerate, channels, dtype, blocksize, device, callback):
            assert (samplerate, channels, dtype) == (16000, 1, "int16")
            made.update(blocksize=blocksize, callback=callback, stopped=False)

        def start(self):
            def record():
                for k in range(5):
                    made["callback"](np.full((made["blocksize"], 1), k, np.int16), made["blocksize"], None, None)
            threading.Thread(target=record).start()

        def stop(self):
            made["stopped"] = True

        def close(self):
            pass
    monkeypatch.setitem(sys.modules, "sounddevice", types.SimpleNamespace(InputStream=FakeStream))
    mic = from_microphone(320)
    blocks = [next(mic) for _ in range(5)]
    mic.close()
    assert [int(b[0]) for b in blocks] == list(range(5)) and all(len(b) == 320 for b in blocks)
    assert made["stopped"]


def test_a_page_of_another_site_may_not_read_the_stream():
    from reports.lipsync.server import FrameServer

    server = FrameServer({"system": "x"}, port=0)
    try:
        s = socket.create_connection(("127.0.0.1", server.port), timeout=10)
        s.sendall((f"GET /stream HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\n"
                   f"Origin: http://example.com\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        assert s.recv(200).split(b"\r\n")[0].endswith(b"403 Forbidden")
        s.close()
    finally:
        server.close()


def test_a_client_too_far_behind_is_dropped_and_closed(monkeypatch):
    from reports.lipsync import server as live_server

    monkeypatch.setattr(live_server, "CLIENT_QUEUE", 2)
    server = live_server.FrameServer({"system": "x"}, port=0)
    s = _ws_connect(server.port)                       # it never reads while the frames pile up
    deadline = time.time() + 10
    while server.n_clients < 1 and time.time() < deadline:
        time.sleep(0.01)
    for k in range(3000):
        server.send({"frame": k, "pad": "x" * 2000})
    assert server.dropped == 1 and server.n_clients == 0
    got = []
    try:
        got = _ws_messages(s)                          # what it had, then the close frame
    finally:
        s.close()
        server.close()
    assert got[0] == {"info": {"system": "x"}}


def test_a_source_that_fails_still_gets_its_frames_out_first(system, speech):
    from reports.lipsync.live import LiveLipSync, run_stream

    def chunks():
        yield speech[:16000]
        raise VsynthError("stdin: ended in the middle of a sample")
    out = []
    with pytest.raises(VsynthError, match="middle of a sample"):
        run_stream(LiveLipSync(system), chunks(), [out.append])
    assert [f["frame"] for f in out] == list(range(25))          # the whole second, to its last frame




@pytest.mark.slow
def test_a_client_that_stops_reading_is_dropped_after_the_lag_and_the_others_go_on(monkeypatch):
    """Issue #43: a client that never reads fills the network's buffers, then its sends block; it is dropped
    once it has taken no frame for CLIENT_LAG_S (here 1 s) and its connection shut, while a reader keeps
    every frame."""
    from reports.lipsync import server as live_server

    monkeypatch.setattr(live_server, "CLIENT_LAG_S", 1.0)
    server = live_server.FrameServer({"system": "x"}, port=0)
    stuck, reader = _ws_connect(server.port), _ws_connect(server.port)
    got = []
    reading = threading.Thread(target=lambda: got.extend(_ws_messages(reader)), daemon=True)
    reading.start()
    try:
        deadline = time.time() + 10
        while server.n_clients < 2 and time.time() < deadline:
            time.sleep(0.01)
        for k in range(400):                                   # 8 s of 20 kB frames at 50 a second
            server.send({"frame": k, "pad": "x" * 20000})
            time.sleep(0.02)
        assert server.dropped == 1 and server.n_clients == 1   # the one that stopped, within the 8 s
        server.close()
        reading.join(timeout=20)
    finally:
        stuck.close()
        reader.close()
    assert [f["frame"] for f in got[1:]] == list(range(400))


@pytest.mark.slow
def test_the_stream_refuses_a_client_over_the_cap_and_closes_an_idle_connection(monkeypatch):
    from reports.lipsync import server as live_server

    monkeypatch.setattr(live_server, "MAX_CLIENTS", 1)
    monkeypatch.setattr(live_server, "OPEN_TIMEOUT_S", 1.0)
    server = live_server.FrameServer({"system": "x"}, port=0)
    try:
        first = _ws_connect(server.port)
        deadline = time.time() + 10
        while server.n_clients < 1 and time.time() < deadline:
            time.sleep(0.01)
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
            s.sendall((f"GET /stream HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nUpgrade: websocket\r\n"
                       f"Connection: Upgrade\r\nSec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\n"
                       f"Sec-WebSocket-Version: 13\r\n\r\n").encode())
            assert b" 503 " in s.recv(200).split(b"\r\n")[0]
        idle = socket.create_connection(("127.0.0.1", server.port), timeout=10)   # connects, never asks
        t0 = time.time()
        assert idle.recv(100) == b"" and time.time() - t0 < 5                    # closed by the server
        idle.close()
        first.close()
    finally:
        server.close()


@pytest.mark.slow
def test_clients_that_reset_after_the_handshake_leave_no_traceback(capfd):
    """Issue #43: 59 tracebacks for 60 resets on the hand-written server; none now, and the stream goes on."""
    import struct

    from reports.lipsync.server import FrameServer

    server = FrameServer({"system": "x"}, port=0)
    try:
        for _ in range(20):
            s = _ws_connect(server.port)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))    # close = RST
            s.close()
        for k in range(25):
            server.send({"frame": k})
            time.sleep(0.02)
        reader = _ws_connect(server.port)
        for _ in range(50):                                     # (it joins the broadcast a moment after its 101)
            server.send({"frame": 99})
            time.sleep(0.02)
        server.close()
        got = _ws_messages(reader)
        reader.close()
    finally:
        server.close()
    assert {"frame": 99} in got
    out, err = capfd.readouterr()
    assert "Traceback" not in err and "Error" not in err, err


@pytest.mark.slow
def test_a_reader_after_a_quiet_spell_is_not_taken_for_a_stalled_one(monkeypatch):
    """No frames for longer than CLIENT_LAG_S is no lag: a reader that has taken all there was stays."""
    from reports.lipsync import server as live_server

    monkeypatch.setattr(live_server, "CLIENT_LAG_S", 0.5)
    server = live_server.FrameServer({"system": "x"}, port=0)
    reader = _ws_connect(server.port)
    try:
        deadline = time.time() + 10
        while server.n_clients < 1 and time.time() < deadline:
            time.sleep(0.01)
        time.sleep(1.5)                                        # nothing to send for three lags
        for k in range(10):
            server.send({"frame": k})
            time.sleep(0.02)
        assert server.dropped == 0 and server.n_clients == 1
        server.close()
        got = _ws_messages(reader)
    finally:
        reader.close()
        server.close()
    assert [f["frame"] for f in got[1:]] == list(range(10))
