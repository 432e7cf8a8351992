"""DNS rebinding (issue #43): both servers answer only their own names (reports.hosts.HostCheck), a browser's
Origin only from their own page with its scheme; clients that send no Origin still connect."""

import json
import socket
import urllib.request

import pytest

from reports.hosts import HostCheck


def test_the_names_a_server_answers():
    c = HostCheck("127.0.0.1", 8765)
    for ok in ("127.0.0.1:8765", "localhost:8765", "LOCALHOST.:8765", "[::1]:8765"):
        assert c.host_ok(ok), ok
    for bad in ("evil.example:8765", "127.0.0.1:80", "127.0.0.1", "", None, "127.0.0.1:8765@evil", "[::2]:8765"):
        assert not c.host_ok(bad), bad
    assert c.origin_ok(None) and c.origin_ok("http://localhost:8765")
    for bad in ("https://127.0.0.1:8765", "http://evil.example:8765", "null", "http://127.0.0.1:8765/x",
                "127.0.0.1:8765"):
        assert not c.origin_ok(bad), bad
    lan = HostCheck("127.0.0.1", 8000, allow=["Studio.local"])
    assert lan.host_ok("studio.local:8000") and not HostCheck("127.0.0.1", 8000).host_ok("studio.local:8000")
    every = HostCheck("0.0.0.0", 8000)
    assert every.host_ok("127.0.0.1:8000") and not every.host_ok("evil.example:8000")
    assert "0.0.0.0" not in every.names and "--allow-host" in every.refusal("evil.example:8000")


def _raw(port, host, path="/", origin=None, upgrade=False):
    """The status line of a raw HTTP request with the given Host (urllib would write its own)."""
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}", "Connection: close"]
    if origin:
        lines.append(f"Origin: {origin}")
    if upgrade:
        lines += ["Upgrade: websocket", "Connection: Upgrade", "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
                  "Sec-WebSocket-Version: 13"]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        while b"\r\n" not in data:
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    return data.split(b"\r\n", 1)[0].decode()


def test_the_live_server_refuses_a_rebound_name():
    pytest.importorskip("websockets")
    from reports.lipsync.server import FrameServer

    server = FrameServer({"system": "x", "fps": 25.0}, port=0)
    p = server.port
    try:
        assert " 200 " in _raw(p, f"127.0.0.1:{p}", "/info")
        assert " 101 " in _raw(p, f"localhost:{p}", "/stream", upgrade=True)              # no Origin: not a browser
        assert " 101 " in _raw(p, f"127.0.0.1:{p}", "/stream", f"http://127.0.0.1:{p}", upgrade=True)
        for path, upgrade in (("/", False), ("/info", False), ("/stream", True)):
            assert " 403 " in _raw(p, f"evil.example:{p}", path, f"http://evil.example:{p}", upgrade), path
            assert " 403 " in _raw(p, f"evil.example:{p}", path, None, upgrade), path
        assert " 403 " in _raw(p, f"127.0.0.1:{p}", "/stream", f"https://127.0.0.1:{p}", upgrade=True)
        assert " 403 " in _raw(p, f"127.0.0.1:{p}", "/info", "http://evil.example")
        page = urllib.request.urlopen(server.url + "info", timeout=10)                   # the browser's own way
        assert json.loads(page.read()) == {"system": "x", "fps": 25.0}
    finally:
        server.close()


def test_the_live_server_serves_ipv6_loopback():
    pytest.importorskip("websockets")
    from reports.lipsync.server import FrameServer

    try:
        server = FrameServer({"system": "x", "fps": 25.0}, host="[::1]", port=0)
    except OSError as exc:
        pytest.skip(f"no IPv6 loopback here ({exc})")
    try:
        assert server.url == f"http://[::1]:{server.port}/"
        with socket.create_connection(("::1", server.port), timeout=10) as s:
            s.sendall(f"GET /info HTTP/1.1\r\nHost: [::1]:{server.port}\r\nConnection: close\r\n\r\n".encode())
            assert b" 200 " in s.recv(4096).split(b"\r\n", 1)[0]
    finally:
        server.close()
