"""The SQLite job store: what is committed survives a new connection; order, expiry, counts."""

import sqlite3

import numpy as np

from service.jobs.local.store import JobStore, StoredJob
from service.jobs.spec import GraspSpec, ReturnOptions


def _job(i: int, created: float) -> StoredJob:
    spec = GraspSpec(points=np.full((70, 3), float(i)), n_samples=2, returns=ReturnOptions(vertices=True))
    pts, cmap = spec.arrays()
    return StoredJob(
        id=f"job{i}",
        kind="grasp",
        state="queued",
        options=spec.options_json(),
        points=pts,
        contact_map=cmap,
        owner=None,
        created=created,
    )


def test_round_trip_survives_reopening(tmp_path):
    path = str(tmp_path / "sub" / "jobs.sqlite3")
    s = JobStore(path)
    for i, t in ((2, 20.0), (1, 10.0), (3, 30.0)):
        s.add(_job(i, t))
    s.started("job1", 11.0, 1)
    s.finished("job3", "succeeded", 31.0, result={"mano": {"transl": [0.1, 0.2, 0.3]}})
    s.finished("job2", "failed", 21.0, error={"type": "InputError", "detail": "x", "field": "points"})
    s.close()
    # A fresh connection (a restarted service) sees exactly what was committed.
    s = JobStore(path)
    unfinished = s.unfinished()
    assert [j.id for j in unfinished] == ["job1"] and unfinished[0].state == "running"
    assert unfinished[0].attempts == 1 and unfinished[0].started == 11.0
    spec = GraspSpec.from_stored(unfinished[0].options, unfinished[0].points, unfinished[0].contact_map)
    assert spec.n_samples == 2 and spec.returns.vertices and np.all(spec.points == 1.0)
    assert s.get("job3").result == {"mano": {"transl": [0.1, 0.2, 0.3]}}
    assert s.get("job2").error["field"] == "points" and s.get("nope") is None
    assert s.counts() == {"queued": 0, "running": 1, "succeeded": 1, "failed": 1, "cancelled": 0}
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_requeue_and_expiry(tmp_path):
    s = JobStore(str(tmp_path / "j.sqlite3"))
    for i in range(3):
        s.add(_job(i, float(i)))
    s.started("job0", 5.0, 1)
    s.requeued("job0", 1)
    assert [(j.id, j.state, j.started) for j in s.unfinished()][0] == ("job0", "queued", None)
    s.finished("job1", "succeeded", 100.0, result={})
    s.finished("job2", "cancelled", 200.0, error={"type": "Cancelled", "detail": "", "field": None})
    assert s.expire(150.0) == ["job1"]
    assert s.get("job1") is None and s.get("job2") is not None and s.get("job0").state == "queued"
