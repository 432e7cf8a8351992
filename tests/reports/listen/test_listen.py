"""The preference test: statistics, the study design, the web application, a real browser, load and faults."""

import http.client
import http.cookiejar
import json
import os
import random
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from math import comb

import numpy as np
import pytest
from conftest import ROOT

from common.errors import VsynthError
from reports.listen.results import results
from reports.listen.stats import binomial_p, holm, preference_table
from reports.listen.study import Study, parse_pairs, write_study

SYSTEMS = ["S0", "S1", "S2", "S3", "S4"]
PAIRS = [("S0", "S1"), ("S0", "S2"), ("S0", "S3"), ("S0", "S4"), ("S1", "S2"), ("S1", "S3"), ("S2", "S4"),
         ("S3", "S4")]
SENTENCES = ["u1", "u2", "u3", "u4", "u5"]


# --- statistics ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (5, 10), (64, 120), (25, 120), (117, 120)])
def test_binomial_p_matches_scipy_and_the_pmf(k, n):
    from scipy.stats import binomtest

    assert binomial_p(k, n) == pytest.approx(binomtest(k, n, 0.5).pvalue, rel=1e-12)
    # two-sided, p = 0.5 is symmetric: double the smaller tail
    tail = sum(comb(n, i) for i in range(0, min(k, n - k) + 1)) / 2 ** n
    assert binomial_p(k, n) == pytest.approx(min(1.0, 2 * tail), rel=1e-9)


def test_holm_bonferroni_by_hand():
    # sorted: 0.005 < 0.05/4 reject; 0.01 < 0.05/3 reject; 0.03 >= 0.05/2 stop: 0.03 and 0.04 kept
    assert holm([0.01, 0.04, 0.03, 0.005], alpha=0.05) == [True, False, False, True]
    assert holm([0.2, 0.001], alpha=0.01) == [False, True]
    assert holm([0.0001, 0.0001, 0.5], alpha=0.01) == [True, True, False]
    assert holm([], alpha=0.01) == []


def test_the_papers_significance_column():
    """Table 8's two pairs in REFERENCES.md, at the design's 120 judgments per pair (30 participants x 4
    sentences; the printed percentages are the nearest counts): ORIG vs LSTM_PH_DV 52.99 / 47.01 is not
    significant, HMM_PH vs LSTM_PH_DV 20.49 / 79.51 is, at the 99% level with Holm over 8 pairs."""
    n = 120
    orig = round(0.5299 * n)
    hmm = round(0.2049 * n)
    rows = preference_table([("ORIG", "LSTM_PH_DV", orig, n - orig), ("HMM_PH", "LSTM_PH_DV", hmm, n - hmm)])
    assert [r["significant"] for r in rows] == [False, True]
    # whatever the other six pairs gave: the HMM pair is below 0.01 / 8 and the ORIG pair above 0.01
    assert rows[1]["p"] < 0.01 / 8 and rows[0]["p"] > 0.01
    assert rows[0]["pct_a"] == pytest.approx(100 * orig / n)


def test_the_papers_whole_table8_at_120_judgments_per_pair():
    """All eight pairs of reports/experiments/paper.json at 30 participants x 4 sentences: the binomial tests with Holm
    over the eight at the 99% level give the paper's significance column exactly."""
    import json

    rows = json.loads((ROOT / "reports" / "experiments" / "paper.json").read_text())["table8"]["rows"]
    n = 120
    counts = [(r["a"], r["b"], round(r["percent"][0] / 100 * n)) for r in rows]
    ours = preference_table([(a, b, k, n - k) for a, b, k in counts])
    assert [r["significant"] for r in ours] == [r["significant"] for r in rows]


def test_pairs_parsing():
    assert parse_pairs("ORIG:HMM_PH, DNN_PH:LSTM_PH") == [("ORIG", "HMM_PH"), ("DNN_PH", "LSTM_PH")]
    for bad in ("ORIG", "ORIG:ORIG", "A:B,A:B", "A:"):
        with pytest.raises(VsynthError, match="pair"):
            parse_pairs(bad)


# --- a study on disk ---------------------------------------------------------------------------------------------

def make_study(root, codes=None, seconds=0.0) -> Study:
    from common.video import write_video

    (root / "stimuli").mkdir(parents=True)
    clip = root / "clip.mp4"
    frames = np.zeros((12, 32, 32), np.uint8)
    frames[:, 8:24, 8:24] = np.linspace(0, 255, 12).astype(np.uint8)[:, None, None]
    write_video(clip, frames, 25.0)
    stimuli = {}
    for s in SYSTEMS:
        for u in SENTENCES:
            key = f"{s.lower()}{u}x" + "0" * 10
            shutil.copy(clip, root / "stimuli" / f"{key}.mp4")
            stimuli[key] = {"system": s, "sentence": u, "file": f"stimuli/{key}.mp4", "seconds": seconds}
    clip.unlink()
    return write_study(root, PAIRS, SENTENCES, 4, stimuli, codes=codes)


@pytest.fixture()
def study(tmp_path):
    return make_study(tmp_path / "study")


def test_design(study):
    trials = study.assign(seed=3)
    assert len(trials) == len(PAIRS) * 4
    for p, (a, b) in enumerate(PAIRS):
        mine = [t for t in trials if t["pair"] == p]
        assert len({t["sentence"] for t in mine}) == 4          # drawn without replacement
        assert all({t["left"], t["right"]} == {a, b} for t in mine)
    sides = [t["left"] == t["a"] for t in trials for _ in [0]]
    assert 0 < sum(sides) < len(sides)                           # left/right randomised
    assert [t["pair"] for t in trials] != sorted(t["pair"] for t in trials)   # shuffled
    assert study.assign(seed=3) == trials and study.assign(seed=4) != trials


def test_study_errors(tmp_path, study):
    with pytest.raises(VsynthError, match="no study.json"):
        Study.load(tmp_path)
    os.unlink(next((study.root / "stimuli").iterdir()))
    with pytest.raises(VsynthError, match="is missing"):
        Study.load(study.root)


# --- the web application ----------------------------------------------------------------------------------------

def test_participant_flow_and_refusals(study):
    from reports.listen.server import create_app

    app = create_app(study.root)
    c = app.test_client()
    assert c.get("/api/trial").status_code == 401
    assert c.post("/api/answer", json={"index": 0, "choice": "left"}).status_code == 401
    page = c.get("/")
    assert page.status_code == 200 and b"Which one looks more natural?" in page.data
    r = c.post("/api/start")
    assert r.status_code == 200 and r.json["total"] == 32 and r.json["answered"] == 0
    t = c.get("/api/trial").json
    assert t["index"] == 0 and t["left"].startswith("/stimuli/")
    v = c.get(t["left"])
    assert v.status_code == 200 and v.mimetype == "video/mp4" and len(v.data) > 100
    v.close()
    part = c.get(t["left"], headers={"Range": "bytes=0-9"})
    assert part.status_code == 206 and len(part.data) == 10
    part.close()
    for bad in ("/stimuli/..%2Fstudy.json", "/stimuli/study.json", "/stimuli/../responses.sqlite",
                "/stimuli/%2e%2e%2fstudy.json", "/stimuli/0000.mp4", "/study.json"):
        assert c.get(bad).status_code == 404, bad
    for body in ({"index": "0", "choice": "left"}, {"index": 0, "choice": "middle"}, {"index": True, "choice": "left"},
                 {"index": -1, "choice": "left"}, [0, "left"], {"index": 0, "choice": "left", "response_ms": "fast"}):
        assert c.post("/api/answer", json=body).status_code == 400, body
    assert c.post("/api/answer", data="not json", content_type="application/json").status_code == 400
    assert c.post("/api/answer", json={"index": 5, "choice": "left"}).status_code == 409   # not the current trial
    assert c.post("/api/answer", json={"index": 999, "choice": "left"}).status_code == 409
    ok = c.post("/api/answer", json={"index": 0, "choice": "right", "response_ms": 2100})
    assert ok.status_code == 200 and ok.json["answered"] == 1
    again = c.post("/api/answer", json={"index": 0, "choice": "left"})
    assert again.status_code == 409 and "already answered" in again.json["error"]
    # a reload (same cookie, new page) resumes at the next trial; start does not reset anything
    assert c.post("/api/start").json["answered"] == 1
    assert c.get("/api/trial").json["index"] == 1
    # another participant cannot touch the first one's answers
    other = app.test_client()
    other.post("/api/start")
    assert other.get("/api/trial").json["index"] == 0
    assert other.post("/api/answer", json={"index": 0, "choice": "left"}).status_code == 200
    answers = {1: "left"}
    for i in range(1, 32):
        side = "left" if i % 3 else "right"
        answers[i] = side
        assert c.post("/api/answer", json={"index": i, "choice": side}).status_code == 200
    assert c.get("/api/trial").json["done"] is True
    with sqlite3.connect(study.root / "responses.sqlite") as db:
        rows = db.execute("SELECT p.token IS NOT NULL, j.idx, j.chosen_side, j.response_ms FROM judgments j JOIN "
                          "participants p ON p.id = j.participant ORDER BY j.participant, j.idx").fetchall()
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert len(rows) == 33
    rows_table, out, kept = results(study.root, complete_only=False)
    assert sum(r["n"] for r in rows_table) == 33 and kept["counted"] == 2
    assert (out / "table8.md").read_text().startswith("| Pair |")
    assert len((out / "responses.csv").read_text().splitlines()) == 34
    # by default only complete sessions count: the second participant stopped after one answer, the first
    # fetched the videos of one trial only
    rows_table, _, kept = results(study.root)
    assert sum(r["n"] for r in rows_table) == 0 and kept["removed"] == {
        "finished every trial": 1, "fetched both videos of every trial answered": 1,
        "no answer faster than its videos play": 0}


def test_results_need_responses(study):
    with pytest.raises(VsynthError, match="no responses yet"):
        results(study.root)


# --- a real browser ------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_participant_in_headless_chromium(study, chromium):
    browser, driver = chromium
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import WebDriverWait
    from waitress.server import create_server

    from reports.listen.server import create_app

    server = create_server(create_app(study.root), host="127.0.0.1", port=0, threads=4)
    port = server.effective_port
    closing = threading.Event()

    def serve():      # closing the server from this thread can leave its poll on a closed socket: that is the end
        try:
            server.run()
        except OSError:
            if not closing.is_set():
                raise

    serving = threading.Thread(target=serve, daemon=True)
    serving.start()
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--autoplay-policy=no-user-gesture-required",
              "--mute-audio"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    clicked = []
    try:
        wait = WebDriverWait(drv, 30)
        drv.get(f"http://127.0.0.1:{port}/")
        wait.until(EC.element_to_be_clickable((By.ID, "start"))).click()
        rng = random.Random(0)
        for k in range(32):
            wait.until(EC.text_to_be_present_in_element((By.ID, "progress"), f"Pair {k + 1} of 32"))
            side = rng.choice(["left", "right"])
            wait.until(EC.element_to_be_clickable((By.ID, f"{side}-btn"))).click()
            clicked.append(side)
            if k == 10:     # a reload resumes where the participant was
                wait.until(EC.text_to_be_present_in_element((By.ID, "progress"), "Pair 12 of 32"))
                drv.refresh()
        wait.until(EC.visibility_of_element_located((By.ID, "done")))
    finally:
        drv.quit()
        closing.set()
        server.close()
        serving.join(timeout=5)
    with sqlite3.connect(study.root / "responses.sqlite") as db:
        rows = db.execute("SELECT idx, chosen_side FROM judgments ORDER BY idx").fetchall()
        n_participants = db.execute("SELECT COUNT(*) FROM participants").fetchone()[0]
    assert n_participants == 1
    assert [r[1] for r in rows] == clicked and [r[0] for r in rows] == list(range(32))


# --- load and faults -------------------------------------------------------------------------------------------------

def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_server(study_root, port):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    log = study_root / "server.log"
    with open(log, "ab") as err:
        proc = subprocess.Popen([sys.executable, "-m", "reports.listen.server", str(study_root), str(port), "10000"],
                                env=env, stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.time() + 30
    while time.time() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return proc
        except OSError:
            time.sleep(0.05)
    proc.kill()
    proc.wait()
    raise RuntimeError(f"the server did not start: {log.read_text()[-2000:]}")


class Participant(threading.Thread):
    def __init__(self, port, seed, code=None):
        super().__init__(daemon=True)
        self.code = code
        self.base = f"http://127.0.0.1:{port}"
        self.opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
        self.rng = random.Random(seed)
        self.acked, self.sent, self.retries, self.error = {}, {}, 0, None

    def call(self, method, path, body=None):
        while True:
            data = None if body is None else json.dumps(body).encode()
            req = urllib.request.Request(self.base + path, data=data, method=method,
                                         headers={"Content-Type": "application/json"})
            try:
                try:
                    with self.opener.open(req, timeout=60) as r:
                        return r.status, json.loads(r.read())
                except urllib.error.HTTPError as e:
                    with e:
                        if e.code == 503:         # the database is busy: wait as Retry-After says, as the page does
                            self.retries += 1
                            time.sleep(float(e.headers.get("Retry-After", 1)))
                            continue
                        return e.code, json.loads(e.read() or b"{}")
            except (urllib.error.URLError, http.client.HTTPException, OSError, ValueError):
                # the server is down, or was killed in the middle of a reply (a cut status line or body):
                # try again, as the page does
                self.retries += 1
                time.sleep(0.1)

    def run(self):
        try:
            self.call("POST", "/api/start", {"code": self.code})
            while True:
                status, t = self.call("GET", "/api/trial")
                if t.get("done"):
                    return
                idx = t["index"]
                side = self.sent.setdefault(idx, self.rng.choice(["left", "right"]))
                status, _ = self.call("POST", "/api/answer", {"index": idx, "choice": side})
                if status == 200:
                    self.acked[idx] = side
                elif status != 409:       # 409: stored by an attempt whose reply was lost in the crash
                    raise AssertionError(f"answer {idx}: status {status}")
        except Exception as exc:   # noqa: BLE001  (reported by the test)
            self.error = exc


@pytest.mark.slow
def test_fifty_participants_with_a_server_crash(tmp_path, capsys):
    codes = [f"CODE-{k:04d}" for k in range(50)]
    study = make_study(tmp_path / "study", codes=codes)
    port = _free_port()
    proc = _start_server(study.root, port)
    db = study.root / "responses.sqlite"
    t0 = time.time()
    people = [Participant(port, k, codes[k]) for k in range(50)]
    for p in people:
        p.start()
    try:
        while True:                       # kill the server in the middle of the run
            time.sleep(0.05)
            with sqlite3.connect(db, timeout=30) as c:
                n = c.execute("SELECT COUNT(*) FROM judgments").fetchone()[0]
            if n >= 800:
                break
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        killed_at = n
        time.sleep(0.5)
        proc = _start_server(study.root, port)
        for p in people:
            p.join(timeout=300)
    finally:
        proc.kill()
        proc.wait()
    elapsed = time.time() - t0
    assert all(p.error is None for p in people), [p.error for p in people if p.error]
    assert not any(p.is_alive() for p in people)
    with sqlite3.connect(db) as c:
        rows = c.execute("SELECT participant, idx, chosen_side FROM judgments").fetchall()
        distinct = c.execute("SELECT COUNT(DISTINCT participant || '/' || idx) FROM judgments").fetchone()[0]
        tokens = c.execute("SELECT COUNT(*) FROM participants").fetchone()[0]
    # a start whose reply is lost (server killed, or slow) is retried with the same code, which resumes the
    # participant it started: with codes on there is exactly one participant per code
    assert tokens == 50 and len({pid for pid, _, _ in rows}) == 50, (tokens, len({pid for pid, _, _ in rows}))
    assert len(rows) == 50 * 32 and distinct == len(rows)           # 0 lost, 0 duplicated
    stored = {}
    for pid, idx, side in rows:
        stored.setdefault(pid, {})[idx] = side
    # every acknowledged answer is stored as sent: match participants by their acknowledged answers
    sent = sorted(tuple(p.sent[i] for i in range(32)) for p in people)
    assert sorted(tuple(v[i] for i in range(32)) for v in stored.values()) == sent
    with capsys.disabled():
        print(f"\nload test: 50 participants x 32 trials = {len(rows)} judgments in {elapsed:.1f} s "
              f"({len(rows) / elapsed:.0f}/s), server killed after {killed_at} and restarted; "
              f"{sum(p.retries for p in people)} requests retried; 0 lost, 0 duplicated; participant codes on")


@pytest.mark.slow
def test_prepare_renders_a_study(small_corpus, tmp_path, monkeypatch):
    from common.video import video_info
    from reports.cli import main
    from reports.listen.study import prepare

    monkeypatch.setenv("VSYNTH_CACHE", str(tmp_path / "cache"))
    tiny = {"DNNRegressor": dict(hidden=16, n_layers=1, max_epochs=1, batch_size=128)}
    test = small_corpus.split("test")
    study = prepare(small_corpus, [("ORIG", "DNN_PH")], tmp_path / "st", n_sentences=5, per_pair=1,
                    overrides=tiny, log=lambda *a: None, cache=tmp_path / "cache")
    assert sorted(study.sentences) == sorted(test[:5]) or set(study.sentences) <= set(test)
    assert len(study.stimuli) == 2 * len(study.sentences)
    for key, item in study.stimuli.items():
        assert item["system"] not in key and item["sentence"] not in key        # opaque names
        n = video_info(study.root / item["file"])["n_frames"]
        assert n == small_corpus.utterance(item["sentence"]).n_frames
    assert len(study.assign(1)) == 1
    assert main(["listen", "prepare", "--pairs", "ORIG:NOPE", "--corpus", str(small_corpus.root),
                 "-o", str(tmp_path / "x")]) == 2
    assert main(["listen", "prepare", "--systems", "ORIG", "--pairs", "ORIG:DNN_PH", "-o", str(tmp_path / "x")]) == 2
    assert main(["listen", "prepare", "--systems", "ORIG,DNN_PH", "-o", str(tmp_path / "x")]) == 2   # no default pair
    assert main(["listen", "prepare", "--systems", "ORIG,DNN_PH_DV", "--corpus", str(small_corpus.root),
                 "--sentences", "2", "--per-pair", "1", "-o", str(tmp_path / "y")]) == 0
    assert Study.load(tmp_path / "y").pairs == [("ORIG", "DNN_PH_DV")]


# --- the study's integrity (issue: nothing lost, nothing stale, no one let in) --------------------------------------

def _finish(client, fetch=True, wait=0.0):
    """Answer every trial of the participant behind ``client`` (fetching both videos first, if ``fetch``)."""
    while True:
        t = client.get("/api/trial").json
        if t["done"]:
            return
        if fetch:
            for side in ("left", "right"):
                client.get(t[side]).close()
        time.sleep(wait)
        assert client.post("/api/answer", json={"index": t["index"], "choice": "left"}).status_code == 200


def test_codes_admit_only_their_holders_and_are_stored_hashed(tmp_path):
    from reports.listen.server import create_app

    study = make_study(tmp_path / "st", codes=["ALPHA-1234", "BRAVO-5678"])
    text = (study.root / "study.json").read_text()
    assert "ALPHA-1234" not in text and "BRAVO-5678" not in text and len(study.codes["hashes"]) == 2
    app = create_app(study.root)
    c = app.test_client()
    assert c.get("/api/study").json == {"needs_code": True}
    assert c.post("/api/start").status_code == 403
    assert c.post("/api/start", json={"code": "NOT-A-CODE"}).status_code == 403
    first = c.post("/api/start", json={"code": "alpha-1234"})               # codes are read case-insensitively
    assert first.status_code == 200
    # the code again (a lost reply, another browser) resumes the same participant: one participant per code
    again = app.test_client().post("/api/start", json={"code": "ALPHA-1234"})
    assert again.json["participant"] == first.json["participant"]
    assert app.test_client().post("/api/start", json={"code": "BRAVO-5678"}).json["participant"] != \
        first.json["participant"]
    with sqlite3.connect(study.root / "responses.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM participants").fetchone()[0] == 2
        stored = {r[0] for r in db.execute("SELECT code FROM participants")}
    assert stored <= set(study.codes["hashes"])


def test_open_studies_rate_limit_new_participants(study):
    from reports.listen.server import create_app

    app = create_app(study.root, start_rate=3)
    codes = [app.test_client().post("/api/start").status_code for _ in range(5)]
    assert codes[:3] == [200, 200, 200] and codes[3] == 429
    r = app.test_client().post("/api/start")
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1 and "too many" in r.json["error"]


@pytest.mark.slow
def test_a_stuffed_study_counts_no_vote(tmp_path):
    """Scripted sessions that answer without fetching the videos, or faster than the videos play, count for
    nothing under --complete-only; an honest participant's votes count."""
    from reports.listen.server import create_app

    study = make_study(tmp_path / "st", seconds=0.05)
    app = create_app(study.root, start_rate=100)
    for _ in range(6):                                  # ballot stuffing: no video fetched
        bot = app.test_client()
        bot.post("/api/start")
        _finish(bot, fetch=False)
    fast = app.test_client()                            # fetches, but answers at once
    fast.post("/api/start")
    _finish(fast, fetch=True)
    rows, _, kept = results(study.root)
    assert sum(r["n"] for r in rows) == 0 and kept["counted"] == 0
    assert kept["removed"]["fetched both videos of every trial answered"] == 6
    assert kept["removed"]["no answer faster than its videos play"] == 1
    honest = app.test_client()
    honest.post("/api/start")
    _finish(honest, fetch=True, wait=0.06)
    rows, _, kept = results(study.root)
    assert sum(r["n"] for r in rows) == 32 and kept["counted"] == 1
    assert oct(os.stat(study.root / "responses.csv").st_mode & 0o777) == "0o600"


def test_votes_are_matched_by_the_pairs_systems_and_studies_keep_their_responses(tmp_path):
    from reports.listen.results import counts
    from reports.listen.store import Store

    study = make_study(tmp_path / "st")
    votes = [{"pair": 0, "system_a": "S0", "system_b": "S2", "chosen_system": "S2"}] * 3
    # pair index 0 is S0-S1 in this study; the votes are of S0 vs S2, the study's pair 1
    c = {(a, b): (na, nb) for a, b, na, nb in counts(study, votes)}
    assert c[("S0", "S1")] == (0, 0) and c[("S0", "S2")] == (0, 3)
    Store(study.root / "responses.sqlite", study.study_id)
    with pytest.raises(VsynthError, match="belong to another study"):
        Store(study.root / "responses.sqlite", "another-id")


def test_preparing_over_a_study_with_responses_or_a_foreign_folder_is_refused(tmp_path):
    from reports.listen.server import create_app
    from reports.listen.study import claim

    study = make_study(tmp_path / "st")
    assert claim(study.root) == study.root              # ours, no responses yet: may be prepared again
    create_app(study.root).test_client().post("/api/start")
    with pytest.raises(VsynthError, match="holds the responses of its study .1 participants"):
        claim(study.root)
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("...")
    with pytest.raises(VsynthError, match="thesis: the folder holds files vsynth did not write .thesis.tex."):
        claim(foreign)
    assert (foreign / "thesis.tex").read_text() == "..."


def test_hostile_inputs_get_clear_answers(study, tmp_path):
    from reports.listen.server import create_app

    app = create_app(study.root)
    c = app.test_client()
    c.post("/api/start")
    r = c.post("/api/answer", json={"index": 99999999999999999999999, "choice": "left"})
    assert r.status_code == 400 and "index" in r.json["error"]
    assert c.post("/api/answer", json={"index": 0, "choice": "left"},
                  headers={"Origin": "http://evil.example"}).status_code == 403
    page = c.get("/")
    csp = page.headers["Content-Security-Policy"]
    assert "frame-ancestors 'none'" in csp and "script-src 'sha256-" in csp and page.headers["X-Frame-Options"] == "DENY"
    # a study.json whose stimulus points outside the stimuli folder, or with an absurd per_pair, is refused
    cfg = json.loads((study.root / "study.json").read_text())
    key = next(iter(cfg["stimuli"]))
    bad = dict(cfg, stimuli={**cfg["stimuli"], key: {**cfg["stimuli"][key], "file": "../../../../etc/passwd"}})
    (study.root / "study.json").write_text(json.dumps(bad))
    with pytest.raises(VsynthError, match="is not an .mp4 in the study's stimuli folder"):
        Study.load(study.root)
    (study.root / "study.json").write_text(json.dumps(dict(cfg, per_pair=1e999)))
    with pytest.raises(VsynthError, match="per_pair must be a whole number"):
        Study.load(study.root)
    (study.root / "study.json").write_text("[" * 100000)
    with pytest.raises(VsynthError, match="not valid JSON"):
        Study.load(study.root)


@pytest.mark.slow
def test_a_locked_database_is_a_quick_503(study):
    from reports.listen.server import create_app

    app = create_app(study.root)
    c = app.test_client()
    lock = sqlite3.connect(study.root / "responses.sqlite", isolation_level=None)
    lock.execute("BEGIN IMMEDIATE")                     # another process holds the write lock
    try:
        t0 = time.time()
        r = c.post("/api/start")
        assert r.status_code == 503 and r.headers["Retry-After"] == "2" and "try again" in r.json["error"]
        assert time.time() - t0 < 6
    finally:
        lock.execute("ROLLBACK")
        lock.close()
    assert c.post("/api/start").status_code == 200


# --- hostile input (issue #43) ----------------------------------------------------------------------------

def test_the_study_refuses_a_rebound_name_and_a_foreign_origin(study):
    from reports import hosts
    from reports.listen.server import create_app

    app = create_app(study.root)
    app.config["VSYNTH_HOSTS"] = hosts.HostCheck("127.0.0.1", 8000)
    c = app.test_client()
    ok = {"Host": "127.0.0.1:8000"}
    assert c.get("/api/study", headers=ok).status_code == 200
    r = c.get("/api/study", headers={"Host": "evil.example:8000"})
    assert r.status_code == 403 and "evil.example:8000" in r.json["error"]
    assert c.post("/api/start", headers={"Host": "evil.example:8000", "Origin": "http://evil.example:8000"}
                  ).status_code == 403
    assert c.post("/api/start", headers={**ok, "Origin": "https://127.0.0.1:8000"}).status_code == 403
    assert c.post("/api/start", headers={**ok, "Origin": "http://127.0.0.1:8000"}).status_code == 200


@pytest.mark.parametrize("argv, says", [(["--port", "-1"], "a port is 0-65535"),
                                        (["--port", "99999"], "a port is 0-65535"),
                                        (["--host", "nonexistent.invalid"], "cannot listen there")])
def test_listen_serve_refuses_a_bad_address_in_one_line(study, argv, says, capsys):
    from reports.cli import main

    code = main(["listen", "serve", str(study.root), *argv])
    err = capsys.readouterr().err
    assert code == 2 and says in err and "Traceback" not in err, err
