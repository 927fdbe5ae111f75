"""The DCoG benchmark: grasps on the held-out objects, judged by the paper's protocol.

One command (``graingrasp bench grasp``) runs every variant on the first ``limit`` objects of the
test split and writes ``results.json`` (every grasp), ``report.md`` (the paper's Table 1 columns
and the Table 2 ablation), ``summary.png`` and pictures of a few grasps. Variants switch energy
terms off, as the paper's ablation does, and the joint-limit term that we add.

Per object: the mesh is loaded in metres, 3,000 surface points are sampled (seeded), a contact
map comes from the geometric proposer (seeded) unless a map source is given, DCoG runs, and the
chosen hand is evaluated against the mesh with gravity along +y of the object's frame.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..dcog.config import DCoGConfig, EnergyWeights
from .config import EvaluationConfig
from .grasp import GraspMetrics
from .summary import summarize

#: name -> EnergyWeights changes. "complete" is the paper's full energy (E_net is 0 until a
#: classifier is loaded, which the report says).
VARIANTS: dict[str, dict[str, float]] = {
    "complete": {},
    "w/o E_dct": {"dct": 0.0},
    "w/o E_dcf": {"dcf": 0.0},
    "w/o E_dc": {"dc": 0.0},
    "w/o E_net": {"net": 0.0},
    "w/o joint limits": {"limit": 0.0},
}


@dataclass(frozen=True)
class BenchmarkConfig:
    """limit: how many test-split objects; variants: names from VARIANTS; points: samples per
    object; seed: sampling, proposer and DCoG seed; workers: processes (each with
    ``threads`` torch threads); pictures: how many grasps of the complete variant to draw."""

    limit: int = 20
    variants: tuple[str, ...] = tuple(VARIANTS)
    dcog: DCoGConfig = field(default_factory=DCoGConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    points: int = 3000
    seed: int = 0
    workers: int = 1
    threads: int = 2
    pictures: int = 6
    hand_model: str = "builtin"


@dataclass
class GraspRecord:
    object_id: str
    variant: str
    metrics: dict
    optimize_s: float
    total_s: float
    chosen_direction: int
    tip_distance_mm: dict[str, float]
    energies: dict[str, float]
    #: (V, 3) metres, the chosen hand; kept for pictures, not written to JSON.
    hand_vertices: np.ndarray | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        d = asdict(self)
        d.pop("hand_vertices")
        return d


def benchmark_objects(ids: Sequence[str], limit: int) -> list[str]:
    """A deterministic, varied subset of the test split: every named object and primitive first
    (fewer, more varied shapes), then random blobs evenly spaced through the rest."""
    named = [i for i in ids if not i.startswith("pb/random_")]
    blobs = [i for i in ids if i.startswith("pb/random_")]
    if limit <= len(named):
        step = len(named) / limit
        return [named[int(k * step)] for k in range(limit)]
    rest = limit - len(named)
    step = len(blobs) / rest if rest else 1
    return named + [blobs[int(k * step)] for k in range(min(rest, len(blobs)))]


def variant_config(base: DCoGConfig, name: str) -> DCoGConfig:
    w = asdict(base.weights)
    w.update(VARIANTS[name])
    return replace(base, weights=EnergyWeights(**w))


_STATE: dict = {}


def _init_worker(hand_model: str, threads: int) -> None:
    import torch

    from ..hand.asset import load_hand_asset
    from ..hand.layer import HandLayer
    from ..hand.regions import hand_regions

    torch.set_num_threads(threads)
    asset = load_hand_asset(hand_model)
    _STATE.update(asset=asset, layer=HandLayer(asset), regions=hand_regions(asset))


def _run_object(args: tuple[str, BenchmarkConfig]) -> list[GraspRecord]:
    from ..contact.proposer import propose_contacts
    from ..dcog.grasp import generate_grasp
    from ..io.cloud import sample_mesh
    from ..objects import load_object
    from .grasp import evaluate_grasp

    object_id, cfg = args
    mesh = load_object(object_id)
    pts = sample_mesh(mesh, cfg.points, cfg.seed)
    labels = propose_contacts(pts - pts.mean(0), seed=cfg.seed)
    out = []
    for name in cfg.variants:
        t0 = time.perf_counter()
        res = generate_grasp(_STATE["layer"], _STATE["regions"], pts, labels, config=variant_config(cfg.dcog, name))
        total = time.perf_counter() - t0
        m = evaluate_grasp(res.best.vertices, _STATE["asset"].faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
        out.append(
            GraspRecord(
                object_id=object_id,
                variant=name,
                metrics=_metrics_dict(m),
                optimize_s=res.timings["optimize_s"],
                total_s=total,
                chosen_direction=res.best.direction,
                tip_distance_mm=res.best.tip_distance_mm,
                energies=res.best.energies,
                hand_vertices=res.best.vertices.astype(np.float32),
            )  # fmt: skip
        )
    return out


def _metrics_dict(m: GraspMetrics) -> dict:
    d = m.as_dict()
    d["object_cleaning"] = (
        asdict(m.object_cleaning) if not isinstance(d["object_cleaning"], dict) else d["object_cleaning"]
    )
    return d


def run_benchmark(
    object_ids: Sequence[str], cfg: BenchmarkConfig, progress: Callable[[int, int], None] | None = None
) -> list[GraspRecord]:
    """Run every variant on every object; records in object order."""
    jobs = [(oid, cfg) for oid in object_ids]
    records: list[GraspRecord] = []
    if cfg.workers <= 1:
        _init_worker(cfg.hand_model, cfg.threads)
        for k, job in enumerate(jobs, start=1):
            records.extend(_run_object(job))
            if progress:
                progress(k, len(jobs))
        return records
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(cfg.workers, initializer=_init_worker, initargs=(cfg.hand_model, cfg.threads)) as pool:
        for k, recs in enumerate(pool.imap(_run_object, jobs), start=1):
            records.extend(recs)
            if progress:
                progress(k, len(jobs))
    return records


def _metrics_objects(records: Sequence[GraspRecord]) -> list[GraspMetrics]:
    from .meshes import CleaningReport

    out = []
    for r in records:
        d = dict(r.metrics)
        d["object_cleaning"] = CleaningReport(**d["object_cleaning"])
        out.append(GraspMetrics(**d))
    return out


def summarize_records(records: Sequence[GraspRecord]) -> dict[str, dict]:
    """Per variant: success rate, means over successful and over all grasps, seconds per object."""
    table = {}
    for name in dict.fromkeys(r.variant for r in records):
        rs = [r for r in records if r.variant == name]
        s = summarize(_metrics_objects(rs))
        table[name] = {
            "grasps": s.count,
            "success_rate": s.success_rate,
            "successful": None if s.successful is None else asdict(s.successful),
            "all": asdict(s.all),
            "median_optimize_s": float(np.median([r.optimize_s for r in rs])),
            "median_total_s": float(np.median([r.total_s for r in rs])),
        }
    return table


def _fmt(x: float | None, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def report_markdown(table: dict[str, dict], cfg: BenchmarkConfig, n_objects: int, classifier: bool) -> str:
    d = cfg.dcog
    lines = [
        "# DCoG benchmark",
        "",
        f"{n_objects} held-out objects, {cfg.points} points each, contact maps from the geometric proposer; "
        f"{d.directions} directions x {d.iterations} iterations; hand model `{cfg.hand_model}`; "
        f"{cfg.workers} worker(s) x {cfg.threads} torch thread(s).",
        f"Protocol: surface voxels at {cfg.evaluation.voxel_pitch_m * 100:.1f} cm, pybullet drop "
        f"({cfg.evaluation.simulation.steps} steps of 1/240 s, gravity +y), V-HACD resolution "
        f"{cfg.evaluation.vhacd.resolution}; success = volume < {cfg.evaluation.success_volume_cm3} cm³ and "
        f"displacement < {cfg.evaluation.success_displacement_cm} cm.",
        ""
        if classifier
        else "E_net has weight 0 in every row: no grasp classifier is loaded yet, so 'w/o E_net' equals 'complete'.",
        "",
        "Means over successful grasps (the paper's convention) | and over all grasps:",
        "",
        "| variant | success % | volume cm³ | depth cm | displacement cm | volume (all) | depth (all) "
        "| displacement (all) | median s/object |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in table.items():
        ok, al = row["successful"] or {}, row["all"]
        lines.append(
            f"| {name} | {row['success_rate'] * 100:.1f} | {_fmt(ok.get('volume_cm3'))} | {_fmt(ok.get('depth_cm'))} "
            f"| {_fmt(ok.get('displacement_cm'))} | {_fmt(al['volume_cm3'])} | {_fmt(al['depth_cm'])} "
            f"| {_fmt(al['displacement_cm'])} | {row['median_total_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def plot_summary(records: Sequence[GraspRecord], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r.variant for r in records))
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    rates = [np.mean([r.metrics["success"] for r in records if r.variant == n]) * 100 for n in names]
    axes[0].barh(names, rates, color="tab:blue")
    axes[0].set_xlabel("success rate (%)")
    axes[0].invert_yaxis()
    for ax, key, unit in (
        (axes[1], "volume_cm3", "penetration volume (cm³)"),
        (axes[2], "displacement_cm", "displacement (cm)"),
    ):
        data = [[r.metrics[key] for r in records if r.variant == n] for n in names]
        ax.boxplot(data, orientation="horizontal", tick_labels=names)
        ax.set_xlabel(unit)
        ax.invert_yaxis()
    axes[1].axvline(5.0, color="r", ls="--", lw=1)
    axes[2].axvline(2.0, color="r", ls="--", lw=1)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def render_grasps(records: Sequence[GraspRecord], cfg: BenchmarkConfig, out_dir: Path) -> list[Path]:
    from ..hand.asset import load_hand_asset
    from ..hand.render import SKIN, render_mesh
    from ..objects import load_object

    faces = load_hand_asset(cfg.hand_model).faces
    written = []
    for r in [r for r in records if r.variant == "complete"][: cfg.pictures]:
        if r.hand_vertices is None:
            continue
        hv = r.hand_vertices.astype(np.float64)
        mesh = load_object(r.object_id)
        V = np.concatenate([hv, mesh.vertices])
        F = np.concatenate([faces, mesh.faces + len(hv)])
        col = np.concatenate([np.tile(SKIN, (len(hv), 1)), np.tile([0.45, 0.6, 0.9], (len(mesh.vertices), 1))])
        m = r.metrics
        title = (
            f"{r.object_id}: {'success' if m['success'] else 'failure'}, volume {m['volume_cm3']:.2f} cm³, "
            f"depth {m['depth_cm']:.2f} cm, displacement {m['displacement_cm']:.2f} cm"
        )
        name = "grasp_" + r.object_id.replace("/", "_") + ".png"
        written.append(
            render_mesh(out_dir / name, V, F, col, views=((25, -60, "view 1"), (25, 120, "view 2")), title=title)
        )
    return written


def write_outputs(
    records: Sequence[GraspRecord], cfg: BenchmarkConfig, out_dir: Path, n_objects: int, elapsed_s: float
) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = summarize_records(records)
    payload = {
        "config": {
            "limit": cfg.limit,
            "variants": list(cfg.variants),
            "points": cfg.points,
            "seed": cfg.seed,
            "workers": cfg.workers,
            "threads": cfg.threads,
            "hand_model": cfg.hand_model,
            "dcog": asdict(cfg.dcog),
            "evaluation": json.loads(json.dumps(asdict(cfg.evaluation), default=str)),
        },  # fmt: skip
        "objects": n_objects,
        "elapsed_s": elapsed_s,
        "table": table,
        "records": [r.to_json() for r in records],
    }
    (out_dir / "results.json").write_text(json.dumps(payload, indent=1, default=float))
    (out_dir / "report.md").write_text(report_markdown(table, cfg, n_objects, classifier=False))
    plot_summary(records, out_dir / "summary.png")
    render_grasps(records, cfg, out_dir)
    return table
