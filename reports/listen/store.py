"""The study's SQLite database: participants, their trials, what they fetched, and every judgment, stored at
once and durably.

The database runs in WAL mode with ``synchronous=FULL``: a judgment is committed (and on disk) before the
server answers, so a judgment the participant saw accepted survives a crash of the server or the machine.
Each request opens its own connection (SQLite connections are not shared between threads); writes take
the write lock up front (``BEGIN IMMEDIATE``) so that concurrent answers serialise instead of failing, and
wait at most :data:`BUSY_MS` for it: a database locked by another process, or a full disk, is a
:class:`StorageError` (the server answers 503 with Retry-After), and a rollback is only issued for a
transaction that began. All SQL is parameterised.

Tables::

    meta(key, value)                           the study id (study.json's) the responses belong to
    participants(id, token, seed, created, code)
    trials(participant, idx, pair, system_a, system_b, sentence, left_system, right_system, left_key,
           right_key, served_at)               served_at: when the page was first given the trial
    fetches(participant, key, at)              the first fetch of each stimulus by each participant
    judgments(participant, idx, pair, system_a, system_b, sentence, left_system, right_system,
              chosen_side, chosen_system, answered_at, response_ms)

``judgments`` has the primary key ``(participant, idx)``: a trial cannot be answered twice, whatever the
client sends. ``code`` is the salted hash of the participant code that started the participant (unique:
one participant per code; presenting the code again resumes that participant).
"""

from __future__ import annotations

import secrets
import sqlite3
import time
from pathlib import Path

from common.errors import VsynthError

BUSY_MS = 3000

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY, token TEXT UNIQUE NOT NULL, seed INTEGER NOT NULL, created REAL NOT NULL,
    code TEXT UNIQUE);
CREATE TABLE IF NOT EXISTS trials (
    participant TEXT NOT NULL REFERENCES participants(id), idx INTEGER NOT NULL, pair INTEGER NOT NULL,
    system_a TEXT NOT NULL, system_b TEXT NOT NULL, sentence TEXT NOT NULL,
    left_system TEXT NOT NULL, right_system TEXT NOT NULL, left_key TEXT NOT NULL, right_key TEXT NOT NULL,
    served_at REAL, PRIMARY KEY (participant, idx));
CREATE TABLE IF NOT EXISTS fetches (
    participant TEXT NOT NULL, key TEXT NOT NULL, at REAL NOT NULL, PRIMARY KEY (participant, key));
CREATE TABLE IF NOT EXISTS judgments (
    participant TEXT NOT NULL, idx INTEGER NOT NULL, pair INTEGER NOT NULL,
    system_a TEXT NOT NULL, system_b TEXT NOT NULL, sentence TEXT NOT NULL,
    left_system TEXT NOT NULL, right_system TEXT NOT NULL,
    chosen_side TEXT NOT NULL CHECK (chosen_side IN ('left', 'right')), chosen_system TEXT NOT NULL,
    answered_at REAL NOT NULL, response_ms INTEGER,
    PRIMARY KEY (participant, idx),
    FOREIGN KEY (participant, idx) REFERENCES trials(participant, idx));
"""


class AlreadyAnswered(Exception):
    pass


class NotYourTrial(Exception):
    pass


class StorageError(VsynthError):
    """The database cannot be written now (locked by another process, disk full, read-only)."""


class CodeRefused(Exception):
    pass


def _storage(exc: sqlite3.Error, path) -> StorageError:
    msg = str(exc)
    hint = ("another process holds its write lock" if "locked" in msg or "busy" in msg else
            "the disk is full" if "full" in msg else "it cannot be written")
    return StorageError(f"{path}: {hint} ({msg})")


class Store:
    def __init__(self, path, study_id: str | None = None):
        """Open (or create) the database; with ``study_id`` it must belong to that study (a new database is
        stamped with it)."""
        self.path = Path(path)
        try:
            with self._connect() as c:
                c.execute("PRAGMA journal_mode=WAL")
                c.executescript(SCHEMA)
                self._migrate(c)
                if study_id is not None:
                    row = c.execute("SELECT value FROM meta WHERE key = 'study_id'").fetchone()
                    if row is None:
                        c.execute("INSERT INTO meta VALUES ('study_id', ?)", (study_id,))
                    elif row[0] != study_id:
                        raise VsynthError(f"{self.path}: these responses belong to another study (id {row[0]}, "
                                          f"study.json says {study_id}); move the file away or use the study "
                                          f"that made it")
        except sqlite3.Error as exc:
            raise _storage(exc, self.path) from None

    @staticmethod
    def _migrate(c) -> None:
        """Columns added since the first release, for databases written by it."""
        cols = {r[1] for r in c.execute("PRAGMA table_info(trials)")}
        if "served_at" not in cols:
            c.execute("ALTER TABLE trials ADD COLUMN served_at REAL")
        cols = {r[1] for r in c.execute("PRAGMA table_info(participants)")}
        if "code" not in cols:
            c.execute("ALTER TABLE participants ADD COLUMN code TEXT")

    def _connect(self) -> sqlite3.Connection:
        c = sqlite3.connect(self.path, timeout=BUSY_MS / 1000, isolation_level=None)
        c.execute("PRAGMA synchronous=FULL")
        c.execute("PRAGMA foreign_keys=ON")
        return c

    def _write(self, work):
        """Run ``work(connection)`` in one IMMEDIATE transaction: committed, or rolled back if it began and
        failed; SQLite's own failures become :class:`StorageError`."""
        try:
            c = self._connect()
        except sqlite3.Error as exc:
            raise _storage(exc, self.path) from None
        began = False
        try:
            c.execute("BEGIN IMMEDIATE")
            began = True
            out = work(c)
            c.execute("COMMIT")
            return out
        except BaseException as exc:
            if began:
                try:
                    c.execute("ROLLBACK")
                except sqlite3.Error:
                    pass
            if isinstance(exc, sqlite3.IntegrityError):
                raise
            if isinstance(exc, sqlite3.Error):
                raise _storage(exc, self.path) from None
            raise
        finally:
            c.close()

    def _read(self, work):
        try:
            c = self._connect()
        except sqlite3.Error as exc:
            raise _storage(exc, self.path) from None
        try:
            return work(c)
        except sqlite3.Error as exc:
            raise _storage(exc, self.path) from None
        finally:
            c.close()

    def study_id(self) -> str | None:
        row = self._read(lambda c: c.execute("SELECT value FROM meta WHERE key = 'study_id'").fetchone())
        return row[0] if row else None

    def counts(self) -> tuple[int, int]:
        """``(participants, judgments)`` stored."""
        return self._read(lambda c: (c.execute("SELECT COUNT(*) FROM participants").fetchone()[0],
                                     c.execute("SELECT COUNT(*) FROM judgments").fetchone()[0]))

    def new_participant(self, study, code_hash: str | None = None) -> tuple[str, str]:
        """A new anonymous participant with their trials; returns ``(id, token)``. With ``code_hash`` (a valid
        code's salted hash): the participant that code started, if it started one (a new token for it)."""
        pid, token = secrets.token_hex(6), secrets.token_urlsafe(24)
        seed = secrets.randbits(63)
        trials = study.assign(seed)

        def work(c):
            if code_hash is not None:
                row = c.execute("SELECT id FROM participants WHERE code = ?", (code_hash,)).fetchone()
                if row is not None:              # the code was used: resume its participant
                    c.execute("UPDATE participants SET token = ? WHERE id = ?", (token, row[0]))
                    return row[0], token
            c.execute("INSERT INTO participants VALUES (?, ?, ?, ?, ?)", (pid, token, seed, time.time(), code_hash))
            c.executemany("INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, NULL)",
                          [(pid, i, t["pair"], t["a"], t["b"], t["sentence"], t["left"], t["right"], t["left_key"],
                            t["right_key"]) for i, t in enumerate(trials)])
            return pid, token
        return self._write(work)

    def participant(self, token) -> str | None:
        if not isinstance(token, str) or not token or len(token) > 64:
            return None
        row = self._read(lambda c: c.execute("SELECT id FROM participants WHERE token = ?", (token,)).fetchone())
        return row[0] if row else None

    def progress(self, pid: str, serve: bool = False) -> tuple[int, int, dict | None]:
        """``(answered, total, next trial or None)`` of a participant; with ``serve`` the next trial's first
        serving time is recorded."""
        def work(c):
            total = c.execute("SELECT COUNT(*) FROM trials WHERE participant = ?", (pid,)).fetchone()[0]
            done = c.execute("SELECT COUNT(*) FROM judgments WHERE participant = ?", (pid,)).fetchone()[0]
            row = c.execute("""SELECT t.idx, t.left_key, t.right_key, t.served_at FROM trials t WHERE
                               t.participant = ? AND NOT EXISTS (SELECT 1 FROM judgments j WHERE
                               j.participant = t.participant AND j.idx = t.idx) ORDER BY t.idx LIMIT 1""",
                            (pid,)).fetchone()
            return total, done, row
        total, done, row = self._read(work)
        if serve and row is not None and row[3] is None:       # one write per trial, at its first serving
            self._write(lambda c: c.execute("UPDATE trials SET served_at = ? WHERE participant = ? AND idx = ? AND "
                                            "served_at IS NULL", (time.time(), pid, row[0])))
        nxt = None if row is None else {"index": row[0], "left": row[1], "right": row[2]}
        return done, total, nxt

    def fetched(self, pid: str, key: str) -> None:
        """Note that participant ``pid`` fetched stimulus ``key`` (its first fetch is kept; the video element's
        later range requests cost one read each)."""
        seen = self._read(lambda c: c.execute("SELECT 1 FROM fetches WHERE participant = ? AND key = ?",
                                              (pid, key)).fetchone())
        if seen is None:
            self._write(lambda c: c.execute("INSERT OR IGNORE INTO fetches VALUES (?, ?, ?)", (pid, key, time.time())))

    def answer(self, pid: str, idx: int, side: str, response_ms: int | None) -> dict:
        """Store the judgment of trial ``idx`` (which must be the participant's next unanswered trial)."""
        def work(c):
            t = c.execute("""SELECT pair, system_a, system_b, sentence, left_system, right_system FROM trials
                             WHERE participant = ? AND idx = ?""", (pid, idx)).fetchone()
            if t is None:
                raise NotYourTrial(f"trial {idx} is not one of this participant's trials")
            if c.execute("SELECT 1 FROM judgments WHERE participant = ? AND idx = ?", (pid, idx)).fetchone():
                raise AlreadyAnswered(f"trial {idx} is already answered")
            first_open = c.execute("""SELECT MIN(t.idx) FROM trials t WHERE t.participant = ? AND NOT EXISTS
                                      (SELECT 1 FROM judgments j WHERE j.participant = t.participant AND
                                      j.idx = t.idx)""", (pid,)).fetchone()[0]
            if first_open != idx:
                raise NotYourTrial(f"trial {idx} is not the current trial (that is {first_open})")
            pair, a, b, sentence, left, right = t
            chosen = left if side == "left" else right
            c.execute("INSERT INTO judgments VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                      (pid, idx, pair, a, b, sentence, left, right, side, chosen, time.time(), response_ms))
            return {"index": idx, "side": side}
        try:
            return self._write(work)
        except sqlite3.IntegrityError:
            raise AlreadyAnswered(f"trial {idx} is already answered") from None

    def judgments(self) -> list[dict]:
        def work(c):
            c.row_factory = sqlite3.Row
            return [dict(r) for r in c.execute("SELECT * FROM judgments ORDER BY answered_at, participant, idx")]
        return self._read(work)

    def sessions(self) -> dict[str, dict]:
        """Per participant: ``trials`` (their total), ``served`` ({idx: served_at}), ``keys`` ({idx: (left,
        right)}) and ``fetched`` (the stimulus keys they fetched): what :func:`reports.listen.results.complete`
        checks."""
        def work(c):
            out = {}
            for pid, in c.execute("SELECT id FROM participants"):
                out[pid] = {"trials": 0, "served": {}, "keys": {}, "fetched": set()}
            for pid, idx, left, right, served in c.execute(
                    "SELECT participant, idx, left_key, right_key, served_at FROM trials"):
                s = out.setdefault(pid, {"trials": 0, "served": {}, "keys": {}, "fetched": set()})
                s["trials"] += 1
                s["served"][idx] = served
                s["keys"][idx] = (left, right)
            for pid, key in c.execute("SELECT participant, key FROM fetches"):
                if pid in out:
                    out[pid]["fetched"].add(key)
            return out
        return self._read(work)
