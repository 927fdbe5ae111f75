"""DCoG speed on this machine: seconds per object for the default job, where an iteration's time
goes, and how a job fares beside another busy process.

    python bench/dcog_speed.py [--repeats 3] [--threads 1,2] [--out bench/results/dcog_speed.json]
    python bench/dcog_speed.py --compare ../old-checkout      # before/after in one run (ABAB)

The default job is what ``graingrasp grasp`` runs: a CVAE map (shipped weights, seed 0), E_net
from the shipped classifier, 6 directions x 300 iterations x 3,000 points. The clouds are the
first five cases of the committed benchmark list (model/benchmark_cases.json) whose objects are
8-20 cm across (ObMan's range), each scaled and posed by its seed; none is chosen by any result.
The figure is the median of ``optimize_s`` over clouds and repeats (one warm-up job first).

``--compare DIR`` also runs this script's measurement inside another checkout (its ``model``
package, its shipped weights) in a child process, alternating A B A B, so that both figures come
from the same machine at the same time; the ratio is the per-pair median.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()


def speed_cases(n: int = 5, lo: float = 0.08, hi: float = 0.20) -> list[tuple[str, int]]:
    """The first n cases of the committed list whose objects are lo..hi metres across."""
    from model.benchmark_cases import CASES_PATH

    data = json.loads(CASES_PATH.read_text())
    return [(c["object_id"], int(c["seed"])) for c in data["cases"] if lo <= c["extent_m"] <= hi][:n]


def clouds(cases: list[tuple[str, int]], points: int = 3000) -> list[np.ndarray]:
    from model.data.engine import posed_object

    return [posed_object(oid, seed, points)[1] for oid, seed in cases]


def pipeline():
    from model.hand.asset import load_hand_asset
    from model.pipeline import GraspPipeline

    asset = load_hand_asset("builtin")
    if hasattr(GraspPipeline, "from_weights"):
        return GraspPipeline.from_weights(asset)
    # A --compare checkout from before the one constructor.
    from model.classifier.train import load_weights as load_classifier
    from model.cvae.train import load_weights as load_cvae
    from model.weights import shipped_weights

    return GraspPipeline(asset, load_cvae(shipped_weights("cvae")), load_classifier(shipped_weights("classifier")))


def job_seconds(pipe, pts: np.ndarray) -> float:
    """optimize_s of the default job. A checkout from before five-finger decoding gets its
    service's map redraws, so that every cloud has a usable map there too."""
    import inspect

    older = "redraws" in inspect.signature(pipe.grasp).parameters
    return float((pipe.grasp(pts, redraws=7) if older else pipe.grasp(pts)).timings["optimize_s"])


def measure(threads: int, repeats: int, cases: list[tuple[str, int]]) -> dict:
    import torch

    torch.set_num_threads(threads)
    pipe = pipeline()
    cs = clouds(cases)
    job_seconds(pipe, cs[0])  # warm-up
    secs = [[job_seconds(pipe, c) for c in cs] for _ in range(repeats)]
    flat = [s for row in secs for s in row]
    return {"threads": threads, "seconds": secs, "median_s": float(np.median(flat))}


def stage_costs(threads: int = 1) -> dict[str, float]:
    """Milliseconds per call of each stage of one iteration, the hands placed on the first cloud."""
    import torch

    from model.contact.proposer import propose_contacts
    from model.dcog.config import DCoGConfig
    from model.dcog.energies import total_energy
    from model.dcog.inputs import validate_cloud
    from model.dcog.objective import drop_samples, posed
    from model.dcog.optimizer import DCoGStep
    from model.dcog.problem import build_problem
    from model.dcog.proximity import PenetrationCandidates, nearest_object_points

    torch.set_num_threads(threads)
    pipe = pipeline()
    pts, _ = validate_cloud(clouds(speed_cases(1))[0], "m")
    lab = propose_contacts(pts, seed=0)
    cfg = DCoGConfig()
    net = pipe.classifier.energy(len(pts))
    pb = build_problem(pipe.layer, pipe.regions, pts, lab, cfg, np.asarray(net.hand_ids))
    B = pb.directions
    x = torch.cat([pb.pose0.repeat(B, 1), pb.pose0.new_zeros(B, 6)], 1)
    # Move every hand most of the way onto the object, where the searches cost the most.
    x[:, 48:] = (pb.R0.transpose(1, 2) @ (-0.8 * pb.T0)[..., None])[..., 0]
    x.requires_grad_(True)
    gen = torch.Generator().manual_seed(0)
    view = pb.loop
    step = DCoGStep(pb, view, cfg, net)

    def ms(f, n: int = 30) -> float:
        f()
        ts = []
        for _ in range(n):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
        return float(np.median(ts) * 1e3)

    u = drop_samples(gen, B, view.tip_idx.shape[1], view.finger_idx.shape[0], x)
    v = posed(x, pb.R0, pb.T0, pb.pivot, view.skin)[0].detach()

    def full_step(search: bool, with_net: bool):
        def f():
            e, *_ = step(x, cfg.drop_p, u, search, with_net)
            total_energy(e, cfg.weights, 150, 300).sum().backward()

        return f

    hp = v[:, view.net_idx].clone().requires_grad_(True)
    return {
        "posed hands (skinning, forward)": ms(lambda: posed(x, pb.R0, pb.T0, pb.pivot, view.skin)),
        "E_dcf nearest (object KD-tree)": ms(lambda: nearest_object_points(pb.obj, v[:, view.finger_idx])),
        "E_pen search (per-hand KD-trees)": ms(lambda: PenetrationCandidates.search(pb.obj, v), 10),
        "E_net forward + backward (classifier)": ms(lambda: torch.autograd.grad(net(hp, pb.obj.points).sum(), hp)),
        "iteration, walk + linearised E_net": ms(full_step(False, False)),
        "iteration with E_pen search": ms(full_step(True, False), 10),
        "iteration with E_net evaluated": ms(full_step(False, True), 10),
    }


def spin(seconds: float) -> None:
    """A busy process: pure Python arithmetic on one core."""
    t = time.perf_counter()
    k = 0
    while time.perf_counter() - t < seconds:
        k += 1


def busy_slowdown(cases: list[tuple[str, int]]) -> dict:
    """Median optimize_s idle, then with one other busy process: with the threads the CLI picks
    (the free cores) and with every core."""
    import multiprocessing as mp

    import torch

    from model.compute import free_threads, usable_cores

    pipe = pipeline()
    cs = clouds(cases)[:2]
    torch.set_num_threads(1)
    job_seconds(pipe, cs[0])
    idle = float(np.median([job_seconds(pipe, c) for c in cs]))
    out = {"idle_1_thread_s": idle}
    ctx = mp.get_context("spawn")
    hog = ctx.Process(target=spin, args=(3600.0,), daemon=True)
    hog.start()
    try:
        time.sleep(65)  # let the 1-minute load average see it, as a new CLI process would
        chosen = free_threads()
        for name, threads in (("chosen", chosen), ("all_cores", usable_cores())):
            torch.set_num_threads(threads)
            out[f"busy_{name}_threads"] = threads
            out[f"busy_{name}_s"] = float(np.median([job_seconds(pipe, c) for c in cs]))
    finally:
        hog.kill()
    out["slowdown_chosen"] = out["busy_chosen_s"] / idle
    out["slowdown_all_cores"] = out["busy_all_cores_s"] / idle
    return out


def child_measure(tree: Path, threads: int, repeats: int, cases: list[tuple[str, int]]) -> dict:
    """This measurement inside another checkout, in a child process."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS=str(threads))
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import runpy; "
        "m = runpy.run_path(sys.argv[2]); "
        "print(json.dumps(m['measure'](int(sys.argv[3]), int(sys.argv[4]), json.loads(sys.argv[5]))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tree), str(HERE), str(threads), str(repeats), json.dumps(cases)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--compare", default=None, help="another checkout to time in the same run (ABAB)")
    ap.add_argument("--pairs", type=int, default=2, help="A/B pairs per thread count with --compare")
    ap.add_argument("--no-busy", action="store_true", help="skip the busy-machine measurement (about 3 min)")
    ap.add_argument("--out", default="bench/results/dcog_speed.json")
    args = ap.parse_args()
    cases = speed_cases()
    report: dict = {"cases": cases, "job": "CVAE map + E_net, 6 x 300 x 3000 (the default)", "runs": {}}
    for t in (int(x) for x in args.threads.split(",")):
        if args.compare:
            pairs = []
            for _ in range(args.pairs):
                a = child_measure(HERE.parents[1], t, args.repeats, cases)
                b = child_measure(Path(args.compare).resolve(), t, args.repeats, cases)
                pairs.append((a["median_s"], b["median_s"]))
                print(f"{t} thread(s): this tree {a['median_s']:.2f} s, other {b['median_s']:.2f} s", flush=True)
            report["runs"][str(t)] = {
                "this_tree_median_s": float(np.median([p[0] for p in pairs])),
                "other_tree_median_s": float(np.median([p[1] for p in pairs])),
                "speedup_pair_median": float(np.median([p[1] / p[0] for p in pairs])),
                "pairs": pairs,
            }
        else:
            r = child_measure(HERE.parents[1], t, args.repeats, cases)
            report["runs"][str(t)] = r
            print(f"{t} thread(s): median optimize_s {r['median_s']:.2f} s", flush=True)
    report["stages_ms"] = stage_costs(1)
    for k, v in report["stages_ms"].items():
        print(f"  {k:42s} {v:8.2f} ms")
    if not args.no_busy:
        report["busy"] = busy_slowdown(cases)
        print("busy machine:", json.dumps(report["busy"]))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
