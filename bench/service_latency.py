"""The service's latency, throughput and overhead over calling DCoG directly.

    python bench/service_latency.py [--objects 8] [--iterations 300] [--out bench/results/service]

On held-out test objects (scaled and posed at random, 3,000 points each):
1. direct: ``run_grasp_job`` in this process with 1 torch thread, the work a worker does, once
   before and once after the service runs (their mean is the baseline, their spread the drift);
2. a real ``graingrasp serve`` with 1 worker x 1 thread: ``/contact_maps`` latency (50 calls),
   ``/grasp?wait`` latency one job at a time (the overhead is this over direct, per object), then
   all objects submitted at once (grasps per minute);
3. the same service with 2 workers x 1 thread: grasps per minute.
Writes results.json, report.md and latency.png.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests.harness
from tests.harness import ServiceProcess  # noqa: E402


def _post(url: str, body: dict, timeout: float = 900) -> tuple[int, dict]:
    req = urllib.request.Request(url, json.dumps(body).encode(), {"Content-Type": "application/json"}, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        raise RuntimeError(f"{url}: {e.code} {e.read().decode(errors='replace')}") from None


def _get(url: str, timeout: float = 900) -> dict:
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return json.loads(r.read())


def serve(tmp: Path, workers: int, env: dict | None = None, queue_depth: int = 1000) -> ServiceProcess:
    """A started ``graingrasp serve`` (HTTP only) whose store and logs are in ``tmp``."""
    return ServiceProcess(tmp, workers=workers, grpc=False, env=env, queue_depth=queue_depth).start()


def _pcts(xs) -> dict:
    a = np.asarray(xs, dtype=float)
    return {
        "n": len(a),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "min": float(a.min()),
        "max": float(a.max()),
    }


def direct_times(clouds, iterations: int, seed: int) -> list[float]:
    import torch

    from service.jobs.execute import run_grasp_job
    from service.jobs.spec import GraspSpec
    from service.learned import load_pipeline
    from service.settings import Settings

    torch.set_num_threads(1)
    settings = Settings()
    pipe = load_pipeline(settings.model_copy(update={"mano_model": "builtin"}))
    times = []
    for pts in clouds:
        spec = GraspSpec(points=pts, iterations=iterations, seed=seed)
        t = time.perf_counter()
        run_grasp_job(pipe, spec)
        times.append(time.perf_counter() - t)
    return times


def throughput(svc: ServiceProcess, clouds, iterations: int, seed: int) -> dict:
    t0 = time.perf_counter()
    ids = [
        _post(svc.base + "/grasp", {"points": p.tolist(), "iterations": iterations, "seed": seed})[1]["id"]
        for p in clouds
    ]
    states = [_get(f"{svc.base}/jobs/{i}?wait=600")["state"] for i in ids]
    wall = time.perf_counter() - t0
    return {
        "jobs": len(ids),
        "wall_s": wall,
        "grasps_per_min": 60 * len(ids) / wall,
        "succeeded": states.count("succeeded"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", type=int, default=8)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench/results/service")
    ap.add_argument("--report-only", action="store_true", help="rewrite report.md and the plot from results.json")
    args = ap.parse_args()
    if args.report_only:
        _report(json.loads((Path(args.out) / "results.json").read_text()), Path(args.out))
        return 0
    from tqdm import tqdm

    from model.data.engine import posed_object
    from model.objects.split import object_ids

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = object_ids("test")[: args.objects]
    clouds = [posed_object(o, 1000 + i, 3000)[1] for i, o in enumerate(tqdm(names, desc="objects"))]
    res: dict = {
        "objects": names,
        "points": 3000,
        "iterations": args.iterations,
        "directions": 6,
        "cpu": os.cpu_count(),
    }

    print("direct (before)...", flush=True)
    before = direct_times(clouds, args.iterations, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        svc = serve(Path(tmp) / "one", 1)
        try:
            maps = []
            for i in tqdm(range(50), desc="/contact_maps"):
                t = time.perf_counter()
                _post(svc.base + "/contact_maps", {"points": clouds[i % len(clouds)].tolist(), "seed": i})
                maps.append(time.perf_counter() - t)
            grasp, worker = [], []
            for p in tqdm(clouds, desc="/grasp one at a time"):
                t = time.perf_counter()
                st, job = _post(
                    svc.base + "/grasp?wait=600",
                    {"points": p.tolist(), "iterations": args.iterations, "seed": args.seed},
                )
                grasp.append(time.perf_counter() - t)
                assert job["state"] == "succeeded", job
                worker.append(job["result"]["timings"]["total_s"])
            print("throughput, 1 worker...", flush=True)
            one = throughput(svc, clouds, args.iterations, args.seed)
        finally:
            svc.stop()
        svc = serve(Path(tmp) / "two", 2)
        try:
            print("throughput, 2 workers...", flush=True)
            two = throughput(svc, clouds, args.iterations, args.seed)
        finally:
            svc.stop()
    print("direct (after)...", flush=True)
    after = direct_times(clouds, args.iterations, args.seed)

    direct = (np.asarray(before) + np.asarray(after)) / 2
    overhead = np.asarray(grasp) / direct - 1
    res.update(
        {
            "direct_s": {
                "before": before,
                "after": after,
                "median": float(np.median(direct)),
                "drift_median": float(np.median(np.abs(np.asarray(after) / np.asarray(before) - 1))),
            },
            "contact_maps_s": _pcts(maps),
            "grasp_s": _pcts(grasp),
            "grasp_worker_total_s": _pcts(worker),
            "overhead": {
                "median": float(np.median(overhead)),
                "per_object": overhead.tolist(),
                "median_s": float(np.median(np.asarray(grasp) - direct)),
                "outside_worker_median_s": float(np.median(np.asarray(grasp) - np.asarray(worker))),
            },
            "throughput": {"1_worker": one, "2_workers": two, "scaling": two["grasps_per_min"] / one["grasps_per_min"]},
        }
    )
    (out / "results.json").write_text(json.dumps(res, indent=1))
    _report(res, out)
    print((out / "report.md").read_text())
    return 0


def _report(r: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    ax[0].bar(["p50", "p95"], [r["contact_maps_s"]["p50"] * 1e3, r["contact_maps_s"]["p95"] * 1e3], color="#4a7")
    ax[0].set_ylabel("ms")
    ax[0].set_title("/contact_maps latency (3,000 points)")
    d = r["direct_s"]
    x = np.arange(len(r["objects"]))
    ax[1].bar(x - 0.2, (np.asarray(d["before"]) + np.asarray(d["after"])) / 2, 0.4, label="direct run_grasp_job")
    svc = (1 + np.asarray(r["overhead"]["per_object"])) * (np.asarray(d["before"]) + np.asarray(d["after"])) / 2
    ax[1].bar(x + 0.2, svc, 0.4, label="POST /grasp?wait (1 worker)")
    ax[1].set_xlabel("object")
    ax[1].set_ylabel("s")
    ax[1].set_title(f"one grasp: median overhead {100 * r['overhead']['median']:+.1f} %")
    ax[1].legend(fontsize=8)
    t = r["throughput"]
    ax[2].bar(
        ["1 worker", "2 workers"], [t["1_worker"]["grasps_per_min"], t["2_workers"]["grasps_per_min"]], color="#a64"
    )
    ax[2].set_ylabel("grasps / min")
    ax[2].set_title(f"throughput ({t['1_worker']['jobs']} jobs queued at once), x{t['scaling']:.2f}")
    fig.tight_layout()
    fig.savefig(out / "latency.png", dpi=110)
    cm, g = r["contact_maps_s"], r["grasp_s"]
    lines = [
        "# Service latency, throughput and overhead",
        "",
        f"{len(r['objects'])} held-out test objects, {r['points']} points, {r['directions']} directions x "
        f"{r['iterations']} iterations, {r['cpu']} cores. Written by `python bench/service_latency.py`.",
        "",
        "| measure | p50 | p95 |",
        "|---|---|---|",
        f"| /contact_maps (ms, n={cm['n']}) | {cm['p50'] * 1e3:.1f} | {cm['p95'] * 1e3:.1f} |",
        f"| /grasp?wait, one job at a time (s, n={g['n']}) | {g['p50']:.2f} | {g['p95']:.2f} |",
        "",
        f"- Direct `run_grasp_job` (the worker's work, 1 thread): median {d['median']:.2f} s per grasp; "
        f"before/after drift median {100 * d['drift_median']:.1f} %.",
        f"- Service overhead over direct: median **{100 * r['overhead']['median']:+.1f} %** "
        f"({r['overhead']['median_s']:+.3f} s), to compare with the drift above. Measured inside one "
        f"service call, the time outside the worker's job (HTTP, validation, store, pipes) is median "
        f"{r['overhead']['outside_worker_median_s']:.3f} s, "
        f"{100 * r['overhead']['outside_worker_median_s'] / g['p50']:.2f} % of the p50 latency.",
        f"- Throughput, all jobs queued at once: 1 worker {t['1_worker']['grasps_per_min']:.2f} grasps/min, "
        f"2 workers {t['2_workers']['grasps_per_min']:.2f} grasps/min (x{t['scaling']:.2f}).",
        "",
        "![latency](latency.png)",
    ]
    (out / "report.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
