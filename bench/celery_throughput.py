"""Celery scale-out against the local pool: throughput with 1 and 2 worker processes, and the
queue's overhead per job.

    python bench/celery_throughput.py [--objects 8] [--iterations 300] [--out bench/results/celery]

A Redis of its own (temporary, AOF on) on a free port; `graingrasp worker --concurrency 1` then
`--concurrency 2` (1 torch thread each) behind `graingrasp serve --broker`; and the local pool with
1 worker, on the same held-out objects (3,000 points, 6 directions). Per job, the overhead is the
client's `POST /grasp?wait` latency minus the worker's own time for the job (`timings.total_s`):
HTTP, validation, the queue, and result delivery (for Celery: Redis, the message, the claim and
polling). Writes results.json and report.md.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from service_latency import REPO, Service, _free_port, _pcts, _post, throughput  # noqa: E402


def _redis(tmp: Path) -> tuple[subprocess.Popen, str]:
    import redis

    port = _free_port()
    proc = subprocess.Popen(["redis-server", "--port", str(port), "--dir", str(tmp), "--appendonly", "yes",
                             "--save", ""], stdout=subprocess.DEVNULL)  # fmt: skip
    client = redis.Redis(port=port)
    for _ in range(100):
        try:
            client.ping()
            break
        except redis.ConnectionError:
            time.sleep(0.05)
    return proc, f"redis://127.0.0.1:{port}/0"


def _worker(broker: str, n: int, log: Path) -> subprocess.Popen:
    import redis

    exe = Path(sys.executable).parent / "graingrasp"
    proc = subprocess.Popen([str(exe), "worker", "--concurrency", str(n), "--threads", "1"], cwd=REPO,
                            env=dict(os.environ, GRAINGRASP_BROKER_URL=broker), stdout=open(log, "wb"),
                            stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    client = redis.Redis.from_url(broker)
    while len(list(client.scan_iter(match="graingrasp:worker:*"))) < n:
        time.sleep(0.2)
    return proc


def _stop_worker(proc: subprocess.Popen, broker: str) -> None:
    import redis

    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(60)
    client = redis.Redis.from_url(broker)
    for k in client.scan_iter(match="graingrasp:worker:*"):
        client.delete(k)


def sequential(svc: Service, clouds, iterations: int, n: int) -> dict:
    lat, work = [], []
    for p in clouds[:n]:
        t = time.perf_counter()
        _, job = _post(svc.base + "/grasp?wait=600", {"points": p.tolist(), "iterations": iterations})
        lat.append(time.perf_counter() - t)
        assert job["state"] == "succeeded", job
        work.append(job["result"]["timings"]["total_s"])
    over = np.asarray(lat) - np.asarray(work)
    return {"latency_s": _pcts(lat), "overhead_s": _pcts(over)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", type=int, default=8)
    ap.add_argument("--sequential", type=int, default=4, help="jobs run one at a time for the overhead")
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--out", default="bench/results/celery")
    args = ap.parse_args()
    from tqdm import tqdm

    from model.data.engine import posed_object
    from model.objects.split import object_ids

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = object_ids("test")[: args.objects]
    clouds = [posed_object(o, 1000 + i, 3000)[1] for i, o in enumerate(tqdm(names, desc="objects"))]
    res: dict = {"objects": names, "iterations": args.iterations, "cpu": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print("local pool, 1 worker...", flush=True)
        svc = Service(1, tmp / "local.sqlite3")
        try:
            res["local_1"] = {"throughput": throughput(svc, clouds, args.iterations, 0),
                              **sequential(svc, clouds, args.iterations, args.sequential)}  # fmt: skip
        finally:
            svc.stop()
        redis_proc, broker = _redis(tmp)
        try:
            svc = None
            try:
                for n in (1, 2):
                    print(f"celery, {n} worker process(es)...", flush=True)
                    w = _worker(broker, n, tmp / f"worker{n}.log")
                    try:
                        # The API is ready once a worker is: started after the first one.
                        svc = svc or Service(1, tmp / "celery.sqlite3", env={"GRAINGRASP_BROKER_URL": broker})
                        entry = {"throughput": throughput(svc, clouds, args.iterations, 0)}
                        if n == 1:
                            entry.update(sequential(svc, clouds, args.iterations, args.sequential))
                        res[f"celery_{n}"] = entry
                    finally:
                        _stop_worker(w, broker)
            finally:
                if svc is not None:
                    svc.stop()
        finally:
            redis_proc.terminate()
            redis_proc.wait(10)
    c1, c2, l1 = (res[k]["throughput"]["grasps_per_min"] for k in ("celery_1", "celery_2", "local_1"))
    res["scaling_celery_2_over_1"] = c2 / c1
    res["celery_1_over_local_1"] = c1 / l1
    (out / "results.json").write_text(json.dumps(res, indent=1))
    lo, co = res["local_1"]["overhead_s"], res["celery_1"]["overhead_s"]
    lines = [
        "# Celery scale-out against the local pool",
        "",
        f"{len(names)} held-out test objects, 3000 points, 6 directions x {args.iterations} iterations, "
        f"1 torch thread per worker process, {res['cpu']} cores. Written by `python bench/celery_throughput.py`.",
        "",
        "| backend | worker processes | grasps / min | jobs succeeded |",
        "|---|---|---|---|",
        *(f"| {k.split('_')[0]} | {k.split('_')[1]} | {res[k]['throughput']['grasps_per_min']:.2f} | "
          f"{res[k]['throughput']['succeeded']}/{res[k]['throughput']['jobs']} |"
          for k in ("local_1", "celery_1", "celery_2")),
        "",
        f"- Celery scaling, 2 processes over 1: **x{res['scaling_celery_2_over_1']:.2f}**; Celery with 1 "
        f"process against the local pool with 1: x{res['celery_1_over_local_1']:.3f}.",
        f"- Overhead per job outside the worker's own time (latency minus `timings.total_s`, {lo['n']} jobs "
        f"one at a time): local pool median {lo['p50'] * 1e3:.0f} ms (p95 {lo['p95'] * 1e3:.0f}), Celery median "
        f"{co['p50'] * 1e3:.0f} ms (p95 {co['p95'] * 1e3:.0f}): the queue adds "
        f"{(co['p50'] - lo['p50']) * 1e3:.0f} ms per job.",
    ]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
