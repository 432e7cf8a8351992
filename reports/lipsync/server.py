"""The page, the WebSocket stream and the info of live lip-sync on one local port (``vsynth lipsync --live
--serve [HOST:]PORT``), served by the ``websockets`` library's threading server (the ``live`` extra).

- ``/``: a page that draws the mouth from the frames it receives (``live_page.html``);
- ``/info``: the stream's info as JSON;
- ``/stream``: the frames as a WebSocket, one JSON text message per frame, the first message the stream's
  ``info``. The library does the handshake (a wrong ``Sec-WebSocket-Version`` is refused, never upgraded),
  answers pings and sends its own every 20 s (a client that stops answering is dropped), and closes with the
  closing handshake: when the stream ends, each client gets its last frames, then a close frame (1000).

Up to :data:`MAX_CLIENTS` clients (one more is refused with 503 before the upgrade); one that disconnects,
falls more than :data:`CLIENT_QUEUE` frames behind, or takes no frame for :data:`CLIENT_LAG_S` while frames
wait (it stopped reading: its socket is shut) is dropped and the stream goes on; a connection that has not
finished its handshake after :data:`OPEN_TIMEOUT_S` is closed.

A browser page may read the stream only if it came from this server: every request (the page, the info and
the stream) must name the server in its ``Host`` header and, where it has an
``Origin``, be from the server's own page (:class:`reports.hosts.HostCheck`: the bound address, localhost,
127.0.0.1, [::1], with 0.0.0.0 the machine's own names, and ``--allow-host``'s), else 403; clients that send
no Origin, which are not browsers, connect. So no page of another site the user visits, not even one whose
name is rebound to this machine, can read the microphone's motion.
"""

from __future__ import annotations

import json
import queue
import socket
import threading
import time
from pathlib import Path

from common.errors import VsynthError

CLIENT_QUEUE = 250
"""Frames a WebSocket client may fall behind (10 s at 25 fps) before it is dropped."""
CLIENT_LAG_S = 10.0
"""Seconds a WebSocket client may go without taking a frame while frames wait for it before it is dropped
(its socket shut): one that stops reading fills the network's buffers first, and its sends block."""
MAX_CLIENTS = 64
"""WebSocket clients at once; one more is refused (503) before the upgrade."""
OPEN_TIMEOUT_S = 10.0
"""Seconds a connection has to send its request and finish the handshake (an idle one is closed then)."""
PAGE = Path(__file__).parent / "live_page.html"


def parse_host_port(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``(host, port)`` of ``PORT`` or ``HOST:PORT``.

    Examples
    --------
    >>> parse_host_port("8765"), parse_host_port("0.0.0.0:9000")
    (('127.0.0.1', 8765), ('0.0.0.0', 9000))
    """
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        raise VsynthError(f"{text!r}: give PORT or HOST:PORT") from None
    if not 0 <= p < 65536:
        raise VsynthError(f"{text!r}: a port is 0-65535 (0: any free one)")
    return host or default_host, p


def _websockets():
    try:
        from websockets.datastructures import Headers
        from websockets.exceptions import ConnectionClosed
        from websockets.http11 import Response
        from websockets.sync.server import serve
    except ImportError:
        raise VsynthError("--serve needs the websockets package: pip install 'vsynth[live]'") from None
    return serve, Response, Headers, ConnectionClosed


class FrameServer:
    """The page, the WebSocket stream and the info of a live stream on ``host:port`` (see the module
    docstring); ``port`` 0 picks a free one (:attr:`port`).

    Parameters
    ----------
    info : dict, the stream's info (the first message of every client, and ``/info``)
    host : str
    port : int
    """

    def __init__(self, info: dict, host: str = "127.0.0.1", port: int = 0, allow=()):
        from reports.hosts import HostCheck

        serve, self._Response, self._Headers, self._Closed = _websockets()
        self.info = info
        self._clients: list[queue.Queue] = []
        self._conns: dict = {}                    # queue -> (its connection, when it last took a frame)
        self._lock = threading.Lock()
        self._closing = False
        self.dropped = 0
        bare = host.strip("[]")
        v6 = ":" in bare
        sock = socket.create_server((bare, port), family=socket.AF_INET6 if v6 else socket.AF_INET)
        self.host, self.port = f"[{bare}]" if v6 else host, sock.getsockname()[1]
        self.hosts = HostCheck(host, self.port, allow)
        self._server = serve(self._client, sock=sock, origins=self.hosts.origins("http"), process_request=self._http,
                             compression=None, server_header=None, open_timeout=OPEN_TIMEOUT_S)
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    @property
    def n_clients(self) -> int:
        with self._lock:
            return len(self._clients)

    def _http(self, connection, request):
        """A foreign ``Host`` or ``Origin`` refused (403); ``/`` and ``/info`` answered over plain HTTP;
        ``/stream`` goes on to the WebSocket handshake."""
        path = request.path.split("?", 1)[0]
        host, origin = request.headers.get("Host"), request.headers.get("Origin")
        if not self.hosts.host_ok(host) or not self.hosts.origin_ok(origin, "http"):
            body = (self.hosts.refusal(host) if not self.hosts.host_ok(host)
                    else f"requests from {origin} are refused: open the page this server serves\n").encode()
            headers = self._Headers([("Content-Type", "text/plain; charset=utf-8"), ("Content-Length", str(len(body))),
                                     ("Connection", "close")])
            return self._Response(403, "Forbidden", headers, body)
        if path == "/stream":
            if self.n_clients >= MAX_CLIENTS:
                body = f"{MAX_CLIENTS} clients are watching already; try again later\n".encode()
                headers = self._Headers([("Content-Type", "text/plain; charset=utf-8"),
                                         ("Content-Length", str(len(body))), ("Retry-After", "10"),
                                         ("Connection", "close")])
                return self._Response(503, "Service Unavailable", headers, body)
            return None
        if path == "/":
            body, kind, code = PAGE.read_bytes(), "text/html; charset=utf-8", 200
        elif path == "/info":
            body, kind, code = json.dumps(self.info).encode(), "application/json", 200
        else:
            body, kind, code = b"not found\n", "text/plain", 404
        headers = self._Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                                 ("Cache-Control", "no-store"), ("Connection", "close")])
        return self._Response(code, "OK" if code == 200 else "Not Found", headers, body)

    def _client(self, connection):
        q: queue.Queue = queue.Queue(maxsize=CLIENT_QUEUE)
        q.put(json.dumps({"info": self.info}))
        with self._lock:
            if self._closing:
                q.put(None)
            else:
                self._clients.append(q)
                self._conns[q] = [connection, time.monotonic()]
        try:
            while True:
                try:
                    msg = q.get(timeout=0.5)
                except queue.Empty:
                    with self._lock:
                        gone = q not in self._clients           # dropped for falling behind
                        if q in self._conns:                    # caught up: nothing waits for it
                            self._conns[q][1] = time.monotonic()
                    if gone or self._closing:
                        return                                  # the library closes it (1000)
                    continue
                if msg is None:
                    return
                connection.send(msg)
                with self._lock:
                    if q in self._conns:
                        self._conns[q][1] = time.monotonic()
        except (self._Closed, OSError):                         # the client went: the stream goes on without it
            return
        finally:
            with self._lock:
                if q in self._clients:
                    self._clients.remove(q)
                self._conns.pop(q, None)

    def send(self, frame: dict):
        """Broadcast one frame to every client (never blocks: a client too far behind is dropped)."""
        msg = json.dumps(frame, separators=(",", ":"))
        now = time.monotonic()
        with self._lock:
            clients = list(self._clients)
            stalled = [q for q in clients if q in self._conns and not q.empty()
                       and now - self._conns[q][1] > CLIENT_LAG_S]
        for q in clients:
            if q in stalled:
                self._drop(q, stalled=True)
                continue
            try:
                q.put_nowait(msg)
            except queue.Full:
                self._drop(q)

    def _drop(self, q, stalled: bool = False) -> None:
        """Drop a client too far behind from the broadcast; one whose send is stalled (it stopped reading, the
        network's buffers are full: no close frame can reach it) has its socket shut, which ends that send;
        the others get the closing handshake (1000) once their frames are out."""
        with self._lock:
            if q not in self._clients:
                return
            self._clients.remove(q)
            self.dropped += 1
            conn = self._conns.get(q, [None])[0]
        if stalled and conn is not None:
            try:
                conn.socket.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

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
        self._server.shutdown()
        self._thread.join(timeout=timeout)
