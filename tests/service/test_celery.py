"""The Celery backend against real processes: a Redis server of the test's own (AOF on), a
`graingrasp worker` with 2 processes, and `graingrasp serve` pointed at the same broker."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from tests.harness import CeleryWorker, RedisServer, http_json
from tests.service.test_jobs import LONG, SHORT, job, running_with_progress, submit, until
from tests.system_tools import require


@pytest.fixture(autouse=True)
def _redis_server_installed():
    require("redis-server", package="redis-server")


@pytest.fixture
def stack(tmp_path, start_service):
    """(redis, worker, start_api): a Redis, a 2-process worker, and a factory of API replicas."""
    r = RedisServer(tmp_path).start()
    w = CeleryWorker(tmp_path, r.url).start()

    def api(**kw):
        env = dict(kw.pop("env", {}), GRAINGRASP_BROKER_URL=r.url)
        return start_service(grpc=kw.pop("grpc", False), env=env, **kw)

    yield r, w, api
    w.stop()
    r.stop()


def test_grasp_end_to_end_through_celery_on_two_processes(stack, box_cloud):
    r, w, api = stack
    s = api()
    st, _, info = http_json("GET", s.url("/readyz"))
    assert st == 200 and info["workers_alive"] == 2
    ids = [submit(s, box_cloud, **SHORT, seed=i) for i in range(2)]
    # Both run at once, one per process.
    until(s, ids[1], lambda j: j["state"] == "running")
    assert job(s, ids[0])["state"] == "running"
    workers = {r.client().hget(f"graingrasp:job:{i}", "worker") for i in ids}
    assert len(workers) == 2
    for i in ids:
        done = job(s, i, wait=120)
        assert done["state"] == "succeeded" and done["attempts"] == 1, done
        res = done["result"]
        assert len(res["mano"]["hand_pose"]) == 45 and res["hand_model"]["name"] == "builtin"
        assert done["progress"]["fraction"] == 1.0 and res["timings"]["queued_s"] >= 0
    # The record keeps no cloud once the job ended, and expires.
    key = f"graingrasp:job:{ids[0]}"
    assert not r.client().hexists(key, "points") and 0 < r.client().ttl(key) <= 86400
    # The hand export and /metrics work the same as with the local pool.
    assert http_json("GET", s.url(f"/jobs/{ids[0]}/hand.obj"))[0] == 200
    text = http_json("GET", s.url("/metrics"))[2].decode()
    assert 'graingrasp_jobs{state="succeeded"} 2.0' in text and "graingrasp_workers_alive 2.0" in text


def test_killed_worker_process_job_is_redelivered_and_completes(stack, box_cloud):
    r, w, api = stack
    s = api()
    j = submit(s, box_cloud, **SHORT)
    until(s, j, running_with_progress)
    host_pid = r.client().hget(f"graingrasp:job:{j}", "worker").decode()
    os.kill(int(host_pid.rsplit(":", 1)[1]), signal.SIGKILL)
    done = job(s, j, wait=120)
    assert done["state"] == "succeeded" and done["attempts"] == 2, done
    assert r.client().hget(f"graingrasp:job:{j}", "worker").decode() != host_pid
    assert int(r.client().get("graingrasp:redeliveries")) == 1
    # The pool replaced the process; the next job runs.
    assert job(s, submit(s, box_cloud, **SHORT), wait=120)["state"] == "succeeded"


def test_a_job_that_kills_its_worker_every_time_is_failed_not_looped(stack, box_cloud):
    r, w, api = stack
    s = api()
    j = submit(s, box_cloud, **LONG)
    for attempt in (1, 2):
        until(s, j, lambda x, a=attempt: running_with_progress(x) and x["attempts"] == a)
        pid = int(r.client().hget(f"graingrasp:job:{j}", "worker").decode().rsplit(":", 1)[1])
        os.kill(pid, signal.SIGKILL)
    done = job(s, j, wait=60)
    assert done["state"] == "failed" and done["error"]["type"] == "WorkerLost", done
    assert "started 2 time(s)" in done["error"]["detail"]


def test_redis_and_api_restarts_lose_no_accepted_job(stack, box_cloud):
    r, w, api = stack
    w.stop()  # nothing runs: the jobs wait in the broker
    s = api(wait_path="/healthz")
    ids = [submit(s, box_cloud, **SHORT, seed=i) for i in range(3)]
    assert all(job(s, i)["state"] == "queued" for i in ids)
    r.stop()
    # Without Redis the API says it can't serve (503), it does not fail (500).
    st, h, p = http_json("GET", s.url(f"/jobs/{ids[0]}"))
    assert st == 503 and p["type"] == "/problems/not-ready" and h["Retry-After"]
    assert http_json("POST", s.url("/grasp"), {"points": box_cloud.tolist()})[0] == 503
    assert http_json("GET", s.url("/readyz"))[0] == 503
    s.stop()
    r.start()  # from its append-only file
    w.start()
    s.start()  # a fresh API process: it holds nothing of its own
    for i in ids:
        done = job(s, i, wait=120)
        assert done["state"] == "succeeded", done


def test_two_api_replicas_see_the_same_jobs(stack, box_cloud):
    r, w, api = stack
    a, b = api(), api()
    j = submit(a, box_cloud, **SHORT)
    assert job(b, j, wait=120)["state"] == "succeeded"
    assert job(a, j)["result"] == job(b, j)["result"]


def test_cancel_queued_and_running(stack, box_cloud):
    r, w, api = stack
    s = api()
    running = [submit(s, box_cloud, **LONG, seed=i) for i in range(2)]
    for i in running:
        until(s, i, running_with_progress)
    queued = submit(s, box_cloud, **SHORT)
    assert job(s, queued)["state"] == "queued"
    st, _, v = http_json("DELETE", s.url(f"/jobs/{queued}"))
    assert st == 200 and v["state"] == "cancelled" and v["error"]["detail"] == "cancelled while queued"
    for i in running:
        st, _, v = http_json("DELETE", s.url(f"/jobs/{i}"))
        assert st == 200 and v["cancel_requested"] is True
    for i in running:
        v = job(s, i, wait=30)
        assert v["state"] == "cancelled" and v["attempts"] == 1
    # Cancelling stopped the jobs, not the processes; a revoked queued job never ran.
    assert job(s, submit(s, box_cloud, **SHORT), wait=120)["state"] == "succeeded"
    assert r.client().hget(f"graingrasp:job:{queued}", "attempts") == b"0"


def test_bad_input_and_full_queue_behave_as_with_the_local_pool(stack, box_cloud):
    r, w, api = stack
    w.stop()
    s = api(queue_depth=1, wait_path="/healthz")
    st, _, p = http_json("POST", s.url("/grasp"), {"points": box_cloud.tolist()[:10]})
    assert st == 422 and p["field"] == "points"
    st, _, p = http_json(
        "POST",
        s.url("/grasp"),
        {"points": box_cloud.tolist(), "finger_weights": {f: 0 for f in ("thumb", "index", "middle", "ring", "pinky")}},
    )
    assert st == 422 and p["field"] == "finger_weights"
    assert http_json("GET", s.url("/jobs/feedfacefeedface"))[0] == 404
    first = submit(s, box_cloud, **SHORT)
    st, h, p = http_json("POST", s.url("/grasp"), {"points": box_cloud.tolist(), **SHORT})
    assert st == 429 and int(h["Retry-After"]) >= 1 and p["type"] == "/problems/queue-full"
    # No worker is up: the API says it is not ready, and the accepted job waits for one.
    assert http_json("GET", s.url("/readyz"))[0] == 503
    w.start()
    assert job(s, first, wait=120)["state"] == "succeeded"


def test_worker_stopped_with_sigterm_gives_its_job_back(stack, box_cloud):
    """SIGTERM is a cold shutdown with a soft timeout: a job that can't finish in it is handed back
    to the queue and finished by the next worker."""
    r, w, api = stack
    s = api()
    # Two maps of 3,000 iterations: well beyond the 20 s the shutdown grants on this machine.
    j = submit(s, box_cloud, **{**LONG, "iterations": 3000, "n_samples": 2})
    until(s, j, running_with_progress)
    t0 = time.time()
    w.stop()
    assert time.time() - t0 < 40
    assert job(s, j)["state"] == "running"  # not failed, not lost
    w.start()
    done = job(s, j, wait=180)
    assert done["state"] == "succeeded" and done["attempts"] == 2, done


def test_a_job_over_the_time_limit_fails_with_the_reason(stack, box_cloud, tmp_path):
    r, w, api = stack
    w.stop()
    # Between SHORT (a few seconds) and LONG (minutes), with room both ways on a slow host.
    strict = CeleryWorker(tmp_path, r.url, concurrency=1, env={"GRAINGRASP_JOB_TIMEOUT_S": "15"}).start()
    try:
        s = api()
        done = job(s, submit(s, box_cloud, **LONG), wait=90)
        assert done["state"] == "failed" and done["error"]["type"] == "JobTimeout", done
        assert "limit of 15 s" in done["error"]["detail"] and done["attempts"] == 1
        # The soft limit stopped the job, not the process: the next one runs on it.
        nxt = job(s, submit(s, box_cloud, **SHORT), wait=120)
        assert nxt["state"] == "succeeded", nxt.get("error")
    finally:
        strict.stop()


def test_the_sdk_over_grpc_with_celery_workers(stack, box_cloud):
    """The gRPC servicer over the Celery backend, through the SDK: the same result as over HTTP,
    progress from the watch stream, cancel, and a watch that outlives a Redis restart (the stream
    fails UNAVAILABLE while the broker is away; the client opens it again)."""
    from graingrasp_client import GraspClient, JobCancelled, RetryPolicy

    r, w, api = stack
    s = api(grpc=True)
    patient = RetryPolicy(attempts=60, backoff_s=0.25, max_backoff_s=1.0)
    with GraspClient(s.grpc_target, transport="grpc", retry=patient) as gc:
        seen: list[float] = []
        res = gc.grasp(box_cloud, **SHORT, progress=lambda f, j: seen.append(f), timeout=180)
        over_http = job(s, res.job_id)["result"]
        np.testing.assert_allclose(res.hand_pose, over_http["mano"]["hand_pose"], rtol=0, atol=1e-6)
        assert res.hand_model["name"] == over_http["hand_model"]["name"] == "builtin"
        assert seen[-1] == 1.0 and seen == sorted(seen) and len(seen) >= 2, seen

        running = gc.submit(box_cloud, **LONG)
        deadline = time.time() + 120
        while gc.job(running.id).state != "running":
            assert time.time() < deadline, "the long job never started"
            time.sleep(0.1)
        assert gc.cancel(running.id).state in ("cancelled", "running")
        with pytest.raises(JobCancelled):
            gc.result(running.id, timeout=60)

        w.stop()  # the job waits in the broker while Redis goes away and comes back
        queued = gc.submit(box_cloud, **SHORT, seed=5)
        out: dict = {}

        def wait():
            try:
                out["result"] = gc.result(queued.id, timeout=240)
            except Exception as exc:  # noqa: BLE001 (reported below)
                out["error"] = exc

        waiter = threading.Thread(target=wait)
        waiter.start()
        time.sleep(1.0)
        r.stop()
        time.sleep(2.0)
        assert waiter.is_alive() and not out, out
        r.start()
        w.start()
        waiter.join(240)
    assert "error" not in out, out.get("error")
    assert out["result"].job_id == queued.id and out["result"].hand_pose.shape == (45,)


def test_a_redis_restart_while_a_job_runs_loses_no_job(stack, box_cloud):
    """Redis goes away for 2 s while a worker runs a job. The job's progress writes meet a dead
    broker and must not end it, and the worker must reconnect (Celery 5.7.0's hung instead: see
    pyproject.toml). The job ends succeeded, and the next one runs."""
    r, w, api = stack
    s = api()
    j = submit(s, box_cloud, iterations=2000, directions=6)
    until(s, j, running_with_progress)
    r.stop()
    time.sleep(2.0)
    r.start()
    done = job(s, j, wait=240)
    assert done["state"] == "succeeded", (done, w.log()[-3000:])
    assert job(s, submit(s, box_cloud, **SHORT), wait=120)["state"] == "succeeded"


def test_a_whole_worker_lost_mid_job_is_published_again(stack, box_cloud):
    """The worker's whole process group SIGKILLed (a host lost): no parent is left to re-queue the
    job and Redis would hand its message back only after the visibility timeout. The API sees the
    heartbeat expire and publishes the job again; a fresh worker runs it as attempt 2."""
    r, w, api = stack
    s = api()
    j = submit(s, box_cloud, iterations=1000, directions=6)
    until(s, j, running_with_progress)
    os.killpg(w.proc.pid, signal.SIGKILL)
    w.proc.wait(10)
    w.start()  # its heartbeats have not expired yet: the API must wait them out, not guess
    done = job(s, j, wait=180)
    assert done["state"] == "succeeded" and done["attempts"] == 2, done
    assert "is gone: publishing the job again" in s.log()
    assert int(r.client().get("graingrasp:redeliveries")) == 1
