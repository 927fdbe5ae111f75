"""Celery scale-out against the local pool: throughput with 1 and 2 worker processes, and the
queue's overhead per job.

    python bench/celery_throughput.py [--objects 8] [--iterations 300] [--out bench/results/celery]
    python bench/celery_throughput.py --paired 24      # only the paired job-time comparison

A Redis of its own (temporary, AOF on) on a free port; `graingrasp worker --concurrency 1` then
`--concurrency 2` (1 torch thread each) behind `graingrasp serve --broker`; and the local pool with
1 worker, on the same held-out objects (3,000 points, 6 directions). Per job, the overhead is the
client's `POST /grasp?wait` latency minus the worker's own time for the job (`timings.total_s`):
HTTP, validation, the queue, and result delivery (for Celery: Redis, the message, the claim and
polling). Writes results.json and report.md.

``--paired N`` asks where a gap between the backends comes from: both services up at once (one
local worker, one Celery process), N jobs run one at a time in ABBA order (so drift on a shared
machine falls on both), and for each the worker's own time (`timings.total_s`) and the latency.
Writes paired.json and paired.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from service_latency import _pcts, _post, serve, throughput

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests.harness
from tests.harness import CeleryWorker, RedisServer, ServiceProcess  # noqa: E402


def sequential(svc: ServiceProcess, clouds, iterations: int, n: int) -> dict:
    lat, work = [], []
    for p in clouds[:n]:
        t = time.perf_counter()
        _, job = _post(svc.base + "/grasp?wait=600", {"points": p.tolist(), "iterations": iterations})
        lat.append(time.perf_counter() - t)
        assert job["state"] == "succeeded", job
        work.append(job["result"]["timings"]["total_s"])
    over = np.asarray(lat) - np.asarray(work)
    return {"latency_s": _pcts(lat), "overhead_s": _pcts(over)}


def paired(local: ServiceProcess, celery: ServiceProcess, clouds, iterations: int, n: int) -> dict:
    """n jobs per backend, one at a time, in ABBA order over the clouds; per job the worker's own
    time and the latency. Returns medians and the per-pair ratio Celery / local."""
    from tqdm import tqdm

    runs: dict[str, list[dict]] = {"local": [], "celery": []}
    for i in tqdm(range(n), desc="pairs"):
        p = clouds[i % len(clouds)]
        order = ("local", "celery") if i % 2 == 0 else ("celery", "local")
        for name in order:
            svc = local if name == "local" else celery
            t = time.perf_counter()
            _, job = _post(svc.base + "/grasp?wait=600", {"points": p.tolist(), "iterations": iterations})
            assert job["state"] == "succeeded", job
            runs[name].append({"latency_s": time.perf_counter() - t, "work_s": job["result"]["timings"]["total_s"]})
    out: dict = {"pairs": n}
    for name, rs in runs.items():
        out[name] = {k: _pcts([r[k] for r in rs]) for k in ("work_s", "latency_s")}
    ratio = [c["work_s"] / lo["work_s"] for c, lo in zip(runs["celery"], runs["local"], strict=True)]
    out["work_ratio_celery_over_local"] = _pcts(ratio)
    out["runs"] = runs
    return out


def main_paired(args, clouds) -> int:
    out = Path(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        broker = RedisServer(tmp / "redis").start()
        local = celery = w = None
        try:
            local = serve(tmp / "local", 1)
            w = CeleryWorker(tmp / "worker", broker.url, 1).start()
            celery = serve(tmp / "celery", 1, env={"GRAINGRASP_BROKER_URL": broker.url})
            res = paired(local, celery, clouds, args.iterations, args.paired)
        finally:
            for svc in (local, celery):
                if svc is not None:
                    svc.stop()
            if w is not None:
                w.stop()
            broker.stop()
    res.update(iterations=args.iterations, cpu=os.cpu_count())
    (out / "paired.json").write_text(json.dumps(res, indent=1))
    lw, cw, r = res["local"]["work_s"], res["celery"]["work_s"], res["work_ratio_celery_over_local"]
    ll, cl = res["local"]["latency_s"], res["celery"]["latency_s"]
    lines = [
        "# Local pool against Celery, job by job",
        "",
        f"{args.paired} jobs per backend, one at a time in ABBA order, both services up at once (1 local worker, "
        f"1 Celery process, 1 torch thread each), 3000 points, 6 directions x {args.iterations} iterations, "
        f"{res['cpu']} cores. Written by `python bench/celery_throughput.py --paired {args.paired}`.",
        "",
        "| backend | worker's own time p50 (min-max) s | latency p50 s |",
        "|---|---|---|",
        f"| local | {lw['p50']:.2f} ({lw['min']:.2f}-{lw['max']:.2f}) | {ll['p50']:.2f} |",
        f"| celery | {cw['p50']:.2f} ({cw['min']:.2f}-{cw['max']:.2f}) | {cl['p50']:.2f} |",
        "",
        f"- Worker's own time, Celery over local, per pair: median x{r['p50']:.3f} (min x{r['min']:.3f}, "
        f"max x{r['max']:.3f}).",
    ]
    (out / "paired.md").write_text("\n".join(lines) + "\n")
    print((out / "paired.md").read_text())
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", type=int, default=8)
    ap.add_argument("--sequential", type=int, default=4, help="jobs run one at a time for the overhead")
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--out", default="bench/results/celery")
    ap.add_argument("--paired", type=int, default=0, help="only the paired job-time comparison, N jobs each")
    args = ap.parse_args()
    from tqdm import tqdm

    from model.data.engine import posed_object
    from model.objects.split import object_ids

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = object_ids("test")[: args.objects]
    clouds = [posed_object(o, 1000 + i, 3000)[1] for i, o in enumerate(tqdm(names, desc="objects"))]
    if args.paired:
        return main_paired(args, clouds)
    res: dict = {"objects": names, "iterations": args.iterations, "cpu": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print("local pool, 1 worker...", flush=True)
        svc = serve(tmp / "local", 1)
        try:
            res["local_1"] = {
                "throughput": throughput(svc, clouds, args.iterations, 0),
                **sequential(svc, clouds, args.iterations, args.sequential),
            }
        finally:
            svc.stop()
        broker = RedisServer(tmp / "redis").start()
        try:
            svc = None
            try:
                for n in (1, 2):
                    print(f"celery, {n} worker process(es)...", flush=True)
                    w = CeleryWorker(tmp / f"worker{n}", broker.url, n).start()
                    try:
                        # The API is ready once a worker is: started after the first one.
                        svc = svc or serve(tmp / "celery", 1, env={"GRAINGRASP_BROKER_URL": broker.url})
                        entry = {"throughput": throughput(svc, clouds, args.iterations, 0)}
                        if n == 1:
                            entry.update(sequential(svc, clouds, args.iterations, args.sequential))
                        res[f"celery_{n}"] = entry
                    finally:
                        w.stop()
            finally:
                if svc is not None:
                    svc.stop()
        finally:
            broker.stop()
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
        *(
            f"| {k.split('_')[0]} | {k.split('_')[1]} | {res[k]['throughput']['grasps_per_min']:.2f} | "
            f"{res[k]['throughput']['succeeded']}/{res[k]['throughput']['jobs']} |"
            for k in ("local_1", "celery_1", "celery_2")
        ),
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
