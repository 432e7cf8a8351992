"""``vsynth listen serve``: the preference test as a web application (Flask, served by waitress).

Why Flask and waitress: the application is a page and four JSON endpoints over SQLite, which is synchronous
by nature, so a small, long-maintained WSGI framework (Flask, Pallets) fits better than an async stack;
waitress is a pure-Python production WSGI server with a thread pool, no C build, on every platform, so a
researcher can run the study on a laptop or a lab server alike.

Endpoints (the participant is identified only by the token cookie that ``/api/start`` sets; nothing in a
request body can name another participant):

- ``GET /``: the page;
- ``POST /api/start``: a new anonymous participant (or the current one, if the cookie is valid);
- ``GET /api/trial``: progress and the next trial (two opaque stimulus URLs), or ``done``;
- ``POST /api/answer`` ``{"index": int, "choice": "left" | "right", "response_ms": int?}``: 200 when stored,
  409 if that trial is already answered or is not the current one, 400 for a malformed body, 401 without a
  participant;
- ``GET /stimuli/KEY.mp4``: only the study's own stimuli (looked up by key, never joined to a path taken from
  the request), with range requests for the video element.
"""

from __future__ import annotations

import ipaddress
from importlib import resources
from pathlib import Path

from .store import AlreadyAnswered, NotYourTrial, Store
from .study import Study

COOKIE = "vsynth_participant"


def create_app(study_dir):
    from flask import Flask, Response, jsonify, request, send_file

    study = Study.load(study_dir)
    store = Store(Path(study_dir) / "responses.sqlite")
    page = resources.files("reports.listen").joinpath("static/index.html").read_text()
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = 4096

    def error(status, message):
        return jsonify({"error": message}), status

    def current():
        return store.participant(request.cookies.get(COOKIE))

    @app.get("/")
    def index():
        return Response(page, mimetype="text/html")

    @app.post("/api/start")
    def start():
        pid = current()
        if pid is None:
            pid, token = store.new_participant(study)
        else:
            token = request.cookies.get(COOKIE)
        done, total, _ = store.progress(pid)
        resp = jsonify({"participant": pid, "answered": done, "total": total})
        resp.set_cookie(COOKIE, token, httponly=True, samesite="Strict", max_age=60 * 60 * 24 * 30)
        return resp

    @app.get("/api/trial")
    def trial():
        pid = current()
        if pid is None:
            return error(401, "no participant: start the study first")
        done, total, nxt = store.progress(pid)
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
        if not isinstance(idx, int) or isinstance(idx, bool) or idx < 0:
            return error(400, "index must be a non-negative integer")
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
        return send_file(path, mimetype="video/mp4", conditional=True, max_age=3600)

    @app.after_request
    def headers(resp):
        resp.headers["X-Content-Type-Options"] = "nosniff"
        resp.headers["Cache-Control"] = resp.headers.get("Cache-Control", "no-store")
        return resp

    return app


def serve(study_dir, host: str = "127.0.0.1", port: int = 8000, threads: int = 16, log=print) -> None:
    from waitress import serve as waitress_serve

    app = create_app(study_dir)
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = host == "localhost"
    if not loopback:
        log(f"warning: serving on {host}, reachable from other machines")
    log(f"study {study_dir}: http://{host}:{port}/  (Ctrl-C stops; answers are kept in responses.sqlite)")
    waitress_serve(app, host=host, port=port, threads=threads, ident="vsynth-listen", _quiet=True)


if __name__ == "__main__":   # python -m reports.listen.server STUDY_DIR PORT (used by the load test)
    import sys

    serve(sys.argv[1], port=int(sys.argv[2]), log=lambda *a: None)
