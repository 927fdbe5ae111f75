"""The job life cycle under load and faults, against real servers: cancellation, a full queue,
workers killed mid-job, the service killed or restarted with jobs in flight, expiry."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import time

import pytest

from tests.harness import http_json

#: Long enough to be caught running, and never finished by a test: four maps' runs of six directions,
#: minutes on one core here and still over a minute on a host several times faster (one map's run
#: once finished inside a 15 s limit on CI).
LONG = {"iterations": 5000, "directions": 6, "n_samples": 4}
#: A few seconds on one core.
SHORT = {"iterations": 120, "directions": 2}


def submit(s, cloud, **opts):
    st, _, job = http_json("POST", s.url("/grasp"), {"points": cloud.tolist(), **opts})
    assert st == 202, job
    return job["id"]


def job(s, job_id, wait=0.0):
    st, _, j = http_json("GET", s.url(f"/jobs/{job_id}?wait={wait}"), timeout=wait + 30)
    assert st == 200, j
    return j


def until(s, job_id, pred, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        j = job(s, job_id)
        if pred(j):
            return j
        time.sleep(0.05)
    pytest.fail(f"job {job_id} never reached the condition; last: {j['state']} {j['progress']}")


def running_with_progress(j):
    return j["state"] == "running" and j["progress"] is not None and j["progress"]["done"] > 0


def metric(s, name: str) -> float:
    text = http_json("GET", s.url("/metrics"))[2].decode()
    line = next(x for x in text.splitlines() if x.startswith(name + " "))
    return float(line.split()[1])


def test_cancel_queued_and_running(start_service, box_cloud):
    s = start_service(grpc=False)
    pids = s.worker_pids()
    first = submit(s, box_cloud, **LONG)
    second = submit(s, box_cloud, **LONG)
    until(s, first, running_with_progress)
    assert job(s, second)["state"] == "queued"

    st, _, j = http_json("DELETE", s.url(f"/jobs/{second}"))
    assert st == 200 and j["state"] == "cancelled" and j["error"]["detail"] == "cancelled while queued"

    st, _, j = http_json("DELETE", s.url(f"/jobs/{first}"))
    assert st == 200 and j["cancel_requested"] is True
    t0 = time.time()
    j = job(s, first, wait=30)
    # Cancellation is read between iterations: it ends within a moment, not after 5000 iterations.
    assert j["state"] == "cancelled" and time.time() - t0 < 10 and j["progress"] is None
    assert j["result"] is None and j["attempts"] == 1
    # The worker was not killed for it, and it takes the next job.
    assert s.worker_pids() == pids
    nxt = submit(s, box_cloud, **SHORT)
    assert job(s, nxt, wait=120)["state"] == "succeeded"
    # Cancelling a finished job leaves it as it is.
    st, _, j = http_json("DELETE", s.url(f"/jobs/{nxt}"))
    assert st == 200 and j["state"] == "succeeded" and j["result"] is not None


def test_full_queue_answers_429_with_retry_after(start_service, box_cloud):
    s = start_service(grpc=False, queue_depth=1)
    running = submit(s, box_cloud, **LONG)
    until(s, running, lambda j: j["state"] == "running")
    queued = submit(s, box_cloud, **LONG)
    st, h, p = http_json("POST", s.url("/grasp"), {"points": box_cloud.tolist(), **SHORT})
    assert st == 429 and h["Content-Type"] == "application/problem+json" and p["type"] == "/problems/queue-full"
    assert int(h["Retry-After"]) >= 1
    assert metric(s, "graingrasp_jobs_rejected_queue_full_total") == 1
    # The refused request left no job behind, and the queue takes work again once there is room.
    http_json("DELETE", s.url(f"/jobs/{queued}"))
    assert submit(s, box_cloud, **SHORT)
    http_json("DELETE", s.url(f"/jobs/{running}"))


def test_killed_worker_job_is_started_again_and_the_next_job_runs(start_service, box_cloud):
    s = start_service(grpc=False)
    j = submit(s, box_cloud, **SHORT)
    until(s, j, running_with_progress)
    (victim,) = s.worker_pids()
    os.kill(victim, signal.SIGKILL)
    done = job(s, j, wait=120)
    assert done["state"] == "succeeded" and done["attempts"] == 2
    (replacement,) = s.worker_pids()
    assert replacement != victim
    assert metric(s, "graingrasp_worker_restarts") == 1
    assert job(s, submit(s, box_cloud, **SHORT), wait=120)["state"] == "succeeded"
    # Structured logs: one JSON object a line, the job id a field of its own.
    records = [json.loads(x) for x in s.log().splitlines() if x.startswith("{")]
    mine = [r["msg"] for r in records if r.get("job_id") == j]
    assert mine[:2] == ["job accepted", "job started"] and mine[-1] == "job succeeded"
    assert any(f"died with signal {signal.SIGKILL.value}" in m and "starting it again" in m for m in mine)


def test_a_job_that_kills_its_worker_twice_fails_with_the_reason(start_service, box_cloud):
    s = start_service(grpc=False)
    j = submit(s, box_cloud, **LONG)
    for attempt in (1, 2):
        until(s, j, lambda x, a=attempt: running_with_progress(x) and x["attempts"] == a)
        (victim,) = s.worker_pids()
        os.kill(victim, signal.SIGKILL)
    done = job(s, j, wait=60)
    assert done["state"] == "failed" and done["attempts"] == 2
    assert done["error"]["type"] == "WorkerLost" and "died with signal 9" in done["error"]["detail"]
    # The pool is whole again.
    until_ready = time.time() + 60
    while http_json("GET", s.url("/readyz"))[0] != 200 and time.time() < until_ready:
        time.sleep(0.2)
    assert job(s, submit(s, box_cloud, **SHORT), wait=120)["state"] == "succeeded"


@pytest.mark.parametrize("how", ["sigkill", "sigterm"])
def test_restart_with_jobs_in_flight_loses_nothing(start_service, box_cloud, how):
    s = start_service(grpc=False)
    ids = [submit(s, box_cloud, **SHORT, seed=i) for i in range(3)]
    until(s, ids[0], running_with_progress)
    if how == "sigkill":
        s.kill()  # the service and its workers, as a power cut would
    else:
        s.stop()
    rows = dict(sqlite3.connect(s.store).execute("SELECT id, state FROM jobs").fetchall())
    assert set(rows) == set(ids) and rows[ids[0]] == "running" and {rows[i] for i in ids[1:]} == {"queued"}
    s.start()
    for i in ids:
        done = job(s, i, wait=120)
        assert done["state"] == "succeeded", done
        # The interrupted start is not held against the job.
        assert done["attempts"] == 1
    assert "re-queued 3 unfinished job(s)" in s.log()


def test_results_expire(start_service, box_cloud):
    s = start_service(grpc=False, env={"GRAINGRASP_RESULT_TTL_S": "2"})
    j = submit(s, box_cloud, **SHORT)
    assert job(s, j, wait=120)["state"] == "succeeded"
    deadline = time.time() + 10
    while time.time() < deadline:
        st, _, p = http_json("GET", s.url(f"/jobs/{j}"))
        if st == 404:
            break
        time.sleep(0.25)
    assert st == 404 and p["type"] == "/problems/job-not-found" and "kept 2 s" in p["detail"]


def test_a_job_over_the_time_limit_fails_and_its_worker_stays(start_service, box_cloud):
    # The limit sits between SHORT (a few seconds) and LONG (minutes) with room both ways:
    # a 2 s limit once failed the SHORT job too on a slower CI host.
    s = start_service(grpc=False, env={"GRAINGRASP_JOB_TIMEOUT_S": "15"})
    pids = s.worker_pids()
    j = submit(s, box_cloud, **LONG)
    done = job(s, j, wait=60)
    assert done["state"] == "failed" and done["attempts"] == 1
    assert done["error"]["type"] == "JobTimeout" and "limit of 15 s" in done["error"]["detail"]
    # Stopped between iterations, not killed: the same worker runs the next job.
    assert s.worker_pids() == pids
    nxt = job(s, submit(s, box_cloud, **SHORT), wait=120)
    assert nxt["state"] == "succeeded", nxt.get("error")


def test_graceful_stop_is_quick_with_a_job_running(start_service, box_cloud):
    s = start_service(grpc=False)
    j = submit(s, box_cloud, **LONG)
    until(s, j, running_with_progress)
    t0 = time.time()
    s.stop()
    # The worker leaves at its next iteration instead of being killed after the grace period (the
    # pool logs a kill); the time bound is loose, only a hang fails it.
    assert s.proc.returncode == 0 and time.time() - t0 < 30
    assert "did not stop within" not in s.log()
    state = sqlite3.connect(s.store).execute("SELECT state FROM jobs WHERE id=?", (j,)).fetchone()[0]
    assert state == "running"  # to run again on the next start


def test_per_key_queue_bound(start_service, box_cloud):
    s = start_service(grpc=False, env={"GRAINGRASP_API_KEYS": "key-a,key-b", "GRAINGRASP_MAX_QUEUED_PER_KEY": "1"})
    a, b = {"X-API-Key": "key-a"}, {"X-API-Key": "key-b"}
    body = {"points": box_cloud.tolist(), **LONG}
    ids = []
    for _ in range(2):  # one runs, one waits
        st, _, j = http_json("POST", s.url("/grasp"), body, a)
        assert st == 202
        ids.append(j["id"])
        until_ok = time.time() + 30
        while http_json("GET", s.url(f"/jobs/{ids[0]}"), headers=a)[2]["state"] != "running" and time.time() < until_ok:
            time.sleep(0.05)
    st, h, p = http_json("POST", s.url("/grasp"), body, a)
    assert st == 429 and "this API key has 1 jobs waiting" in p["detail"] and int(h["Retry-After"]) >= 1
    st, _, j = http_json("POST", s.url("/grasp"), body, b)  # another key still gets in
    assert st == 202
    for jid, hdr in ((ids[1], a), (j["id"], b), (ids[0], a)):
        http_json("DELETE", s.url(f"/jobs/{jid}"), headers=hdr)
