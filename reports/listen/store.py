"""The study's SQLite database: participants, their trials, and every judgment, stored at once and durably.

The database runs in WAL mode with ``synchronous=FULL``: a judgment is committed (and on disk) before the
server answers, so a judgment the participant saw accepted survives a crash of the server or the machine.
Each request opens its own connection (SQLite connections are not shared between threads); writes take
the write lock up front (``BEGIN IMMEDIATE``) so that concurrent answers serialise instead of failing.
All SQL is parameterised.

Tables::

    participants(id, token, seed, created)
    trials(participant, idx, pair, system_a, system_b, sentence, left_system, right_system, left_key, right_key)
    judgments(participant, idx, pair, system_a, system_b, sentence, left_system, right_system,
              chosen_side, chosen_system, answered_at, response_ms)

``judgments`` has the primary key ``(participant, idx)``: a trial cannot be answered twice, whatever the
client sends.
"""

from __future__ import annotations

import secrets
import sqlite3
import time
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY, token TEXT UNIQUE NOT NULL, seed INTEGER NOT NULL, created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    participant TEXT NOT NULL REFERENCES participants(id), idx INTEGER NOT NULL, pair INTEGER NOT NULL,
    system_a TEXT NOT NULL, system_b TEXT NOT NULL, sentence TEXT NOT NULL,
    left_system TEXT NOT NULL, right_system TEXT NOT NULL, left_key TEXT NOT NULL, right_key TEXT NOT NULL,
    PRIMARY KEY (participant, idx));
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


class Store:
    def __init__(self, path):
        self.path = Path(path)
        with self._connect() as c:
            c.execute("PRAGMA journal_mode=WAL")
            c.executescript(SCHEMA)

    def _connect(self) -> sqlite3.Connection:
        c = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        c.execute("PRAGMA synchronous=FULL")
        c.execute("PRAGMA foreign_keys=ON")
        return c

    def new_participant(self, study) -> tuple[str, str]:
        """A new anonymous participant with their trials; returns ``(id, token)``."""
        pid, token = secrets.token_hex(6), secrets.token_urlsafe(24)
        seed = secrets.randbits(63)
        trials = study.assign(seed)
        c = self._connect()
        try:
            c.execute("BEGIN IMMEDIATE")
            c.execute("INSERT INTO participants VALUES (?, ?, ?, ?)", (pid, token, seed, time.time()))
            c.executemany("INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                          [(pid, i, t["pair"], t["a"], t["b"], t["sentence"], t["left"], t["right"], t["left_key"],
                            t["right_key"]) for i, t in enumerate(trials)])
            c.execute("COMMIT")
        except BaseException:
            c.execute("ROLLBACK")
            raise
        finally:
            c.close()
        return pid, token

    def participant(self, token) -> str | None:
        if not isinstance(token, str) or not token:
            return None
        c = self._connect()
        try:
            row = c.execute("SELECT id FROM participants WHERE token = ?", (token,)).fetchone()
        finally:
            c.close()
        return row[0] if row else None

    def progress(self, pid: str) -> tuple[int, int, dict | None]:
        """``(answered, total, next trial or None)`` of a participant."""
        c = self._connect()
        try:
            total = c.execute("SELECT COUNT(*) FROM trials WHERE participant = ?", (pid,)).fetchone()[0]
            done = c.execute("SELECT COUNT(*) FROM judgments WHERE participant = ?", (pid,)).fetchone()[0]
            row = c.execute("""SELECT t.idx, t.left_key, t.right_key FROM trials t WHERE t.participant = ? AND
                               NOT EXISTS (SELECT 1 FROM judgments j WHERE j.participant = t.participant AND
                               j.idx = t.idx) ORDER BY t.idx LIMIT 1""", (pid,)).fetchone()
        finally:
            c.close()
        nxt = None if row is None else {"index": row[0], "left": row[1], "right": row[2]}
        return done, total, nxt

    def answer(self, pid: str, idx: int, side: str, response_ms: int | None) -> dict:
        """Store the judgment of trial ``idx`` (which must be the participant's next unanswered trial)."""
        c = self._connect()
        try:
            c.execute("BEGIN IMMEDIATE")
            t = c.execute("""SELECT pair, system_a, system_b, sentence, left_system, right_system FROM trials
                             WHERE participant = ? AND idx = ?""", (pid, idx)).fetchone()
            if t is None:
                c.execute("ROLLBACK")
                raise NotYourTrial(f"trial {idx} is not one of this participant's trials")
            if c.execute("SELECT 1 FROM judgments WHERE participant = ? AND idx = ?", (pid, idx)).fetchone():
                c.execute("ROLLBACK")
                raise AlreadyAnswered(f"trial {idx} is already answered")
            first_open = c.execute("""SELECT MIN(t.idx) FROM trials t WHERE t.participant = ? AND NOT EXISTS
                                      (SELECT 1 FROM judgments j WHERE j.participant = t.participant AND
                                      j.idx = t.idx)""", (pid,)).fetchone()[0]
            if first_open != idx:
                c.execute("ROLLBACK")
                raise NotYourTrial(f"trial {idx} is not the current trial (that is {first_open})")
            pair, a, b, sentence, left, right = t
            chosen = left if side == "left" else right
            c.execute("INSERT INTO judgments VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                      (pid, idx, pair, a, b, sentence, left, right, side, chosen, time.time(), response_ms))
            c.execute("COMMIT")
        except sqlite3.IntegrityError:
            c.execute("ROLLBACK")
            raise AlreadyAnswered(f"trial {idx} is already answered") from None
        finally:
            c.close()
        return {"index": idx, "side": side}

    def judgments(self) -> list[dict]:
        c = self._connect()
        try:
            c.row_factory = sqlite3.Row
            rows = c.execute("SELECT * FROM judgments ORDER BY answered_at, participant, idx").fetchall()
        finally:
            c.close()
        return [dict(r) for r in rows]
