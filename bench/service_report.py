"""The service report: load at 1x and 4x worker capacity, then a soak with faults.

    python bench/service_report.py [--workers 2] [--load-s 90] [--soak-min 5] [--only load|soak]
                                   [--backend local|celery] [--out bench/results/service_report]

Load: a bounded async client of our own (httpx) keeps C clients busy, each posting
`/grasp?wait` for a short job (3,000 points, 6 directions x 100 iterations) and, on 429, waiting
the Retry-After; C = workers (1x) and 4 x workers (4x), with a small queue bound (2 x workers) so
the bound is exercised. Figures: completed grasps per minute, p50/p95/p99 latency, the 429 rate,
and the resident memory of the API and each worker sampled every second.

Soak: clients submit jobs (and cancel some) for --soak-min minutes while a worker is SIGKILLed
every 40 s and the API is restarted once (SIGTERM) halfway; afterwards every accepted job must
have ended succeeded, failed with a reason, or cancelled: none lost or stuck. Memory is sampled
through the soak too (the API's pid changes at the restart).

`--only` runs one part and keeps the other's figures from an earlier results.json in --out.

`--backend celery` runs the same behind a Redis of its own (AOF on) and `graingrasp worker
--concurrency W` (default out: bench/results/service_report_celery). The soak's SIGKILLs then hit
Celery's worker processes, and Redis itself is restarted once too (2 s down, at three quarters).

Writes results.json, report.md and report.png.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from service_latency import direct_times, serve

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests.harness
from tests.harness import CeleryWorker, RedisServer, ServiceProcess  # noqa: E402

JOB = {"iterations": 100, "directions": 6}


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


async def sample_memory_once(server: ServiceProcess, into: list, t0: float) -> None:
    api = rss_mb(server.proc.pid)
    workers = [rss_mb(p) for p in server.worker_pids()]
    into.append({"t": time.monotonic() - t0, "api_mb": api, "workers_mb": [w for w in workers if w]})


async def sample_memory(server: ServiceProcess, into: list, stop: asyncio.Event, t0: float) -> None:
    while not stop.is_set():
        await sample_memory_once(server, into, t0)
        await asyncio.sleep(1.0)


async def load_level(server: ServiceProcess, clouds, clients: int, seconds: float) -> dict:
    import httpx

    latencies, rejected, done, errors, mem = [], 0, 0, 0, []
    stop = asyncio.Event()
    t0 = time.monotonic()

    async def client(k: int):
        nonlocal rejected, done, errors
        async with httpx.AsyncClient(base_url=server.base, timeout=120) as http:
            i = k
            while time.monotonic() - t0 < seconds:
                body = {"points": clouds[i % len(clouds)], **JOB, "seed": i}
                i += clients
                t = time.monotonic()
                r = await http.post("/grasp", params={"wait": 60}, json=body)
                if r.status_code == 429:
                    rejected += 1
                    await asyncio.sleep(float(r.headers.get("retry-after", "1")) * random.uniform(0.5, 1.0))
                    continue
                if r.status_code == 200 and r.json()["state"] == "succeeded":
                    done += 1
                    latencies.append(time.monotonic() - t)
                else:
                    errors += 1

    sampler = asyncio.create_task(sample_memory(server, mem, stop, t0))
    await asyncio.gather(*(client(k) for k in range(clients)))
    wall = time.monotonic() - t0
    stop.set()
    await sampler
    lat = np.asarray(latencies)
    requests = done + rejected + errors
    return {
        "clients": clients,
        "wall_s": wall,
        "succeeded": done,
        "rejected_429": rejected,
        "other": errors,
        "grasps_per_min": 60 * done / wall,
        "rate_429": rejected / requests if requests else 0.0,
        "latency_s": {q: float(np.percentile(lat, p)) for q, p in (("p50", 50), ("p95", 95), ("p99", 99))}
        if len(lat)
        else {},
        "memory": mem,
    }


async def soak(server: ServiceProcess, clouds, minutes: float, workers: int, broker=None) -> dict:
    import httpx

    accepted: set[str] = set()
    cancelled_asked: set[str] = set()
    kills, restarts, broker_restarts = 0, 0, 0
    t0 = time.monotonic()
    end = t0 + 60 * minutes
    api_up = asyncio.Event()
    api_up.set()
    mem: list = []
    stop_mem = asyncio.Event()
    kill_times: list[float] = []
    restart_times: list[float] = []
    broker_restart_times: list[float] = []

    async def client(k: int):
        i = k
        async with httpx.AsyncClient(timeout=30) as http:
            while time.monotonic() < end:
                await api_up.wait()
                try:
                    r = await http.post(
                        server.base + "/grasp", json={"points": clouds[i % len(clouds)], **JOB, "seed": i}
                    )
                except httpx.HTTPError:
                    await asyncio.sleep(0.5)
                    continue
                i += 10
                if r.status_code == 202:
                    jid = r.json()["id"]
                    accepted.add(jid)
                    if random.random() < 0.1:
                        await asyncio.sleep(random.uniform(0, 2))
                        try:
                            await http.delete(f"{server.base}/jobs/{jid}")
                            cancelled_asked.add(jid)
                        except httpx.HTTPError:
                            pass
                await asyncio.sleep(float(r.headers.get("retry-after", "1")) if r.status_code == 429 else 1.0)

    async def faults():
        nonlocal kills, restarts, broker_restarts
        restarted = False
        while time.monotonic() < end:
            await asyncio.sleep(40)
            if broker is not None and not broker_restarts and time.monotonic() > t0 + 45 * minutes:
                broker_restart_times.append((time.monotonic() - t0) / 60)
                await asyncio.to_thread(broker.restart, 2.0)
                broker_restarts += 1
                continue
            if not restarted and time.monotonic() > t0 + 30 * minutes:
                restart_times.append((time.monotonic() - t0) / 60)
                api_up.clear()
                await asyncio.to_thread(server.stop)
                await asyncio.to_thread(server.start, keep_ports=True)  # clients reconnect to the same port
                restarts += 1
                restarted = True
                api_up.set()
                continue
            pids = server.worker_pids()
            if pids:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(random.choice(pids), signal.SIGKILL)
                    kills += 1
                    kill_times.append((time.monotonic() - t0) / 60)

    async def memory():
        # Its own loop so the restart (which swaps server.proc) never leaves it reading a dead pid for long.
        while not stop_mem.is_set():
            if api_up.is_set():
                await sample_memory_once(server, mem, t0)
            await asyncio.sleep(5.0)

    sampler = asyncio.create_task(memory())
    await asyncio.gather(faults(), *(client(k) for k in range(2 * workers)))
    # Everything accepted must end: wait for the queue to drain, then count.
    states: dict[str, str] = {}
    reasons: dict[str, int] = {}
    async with httpx.AsyncClient(base_url=server.base, timeout=120) as http:
        for jid in accepted:
            r = await http.get(f"/jobs/{jid}", params={"wait": 120})
            states[jid] = r.json()["state"] if r.status_code == 200 else f"http {r.status_code}"
            if states[jid] in ("failed", "cancelled"):
                kind = (r.json().get("error") or {}).get("type", "none given")
                reasons[f"{states[jid]}: {kind}"] = reasons.get(f"{states[jid]}: {kind}", 0) + 1
    stop_mem.set()
    await sampler
    counts: dict[str, int] = {}
    for s in states.values():
        counts[s] = counts.get(s, 0) + 1
    lost = sum(n for s, n in counts.items() if s not in ("succeeded", "failed", "cancelled"))
    return {
        "minutes": minutes,
        "accepted": len(accepted),
        "cancel_requested": len(cancelled_asked),
        "worker_kills": kills,
        "api_restarts": restarts,
        "broker_restarts": broker_restarts,
        "by_state": counts,
        "reasons": reasons,
        "lost_or_stuck": lost,
        "memory": mem,
        "kill_times_min": kill_times,
        "restart_times_min": restart_times,
        "broker_restart_times_min": broker_restart_times,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--load-s", type=float, default=90)
    ap.add_argument("--soak-min", type=float, default=5)
    ap.add_argument("--out", default=None, help="default bench/results/service_report[_celery]")
    ap.add_argument("--backend", choices=("local", "celery"), default="local")
    ap.add_argument("--only", choices=("load", "soak"), help="run one part; the other's figures are kept from --out")
    args = ap.parse_args()
    from model.data.engine import posed_object
    from model.objects.split import object_ids

    out = Path(args.out or ("bench/results/service_report" + ("_celery" if args.backend == "celery" else "")))
    out.mkdir(parents=True, exist_ok=True)
    clouds = [posed_object(o, 2000 + i, 3000)[1].tolist() for i, o in enumerate(object_ids("test")[:6])]
    res: dict = {
        "workers": args.workers,
        "job": JOB,
        "queue_depth": 2 * args.workers,
        "cpu": os.cpu_count(),
        "backend": args.backend,
    }
    if args.only:
        earlier = json.loads((out / "results.json").read_text())
        if earlier["workers"] != args.workers:
            ap.error(f"--only {args.only}: the results in {out} are for {earlier['workers']} workers")
        res = earlier | res
    with tempfile.TemporaryDirectory() as tmp:
        broker = worker = None
        if args.backend == "celery":
            broker = RedisServer(Path(tmp) / "redis").start()
            worker = CeleryWorker(Path(tmp) / "worker", broker.url, args.workers).start()
            env = {"GRAINGRASP_BROKER_URL": broker.url}
            server = serve(Path(tmp) / "api", 1, env=env, queue_depth=2 * args.workers)
        else:
            server = serve(Path(tmp) / "api", args.workers, queue_depth=2 * args.workers)
        try:
            if args.only != "soak":
                # The host's own pace, so the load figures can be read against what 2 workers could do.
                print("direct jobs (1 process, 1 thread)...", flush=True)
                res["direct_job_s"] = direct_times([np.asarray(c) for c in clouds], JOB["iterations"], 0)
                for x in (1, 4):
                    print(f"load {x}x ({x * args.workers} clients, {args.load_s:g} s)...", flush=True)
                    res[f"load_{x}x"] = asyncio.run(load_level(server, clouds, x * args.workers, args.load_s))
            if args.only != "load":
                print(f"soak {args.soak_min:g} min with faults...", flush=True)
                res["soak"] = asyncio.run(soak(server, clouds, args.soak_min, args.workers, broker))
        finally:
            server.stop()
            if worker is not None:
                worker.stop()
                broker.stop()
    (out / "results.json").write_text(json.dumps(res, indent=1))
    _report(res, out)
    print((out / "report.md").read_text())
    return 0


def _report(r: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(17, 4))
    for x, colour in ((1, "#47a"), (4, "#a64")):
        mem = r[f"load_{x}x"]["memory"]
        t = [m["t"] for m in mem]
        ax[0].plot(t, [m["api_mb"] for m in mem], color=colour, label=f"API, {x}x")
        ax[0].plot(t, [sum(m["workers_mb"]) for m in mem], color=colour, ls="--", label=f"workers (sum), {x}x")
    ax[0].set_xlabel("s")
    ax[0].set_ylabel("resident MB")
    ax[0].set_title("memory under load")
    ax[0].legend(fontsize=8)
    levels = [r["load_1x"], r["load_4x"]]
    names = ["1x", "4x"]
    for q, off in (("p50", -0.25), ("p95", 0), ("p99", 0.25)):
        ax[1].bar(np.arange(2) + off, [lv["latency_s"].get(q, 0) for lv in levels], 0.25, label=q)
    ax[1].set_xticks(range(2), names)
    ax[1].set_ylabel("s")
    ax[1].set_title("/grasp?wait latency of completed jobs")
    ax[1].legend()
    s = r["soak"]
    if s.get("memory"):
        t = [m["t"] / 60 for m in s["memory"]]
        ax[2].plot(t, [m["api_mb"] for m in s["memory"]], color="#47a", label="API")
        ax[2].plot(t, [sum(m["workers_mb"]) for m in s["memory"]], color="#a64", label="workers (sum)")
        for k in s.get("kill_times_min", []):
            ax[2].axvline(k, color="#bbb", lw=0.6)
        for k in s.get("restart_times_min", []):
            ax[2].axvline(k, color="k", lw=1.2, ls=":")
        for k in s.get("broker_restart_times_min", []):
            ax[2].axvline(k, color="#a22", lw=1.2, ls="-.")
        redis = ", dash-dot: Redis restart" if s.get("broker_restart_times_min") else ""
        ax[2].set_xlabel(f"min (grey: worker SIGKILL, dotted: API restart{redis})")
        ax[2].set_ylabel("resident MB")
        ax[2].set_title(f"memory through the {s['minutes']:g}-min soak")
        ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "report.png", dpi=110)

    def mem_range(lv, key):
        vals = [m[key] if key == "api_mb" else sum(m["workers_mb"]) for m in lv["memory"] if m[key]]
        return f"{min(vals):.0f}-{max(vals):.0f}" if vals else "-"

    lines = [
        "# Service report: load and soak" + (" (Celery backend)" if r.get("backend") == "celery" else ""),
        "",
        ("Celery: a Redis of its own (AOF on) and `graingrasp worker`; " if r.get("backend") == "celery" else "")
        + f"{r['workers']} workers x 1 thread, {r['cpu']} cores, queue bound {r['queue_depth']}; jobs of 3,000 points, "
        f"{r['job']['directions']} directions x {r['job']['iterations']} iterations. "
        "Written by `python bench/service_report.py`.",
        "",
        "| load | clients | grasps/min | p50 s | p95 s | p99 s | 429 rate | API MB | workers MB (sum) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, lv in zip(names, levels, strict=True):
        lat = lv["latency_s"]
        lines.append(
            f"| {name} | {lv['clients']} | {lv['grasps_per_min']:.1f} | {lat.get('p50', 0):.2f} | "
            f"{lat.get('p95', 0):.2f} | {lat.get('p99', 0):.2f} | {100 * lv['rate_429']:.0f} % | "
            f"{mem_range(lv, 'api_mb')} | {mem_range(lv, 'workers_mb')} |"
        )
    if r.get("direct_job_s"):
        direct = float(np.median(r["direct_job_s"]))
        ideal = r["workers"] * 60 / direct
        lines += [
            "",
            f"The same job run directly (one process, 1 thread, the same {len(r['direct_job_s'])} clouds): "
            f"median {direct:.2f} s, so {r['workers']} workers could do at most {ideal:.1f} grasps/min on this "
            f"host; at 1x the service did {levels[0]['grasps_per_min'] / ideal:.0%} of that, at 4x "
            f"{levels[1]['grasps_per_min'] / ideal:.0%}.",
        ]
    lines += [
        "",
        f"Soak: {s['minutes']:g} min, {s['worker_kills']} worker SIGKILLs, {s['api_restarts']} API restart(s)"
        + (f", {s['broker_restarts']} Redis restart(s)" if s.get("broker_restarts") else "")
        + ": "
        f"**{s['accepted']} accepted**, by final state {s['by_state']}, **lost or stuck: {s['lost_or_stuck']}** "
        f"({s['cancel_requested']} cancellations asked; failed and cancelled by reason: {s.get('reasons', {})}).",
        "",
        "![report](report.png)",
    ]
    if s.get("memory"):
        lines[-2:-2] = [_soak_memory_line(s), ""]
    if s.get("broker_restart_times_min"):
        lines[-2:-2] = [
            "The workers' memory drops to 0 at the Redis restart because the sampler finds Celery's "
            "worker processes through their heartbeats in Redis, not because they died.",
            "",
        ]
    (out / "report.md").write_text("\n".join(lines) + "\n")


def _soak_memory_line(s: dict) -> str:
    """Median resident memory over the soak's first and last tenth: flat memory shows as equal figures."""
    mem = [m for m in s["memory"] if m["api_mb"]]
    k = max(1, len(mem) // 10)

    def med(part, key):
        return float(np.median([m[key] if key == "api_mb" else sum(m["workers_mb"]) for m in part]))

    return (
        f"Memory through the soak ({len(mem)} samples, every 5 s): API {med(mem[:k], 'api_mb'):.0f} MB in the "
        f"first tenth, {med(mem[-k:], 'api_mb'):.0f} MB in the last (max {max(m['api_mb'] for m in mem):.0f}); "
        f"workers (sum) {med(mem[:k], 'workers_mb'):.0f} MB, then {med(mem[-k:], 'workers_mb'):.0f} MB "
        f"(max {max(sum(m['workers_mb']) for m in mem):.0f})."
    )


if __name__ == "__main__":
    sys.exit(main())
