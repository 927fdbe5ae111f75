"""How DCoG's cost grows: seconds per object and peak memory against points, directions and
iterations, with a power-law fit against points.

    python bench/dcog_scaling.py [--threads 1] [--out docs/dcog_scaling]

Each setting runs in a fresh child process (one warm-up job of 5 iterations first), so its peak
RSS is its own: the default job is the baseline (3,000 points, 6 directions, 300 iterations, the
geometric proposer's map, no E_net) and one factor changes at a time. The cloud is a box 6 x 4.5 x
11 cm sampled at each size. Writes ``<out>.json``, ``<out>.md`` (the table) and ``<out>.png``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

POINTS = (1000, 3000, 10000, 30000, 50000)
DIRECTIONS = (1, 6, 16, 32)
ITERATIONS = (100, 300, 600)
BASE = {"points": 3000, "directions": 6, "iterations": 300}

_CHILD = r"""
import json, resource, sys, time
import numpy as np, torch, trimesh
a = json.loads(sys.argv[1])
torch.set_num_threads(a["threads"])
from model.contact.proposer import propose_contacts
from model.dcog.config import DCoGConfig
from model.dcog.inputs import validate_cloud
from model.dcog.optimizer import run_dcog
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions
asset = load_hand_asset("builtin")
layer, regions = HandLayer(asset), hand_regions(asset)
mesh = trimesh.creation.box((0.06, 0.045, 0.11))
pts, _ = trimesh.sample.sample_surface(mesh, a["points"], seed=0)
pts, _ = validate_cloud(np.asarray(pts), "m")
lab = propose_contacts(pts, seed=0)
cfg = DCoGConfig(iterations=a["iterations"], directions=a["directions"])
run_dcog(layer, regions, pts, lab, cfg.with_(iterations=5))
t = time.perf_counter()
run = run_dcog(layer, regions, pts, lab, cfg)
wall = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({"optimize_s": run.optimize_s, "wall_s": wall, "peak_rss_mb": rss}))
"""


def run(setting: dict, threads: int) -> dict:
    arg = json.dumps({**setting, "threads": threads})
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], capture_output=True, text=True, check=True)
    return {**setting, **json.loads(out.stdout.strip().splitlines()[-1])}


def power_fit(x: list[float], y: list[float]) -> tuple[float, float]:
    """y ≈ c x^k by least squares in log-log: (k, c)."""
    k, logc = np.polyfit(np.log(x), np.log(y), 1)
    return float(k), float(np.exp(logc))


def main() -> None:
    from tqdm import tqdm

    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="docs/dcog_scaling")
    args = ap.parse_args()
    settings = (
        [{**BASE, "points": p} for p in POINTS]
        + [{**BASE, "directions": d} for d in DIRECTIONS if d != BASE["directions"]]
        + [{**BASE, "iterations": i} for i in ITERATIONS if i != BASE["iterations"]]
    )
    rows = [run(s, args.threads) for s in tqdm(settings, desc="settings")]
    by_points = [r for r in rows if r["directions"] == 6 and r["iterations"] == 300]
    k, c = power_fit([r["points"] for r in by_points], [r["optimize_s"] for r in by_points])
    report = {"threads": args.threads, "rows": rows, "points_fit": {"exponent": k, "coefficient": c}}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(report, indent=1))
    lines = [
        f"# DCoG cost against problem size ({args.threads} torch thread(s))",
        "",
        "One factor at a time from the default job (3,000 points, 6 directions, 300 iterations; geometric map, "
        "no E_net); seconds are `optimize_s`, memory the child process's peak RSS.",
        "",
        "| points | directions | iterations | s/object | ms/iteration | peak RSS MB |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['points']} | {r['directions']} | {r['iterations']} | {r['optimize_s']:.2f} "
            f"| {r['optimize_s'] / r['iterations'] * 1e3:.1f} | {r['peak_rss_mb']:.0f} |"
        )
    lines += ["", f"Fit against points (6 x 300): seconds ≈ {c:.3g} · points^{k:.2f}."]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    plot(rows, k, c, out.with_suffix(".png"))
    print("\n".join(lines))


def plot(rows: list[dict], k: float, c: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, key, fixed in (
        (axes[0], "points", ("directions", "iterations")),
        (axes[1], "directions", ("points", "iterations")),
        (axes[2], "iterations", ("points", "directions")),
    ):
        rs = sorted((r for r in rows if all(r[f] == BASE[f] for f in fixed)), key=lambda r: r[key])
        xs = [r[key] for r in rs]
        ax.plot(xs, [r["optimize_s"] for r in rs], "o-", label="s / object")
        if key == "points":
            grid = np.geomspace(min(xs), max(xs), 50)
            ax.plot(grid, c * grid**k, "--", color="gray", label=f"fit ∝ points^{k:.2f}")
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("optimize_s (s)")
        ax2 = ax.twinx()
        ax2.plot(xs, [r["peak_rss_mb"] for r in rs], "s:", color="tab:red", label="peak RSS")
        ax2.set_ylabel("peak RSS (MB)", color="tab:red")
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title(f"against {key}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
