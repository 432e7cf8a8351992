"""``vsynth listen serve``: the preference test as a web application (Flask, served by waitress).

Why Flask and waitress: the application is a page and a few JSON endpoints over SQLite, which is
synchronous by nature, so a small, long-maintained WSGI framework (Flask, Pallets) fits better than an async
stack; waitress is a pure-Python production WSGI server with a thread pool, no C build, on every platform, so
a researcher can run the study on a laptop or a lab server alike.

Endpoints (the participant is identified only by the token cookie that ``/api/start`` sets; nothing in a
request body can name another participant):

- ``GET /``: the page;
- ``GET /api/study``: whether the study needs a participant code;
- ``POST /api/start`` ``{"code": str?}``: a new participant (or the current one, if the cookie is valid; or
  the one a code already started). A study with codes admits only a valid code's holder (403 otherwise); new
  participants are rate-limited per client address (429 with Retry-After);
- ``GET /api/trial``: progress and the next trial (two opaque stimulus URLs), or ``done``; the trial's first
  serving time is recorded;
- ``POST /api/answer`` ``{"index": int, "choice": "left" | "right", "response_ms": int?}``: 200 when stored,
  409 if that trial is already answered or is not the current one, 400 for a malformed or out-of-range body,
  401 without a participant;
- ``GET /stimuli/KEY.mp4``: only the study's own stimuli (looked up by key, resolved inside the study's
  stimuli folder), with range requests for the video element; each participant's first fetch is recorded.

A database that cannot be written now (another process's lock, a full disk) is a JSON 503 with Retry-After,
never a hang or an HTML 500. Responses carry a Content-Security-Policy (the page's own inline script and
style by hash, media from this origin only, no framing). Every request must name the server in its ``Host``
header (:class:`reports.hosts.HostCheck`: the bound address, localhost, 127.0.0.1, [::1], with 0.0.0.0 the
machine's own names, and ``--allow-host``'s; a page whose domain is rebound to this machine is refused, 403),
and a POST whose ``Origin`` is not this server's own page (its scheme, name and port) is refused (403).
"""

from __future__ import annotations

import base64
import hashlib
import ipaddress
import re
import threading
import time
from importlib import resources
from pathlib import Path

from common.errors import VsynthError

from .store import AlreadyAnswered, NotYourTrial, Store, StorageError
from .study import Study

COOKIE = "vsynth_participant"
MAX_INDEX = 2 ** 31 - 1


class RateLimit:
    """At most ``per_minute`` events per key in any minute (a token bucket refilled continuously)."""

    def __init__(self, per_minute: float):
        self.rate = float(per_minute) / 60.0
        self.capacity = max(1.0, float(per_minute))
        self.buckets: dict[str, tuple[float, float]] = {}
        self.lock = threading.Lock()

    def take(self, key: str) -> float:
        """0 if an event of ``key`` may happen now (and count it), else the seconds until one may."""
        now = time.monotonic()
        with self.lock:
            tokens, last = self.buckets.get(key, (self.capacity, now))
            tokens = min(self.capacity, tokens + (now - last) * self.rate)
            if tokens >= 1:
                self.buckets[key] = (tokens - 1, now)
                return 0.0
            self.buckets[key] = (tokens, now)
            return (1 - tokens) / self.rate if self.rate > 0 else 60.0


def _csp(page: str) -> str:
    """The page's Content-Security-Policy: its own inline script and style allowed by their SHA-256, media,
    requests and images from this origin only, no framing."""
    def hashes(tag):
        found = re.findall(rf"<{tag}>(.*?)</{tag}>", page, re.S)
        return " ".join("'sha256-" + base64.b64encode(hashlib.sha256(b.encode()).digest()).decode() + "'"
                        for b in found) or "'none'"
    return (f"default-src 'none'; script-src {hashes('script')}; style-src {hashes('style')}; media-src 'self'; "
            f"connect-src 'self'; img-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def create_app(study_dir, start_rate: float = 10.0):
    """The Flask app of a study; ``start_rate``: new participants per minute per client address."""
    from flask import Flask, Response, jsonify, request, send_file

    study = Study.load(study_dir)
    store = Store(Path(study_dir) / "responses.sqlite", study.study_id)
    page = resources.files("reports.listen").joinpath("static/index.html").read_text()
    csp = _csp(page)
    starts = RateLimit(start_rate)
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = 4096

    def error(status, message, retry: float | None = None):
        resp = jsonify({"error": message})
        resp.status_code = status
        if retry is not None:
            resp.headers["Retry-After"] = str(max(1, int(retry + 0.999)))
        return resp

    @app.errorhandler(StorageError)
    def storage(exc):
        app.logger.warning("storage: %s", exc)
        return error(503, "the study cannot store answers right now; try again in a moment", retry=2)

    def current():
        return store.participant(request.cookies.get(COOKIE))

    @app.before_request
    def same_origin():
        hosts = app.config.get("VSYNTH_HOSTS")          # set by serve() once the port is bound
        if hosts is not None and not hosts.host_ok(request.headers.get("Host")):
            return error(403, hosts.refusal(request.headers.get("Host")).strip())
        if request.method == "POST":
            origin = request.headers.get("Origin")
            if hosts is not None and not hosts.origin_ok(origin, "http"):
                return error(403, "requests from another site are refused")
            if hosts is None and origin is not None and origin.split("://", 1)[-1] != request.host:
                return error(403, "requests from another site are refused")
        return None

    @app.get("/")
    def index():
        return Response(page, mimetype="text/html")

    @app.get("/api/study")
    def about():
        return jsonify({"needs_code": study.codes is not None})

    @app.post("/api/start")
    def start():
        pid = current()
        if pid is not None:
            token = request.cookies.get(COOKIE)
        else:
            body = request.get_json(silent=True) if request.data else {}
            if not isinstance(body, dict):
                return error(400, "expected a JSON object {code}")
            code_hash = None
            if study.codes is not None:
                code_hash = study.code_hash(body.get("code"))
                if code_hash is None:
                    return error(403, "that participant code is not valid for this study")
            wait = starts.take(request.remote_addr or "?")
            if wait:
                return error(429, "too many new participants from this address; wait a little", retry=wait)
            pid, token = store.new_participant(study, code_hash)
        done, total, _ = store.progress(pid)
        resp = jsonify({"participant": pid, "answered": done, "total": total})
        resp.set_cookie(COOKIE, token, httponly=True, samesite="Strict", max_age=60 * 60 * 24 * 30)
        return resp

    @app.get("/api/trial")
    def trial():
        pid = current()
        if pid is None:
            return error(401, "no participant: start the study first")
        done, total, nxt = store.progress(pid, serve=True)
        if nxt is None:
            return jsonify({"done": True, "answered": done, "total": total})
        return jsonify({"done": False, "answered": done, "total": total, "index": nxt["index"],
                        "left": f"/stimuli/{nxt['left']}.mp4", "right": f"/stimuli/{nxt['right']}.mp4"})

    @app.post("/api/answer")
    def answer():
        pid = current()
        if pid is None:
            return error(401, "no participant: start the study first")
        body = request.get_json(silent=True)
        if not isinstance(body, dict):
            return error(400, "expected a JSON object {index, choice}")
        idx, choice, ms = body.get("index"), body.get("choice"), body.get("response_ms")
        if not isinstance(idx, int) or isinstance(idx, bool) or not 0 <= idx <= MAX_INDEX:
            return error(400, "index must be a non-negative integer (a trial of this participant)")
        if choice not in ("left", "right"):
            return error(400, "choice must be 'left' or 'right'")
        if ms is not None and (not isinstance(ms, int) or isinstance(ms, bool) or not 0 <= ms < 10 ** 8):
            return error(400, "response_ms must be a non-negative integer of milliseconds")
        try:
            store.answer(pid, idx, choice, ms)
        except (AlreadyAnswered, NotYourTrial) as exc:
            return error(409, str(exc))
        done, total, _ = store.progress(pid)
        return jsonify({"stored": True, "answered": done, "total": total})

    @app.get("/stimuli/<name>")
    def stimulus(name):
        key = name[:-4] if name.endswith(".mp4") else None
        path = study.file_of(key) if key else None
        if path is None or not path.is_file():
            return error(404, "no such stimulus")
        pid = current()
        if pid is not None:
            store.fetched(pid, key)
        return send_file(path, mimetype="video/mp4", conditional=True, max_age=3600)

    @app.after_request
    def headers(resp):
        resp.headers["X-Content-Type-Options"] = "nosniff"
        resp.headers["Content-Security-Policy"] = csp
        resp.headers["X-Frame-Options"] = "DENY"
        resp.headers["Referrer-Policy"] = "no-referrer"
        resp.headers["Cache-Control"] = resp.headers.get("Cache-Control", "no-store")
        return resp

    return app


def serve(study_dir, host: str = "127.0.0.1", port: int = 8000, threads: int = 16, start_rate: float = 10.0,
          log=print, allow=()) -> None:
    """Serve the study on ``host:port`` until interrupted; ``allow``: names more it answers to (``--allow-host``)."""
    from waitress.server import create_server

    from reports.hosts import HostCheck

    app = create_app(study_dir, start_rate)
    if not 0 <= int(port) <= 65535:
        raise VsynthError(f"--port {port}: a port is 0-65535 (0: any free one)")
    try:
        server = create_server(app, host=host.strip("[]"), port=port, threads=threads, ident="vsynth-listen")
    except (OSError, ValueError) as exc:         # waitress: ValueError for a name that does not resolve
        raise VsynthError(f"--host {host} --port {port}: cannot listen there ({getattr(exc, 'strerror', None) or exc});"
                          " give an address of this machine (127.0.0.1, or 0.0.0.0 for every interface) and a free "
                          "port") from None
    port = server.effective_port
    app.config["VSYNTH_HOSTS"] = HostCheck(host, port, allow)
    try:
        loopback = ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        loopback = host == "localhost"
    if not loopback:
        log(f"warning: serving on {host}, reachable from other machines")
    if Study.load(study_dir).codes is None:
        log("warning: this study has no participant codes: anyone who reaches the page can take part (prepare it "
            "with --codes N to admit only code holders)")
    log(f"study {study_dir}: http://{'[' + host + ']' if ':' in host else host}:{port}/  (Ctrl-C stops; answers "
        f"are kept in responses.sqlite)")
    server.run()


if __name__ == "__main__":   # python -m reports.listen.server STUDY_DIR PORT [START_RATE] (used by the load test)
    import sys

    serve(sys.argv[1], port=int(sys.argv[2]), start_rate=float(sys.argv[3]) if len(sys.argv) > 3 else 10.0,
          log=lambda *a: None)
