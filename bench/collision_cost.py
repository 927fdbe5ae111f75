"""What the hand-collision part of E_limit costs a DCoG job: on against off, alternated on the
same clouds in one process (A B A B), one torch thread.

    python bench/collision_cost.py [--repeats 2] [--out bench/results/real_objects_v1/collision_cost.json]

The clouds are the first five real objects of the committed case list (model/benchmark_cases.json),
posed by their seeds, with CVAE maps; none is chosen by a result. Both arms project the joints into
their range each step (a clamp of 45 numbers, inside the noise); the figure is the median
``optimize_s`` per arm and the median per-pair ratio.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    import torch

    from model.benchmark import _STATE, BenchmarkCase, BenchmarkConfig, _init_worker, case_object
    from model.benchmark_cases import load_case_list
    from model.dcog.config import DCoGConfig, EnergyWeights

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="bench/results/real_objects_v1/collision_cost.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = BenchmarkConfig(threads=1, variants=())
    _init_worker(cfg)
    pipe = _STATE["pipeline"]
    cases = [c for c in load_case_list() if c[0].startswith("real/")][:5]
    clouds = [case_object(BenchmarkCase(o, s), cfg)[1] for o, s in cases]
    configs = {"on": DCoGConfig(), "off": DCoGConfig(weights=EnergyWeights(collision=0.0))}
    pipe.run(clouds[0], config=configs["on"], source="cvae")  # warm-up
    times: dict[str, list[float]] = {"on": [], "off": []}
    for _ in range(args.repeats):
        for pts in clouds:
            for name in ("on", "off"):
                times[name].append(pipe.run(pts, config=configs[name], source="cvae").timings["optimize_s"])
    med = {k: float(np.median(v)) for k, v in times.items()}
    ratio = float(np.median(np.asarray(times["on"]) / np.asarray(times["off"])))
    out = {"median_optimize_s": med, "ratio_on_over_off": ratio, "runs": times, "cases": [o for o, _ in cases]}
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps({"median_optimize_s": med, "ratio_on_over_off": ratio}))


if __name__ == "__main__":
    main()
