"""The durable job store: every accepted job, its state and its result, in one SQLite file.

A job is written (and committed) before the service answers 202, so a crash or restart after
that loses nothing: on start the backend re-queues what was queued or running. WAL mode keeps a
committed job safe from a killed process. The store is used from one thread (the event loop).
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path

from ..base import STATES, TERMINAL

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    state TEXT NOT NULL,
    options TEXT NOT NULL,
    points BLOB NOT NULL,
    contact_map BLOB,
    owner TEXT,
    created REAL NOT NULL,
    started REAL,
    finished REAL,
    attempts INTEGER NOT NULL DEFAULT 0,
    result TEXT,
    error TEXT
);
CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state);
CREATE INDEX IF NOT EXISTS jobs_finished ON jobs(finished);
"""


@dataclass
class StoredJob:
    """One row. Times are Unix seconds; result and error are JSON-ready dicts."""

    id: str
    kind: str
    state: str
    options: str
    points: bytes
    contact_map: bytes | None
    owner: str | None
    created: float
    started: float | None = None
    finished: float | None = None
    attempts: int = 0
    result: dict | None = None
    error: dict | None = None


class JobStore:
    """path: a file (its folder is created) or ":memory:"."""

    def __init__(self, path: str):
        if path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)

    def close(self) -> None:
        self._db.close()

    def add(self, job: StoredJob) -> None:
        self._db.execute(
            "INSERT INTO jobs (id, kind, state, options, points, contact_map, owner, created, attempts) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                job.id,
                job.kind,
                job.state,
                job.options,
                job.points,
                job.contact_map,
                job.owner,
                job.created,
                job.attempts,
            ),
        )

    def started(self, job_id: str, at: float, attempts: int) -> None:
        self._db.execute("UPDATE jobs SET state='running', started=?, attempts=? WHERE id=?", (at, attempts, job_id))

    def requeued(self, job_id: str, attempts: int) -> None:
        self._db.execute("UPDATE jobs SET state='queued', started=NULL, attempts=? WHERE id=?", (attempts, job_id))

    def finished(self, job_id: str, state: str, at: float, result: dict | None = None, error: dict | None = None):
        assert state in TERMINAL
        self._db.execute(
            "UPDATE jobs SET state=?, finished=?, result=?, error=? WHERE id=?",
            (
                state,
                at,
                None if result is None else json.dumps(result),
                None if error is None else json.dumps(error),
                job_id,
            ),
        )

    def get(self, job_id: str) -> StoredJob | None:
        row = self._db.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
        return None if row is None else _row(row)

    def unfinished(self) -> list[StoredJob]:
        """Queued and running jobs, oldest first (the order they are re-queued in)."""
        rows = self._db.execute(
            "SELECT * FROM jobs WHERE state IN ('queued', 'running') ORDER BY created, rowid"
        ).fetchall()
        return [_row(r) for r in rows]

    def expire(self, before: float) -> list[str]:
        """Delete finished jobs that finished before ``before``; returns their ids."""
        ids = [
            r[0] for r in self._db.execute("SELECT id FROM jobs WHERE finished IS NOT NULL AND finished < ?", (before,))
        ]
        self._db.execute("DELETE FROM jobs WHERE finished IS NOT NULL AND finished < ?", (before,))
        return ids

    def counts(self) -> dict[str, int]:
        got = dict(self._db.execute("SELECT state, COUNT(*) FROM jobs GROUP BY state").fetchall())
        return {s: int(got.get(s, 0)) for s in STATES}


def _row(r) -> StoredJob:
    return StoredJob(
        id=r[0],
        kind=r[1],
        state=r[2],
        options=r[3],
        points=r[4],
        contact_map=r[5],
        owner=r[6],
        created=r[7],
        started=r[8],
        finished=r[9],
        attempts=r[10],
        result=None if r[11] is None else json.loads(r[11]),
        error=None if r[12] is None else json.loads(r[12]),
    )
