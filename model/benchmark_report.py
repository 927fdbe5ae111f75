"""The benchmark's reports: rates with intervals per group of cases, paired differences from the
reference row, the markdown report, the summary plot, pictures of grasps and the written run.

Everything here reads :class:`~model.benchmark.GraspRecord` s that :func:`model.benchmark.run_benchmark`
made; nothing runs a grasp. Rates count every case (a case without a grasp is a failure), with
95 % Wilson intervals; differences between rows on the same cases use Newcombe's paired interval.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .benchmark import BenchmarkCase, BenchmarkConfig, GraspRecord, case_object
from .completion.shape_prior import shape_prior_words
from .dcog.config import PAPER_NET_WEIGHT
from .evaluation.metrics import GraspMetrics
from .evaluation.summary import paired_difference, summarize, wilson_interval


def _metrics_objects(records: Sequence[GraspRecord]) -> list[GraspMetrics]:
    from .evaluation.meshes import CleaningReport

    out = []
    for r in records:
        d = dict(r.metrics)
        d["object_cleaning"] = CleaningReport(**d["object_cleaning"])
        out.append(GraspMetrics(**d))
    return out


#: Naturalness shares a report gives: (name, what of a record's naturalness counts).
NATURAL_SHARES = {
    "natural_rate": lambda n: bool(n["natural"]),
    "flat_hand_rate": lambda n: bool(n["flat_hand"]),
    "self_penetration_rate": lambda n: n["self_penetration_mm"] > n["config"]["self_penetration_max_mm"],
}


def naturalness_shares(records: Sequence[GraspRecord], n: int) -> dict | None:
    """Shares of n cases (a case without a grasp counts as not natural and not flat) with Wilson
    intervals, and the largest self-penetration in mm; None when no record has naturalness."""
    nat = [r.naturalness for r in records if r.naturalness]
    if not nat:
        return None
    out: dict = {}
    for key, test in NATURAL_SHARES.items():
        k = sum(test(x) for x in nat)
        out[key], out[key + "_ci95"] = k / n, wilson_interval(k, n)
    out["max_self_penetration_mm"] = max(x["self_penetration_mm"] for x in nat)
    return out


def _rate(records: Sequence[GraspRecord], key: str, n: int) -> tuple[float, tuple[float, float]]:
    """The share of n cases whose metric ``key`` is true, and its Wilson interval."""
    k = sum(bool(r.metrics.get(key)) for r in records)
    return k / n, wilson_interval(k, n)


#: The row every other is compared with, case by case, when present: the rule learned maps must beat.
REFERENCE_VARIANT = "geometric maps"


def summarize_records(
    records: Sequence[GraspRecord], n_cases: int | None = None, reference: str = REFERENCE_VARIANT
) -> dict[str, dict]:
    """Per variant: success rates over all ``n_cases`` (a case without a usable map is a failure)
    with Wilson intervals (the protocol's, six-direction strict success when the hold test ran, and
    force closure), mean ε and mean holding directions over all cases (0 without a map), means over
    successful and over all grasps, seconds per case; and, where the ``reference`` row ran, each
    other row's paired difference from it (:func:`paired_against`)."""
    table = {}
    for name in dict.fromkeys(r.variant for r in records):
        rs = [r for r in records if r.variant == name]
        s = summarize(_metrics_objects(rs))
        n = max(n_cases or 0, len(rs))
        success, strict, closure = (_rate(rs, key, n) for key in ("success", "strict_success", "force_closure"))
        held = [r.metrics.get("hold_directions") for r in rs]
        table[name] = {
            "cases": n,
            "grasps": s.count,
            "no_map": n - s.count,
            "success_rate": success[0],
            "success_ci95": success[1],
            "hold_test": all(h is not None for h in held),
            "strict_success_rate": strict[0],
            "strict_success_ci95": strict[1],
            "mean_hold_directions": float(sum(h or 0 for h in held) / n),
            "force_closure_rate": closure[0],
            "force_closure_ci95": closure[1],
            "mean_epsilon": float(sum(r.metrics.get("epsilon", 0.0) for r in rs) / n),
            # Maps that give every finger points, over every case (None for records without map_fingers).
            "five_finger_rate": float(sum(all(r.map_fingers) for r in rs) / n)
            if all(r.map_fingers for r in rs)
            else None,
            "map_source": rs[0].map_source,
            "used_net": bool(rs[0].used_net),
            "successful": None if s.successful is None else asdict(s.successful),
            "all": asdict(s.all),
            "naturalness": naturalness_shares(rs, n),
            "median_optimize_s": float(np.median([r.optimize_s for r in rs])),
            "median_total_s": float(np.median([r.total_s for r in rs])),
        }
    if reference in table:
        for name in table:
            if name != reference:
                table[name]["vs_reference"] = paired_against(records, name, reference)
    return table


def paired_against(records: Sequence[GraspRecord], name: str, reference: str) -> dict:
    """Variant ``name`` minus ``reference`` on the cases both ran (a case without a grasp fails):
    {"reference", "cases", and per rate key [difference, low, high] with Newcombe's paired interval}."""
    by_case = {(r.variant, r.case): r for r in records}
    cases = [c for (v, c) in by_case if v == name and (reference, c) in by_case]
    out: dict = {"reference": reference, "cases": len(cases)}
    for key in ("success", "strict_success", "force_closure"):
        a = [bool(by_case[(name, c)].metrics.get(key)) for c in cases]
        b = [bool(by_case[(reference, c)].metrics.get(key)) for c in cases]
        d, (lo, hi) = paired_difference(a, b)
        out[key] = [d, lo, hi]
    if cases and all(by_case[(v, c)].naturalness for v in (name, reference) for c in cases):
        a = [bool(by_case[(name, c)].naturalness["natural"]) for c in cases]
        b = [bool(by_case[(reference, c)].naturalness["natural"]) for c in cases]
        d, (lo, hi) = paired_difference(a, b)
        out["natural"] = [d, lo, hi]
    return out


def group_tables(
    records: Sequence[GraspRecord], groups: dict[str, dict] | None = None, reference: str = REFERENCE_VARIANT
) -> dict[str, dict[str, dict]]:
    """Title -> :func:`summarize_records` table for each group of cases present (:data:`GROUPS`
    order: real objects, their large-or-thin subset, built-in shapes, blobs), then all cases.

    groups: object_id -> {"group", "large_or_thin"} (default: the committed case list's); a group's
    case count is the cases any variant ran in it."""
    from .benchmark_cases import GROUPS, case_groups, group_of_case

    groups = case_groups() if groups is None else groups

    def info(r: GraspRecord) -> dict:
        return groups.get(r.object_id) or {"group": group_of_case(r.object_id), "large_or_thin": None}

    words = {"real": "real household objects", "shapes": "named objects and primitives", "blobs": "random blobs"}
    subsets: list[tuple[str, list[GraspRecord]]] = []
    for g in GROUPS:
        rs = [r for r in records if info(r)["group"] == g]
        if rs:
            subsets.append((words[g], rs))
        if g == "real":
            big = [r for r in rs if info(r)["large_or_thin"]]
            if big:
                subsets.append(("real objects over 15 cm or under 2 cm", big))
    subsets.append(("all cases", list(records)))
    out = {}
    for title, rs in subsets:
        n = len({r.case for r in rs})
        out[f"{title} ({n} cases)"] = summarize_records(rs, n, reference)
    return out


def _fmt(x: float | None, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


_SOURCE_WORDS = {
    "cvae": "CVAE sample",
    "heldout": "annotated from a held-out grasp",
    "annotated": "annotated from the geometric row's grasp",
    "geometric": "geometric proposer",
}


def _pct(rate: float, ci: Sequence[float]) -> str:
    return f"{rate * 100:.1f} ({ci[0] * 100:.0f}-{ci[1] * 100:.0f})"


def rate_tables(table: dict[str, dict]) -> list[str]:
    """Markdown lines of one group's rate table and its paired differences from the reference row."""
    lines = [
        "| variant | map | cases | success % | strict % | force closure % | natural % | flat hand % "
        "| crossing > 3 mm % | mean ε | mean holding directions | no map | five-finger maps % | median s/case |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in table.items():
        strict = _pct(row["strict_success_rate"], row["strict_success_ci95"]) if row["hold_test"] else "-"
        nat = row.get("naturalness") or {}
        share = {k: _pct(nat[k], nat[k + "_ci95"]) if k in nat else "-" for k in NATURAL_SHARES}
        five = "-" if row.get("five_finger_rate") is None else f"{row['five_finger_rate'] * 100:.0f}"
        lines.append(
            f"| {name} | {_SOURCE_WORDS[row['map_source']]} | {row['cases']} "
            f"| {_pct(row['success_rate'], row['success_ci95'])} | {strict} "
            f"| {_pct(row['force_closure_rate'], row['force_closure_ci95'])} | {share['natural_rate']} "
            f"| {share['flat_hand_rate']} | {share['self_penetration_rate']} | {row['mean_epsilon']:.3f} "
            f"| {row['mean_hold_directions']:.2f} | {row['no_map']} | {five} | {row['median_total_s']:.2f} |"
        )
    paired = {name: row["vs_reference"] for name, row in table.items() if "vs_reference" in row}
    if paired:
        ref = next(iter(paired.values()))["reference"]
        lines += [
            "",
            f"Each row minus '{ref}' on the same cases, in points, with Newcombe's 95 % interval for paired rates:",
            "",
            "| variant | cases | success | strict | force closure | natural |",
            "|---|---|---|---|---|---|",
        ]
        for name, p in paired.items():
            cells = [
                "-" if k not in p else f"{p[k][0] * 100:+.1f} ({p[k][1] * 100:+.0f} to {p[k][2] * 100:+.0f})"
                for k in ("success", "strict_success", "force_closure", "natural")
            ]
            lines.append(f"| {name} | {p['cases']} | " + " | ".join(cells) + " |")
    return lines


def report_markdown(
    table: dict[str, dict],
    cfg: BenchmarkConfig,
    n_cases: int,
    notes: Sequence[str] = (),
    groups: dict[str, dict[str, dict]] | None = None,
) -> str:
    """The report: one set of rate tables per group of cases (``groups``: title -> table; default
    the whole ``table``), then the protocol's means over all cases."""
    groups = groups or {f"all cases ({n_cases})": table}
    d = cfg.dcog
    net = any(row["used_net"] for row in table.values())
    lines = [
        "# DCoG benchmark",
        "",
        f"{n_cases} held-out cases (test-split objects), {cfg.points} points each; "
        f"{d.directions} directions x {d.iterations} iterations; hand model `{cfg.hand_model}`; "
        f"{cfg.workers} worker(s) x {cfg.threads} torch thread(s); CVAE `{cfg.cvae_weights}`, "
        f"classifier `{cfg.classifier_weights}` (camera views: `{cfg.view_classifier_weights}`; "
        f"their unseen back guessed by `{cfg.completion_weights or 'the rim sphere'}`"
        f"{shape_prior_words(cfg.shape_prior)}; "
        "chooses each run's answer, except in 'DCoG answer' rows, "
        "and ranks best-of-n; E_net, in the rows that use it, every "
        f"{d.net_every} iteration(s), λ_net {d.weights.net if d.weights.net > 0 else PAPER_NET_WEIGHT}).",
        f"Protocol: surface voxels at {cfg.evaluation.voxel_pitch_m * 100:.1f} cm, pybullet drop "
        f"({cfg.evaluation.simulation.steps} steps of 1/240 s, gravity +y), V-HACD resolution "
        f"{cfg.evaluation.vhacd.resolution}; success = volume < {cfg.evaluation.success_volume_cm3} cm³ and "
        f"displacement < {cfg.evaluation.success_displacement_cm} cm. Success rates count every case; a map "
        "that gives no finger any point counts as a failure (column 'no map').",
        ""
        if net or cfg.classifier_weights is not None
        else "E_net is off in every row: no grasp classifier was loaded, so 'with E_net' equals 'complete'.",
        *notes,
        "",
        "Rates over every case with 95 % Wilson intervals; strict = volume < 5 cm³ and the object moves < 2 cm under "
        "gravity along each of ±x, ±y, ±z (a grasp, not a palm it rests on); force closure = Ferrari–Canny ε > 0 "
        "with μ = 0.5 (mean ε over every case, 0 without a grasp); natural = the verdict of "
        "model.evaluation.naturalness. Each group of cases has its tables: real household objects first (the "
        "headline), then the built-in named objects and primitives, then random blobs, then all together.",
    ]
    for title, rows in groups.items():
        lines += ["", f"## {title}", ""] + rate_tables(rows)
    lines += [
        "",
        "Means over successful grasps (the paper's convention) | and over all grasps:",
        "",
        "| variant | volume cm³ | depth cm | displacement cm | volume (all) | depth (all) | displacement (all) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, row in table.items():
        ok, al = row["successful"] or {}, row["all"]
        lines.append(
            f"| {name} | {_fmt(ok.get('volume_cm3'))} | {_fmt(ok.get('depth_cm'))} "
            f"| {_fmt(ok.get('displacement_cm'))} | {_fmt(al['volume_cm3'])} | {_fmt(al['depth_cm'])} "
            f"| {_fmt(al['displacement_cm'])} |"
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
    from .hand.asset import load_hand_asset
    from .hand.render import SKIN, render_mesh

    faces = load_hand_asset(cfg.hand_model).faces
    written = []
    first = cfg.variants[0]
    for r in [r for r in records if r.variant == first][: cfg.pictures]:
        if r.hand_vertices is None:
            continue
        hv = r.hand_vertices.astype(np.float64)
        mesh, _ = case_object(BenchmarkCase(r.object_id, r.seed), replace(cfg, points=10))
        V = np.concatenate([hv, mesh.vertices])
        F = np.concatenate([faces, mesh.faces + len(hv)])
        col = np.concatenate([np.tile(SKIN, (len(hv), 1)), np.tile([0.45, 0.6, 0.9], (len(mesh.vertices), 1))])
        m = r.metrics
        title = (
            f"{r.object_id}: {'success' if m['success'] else 'failure'}, volume {m['volume_cm3']:.2f} cm³, "
            f"depth {m['depth_cm']:.2f} cm, displacement {m['displacement_cm']:.2f} cm"
        )
        name = "grasp_" + r.case.replace("/", "_").replace("@", "_") + ".png"
        written.append(
            render_mesh(out_dir / name, V, F, col, views=((25, -60, "view 1"), (25, 120, "view 2")), title=title)
        )
    return written


def write_outputs(
    records: Sequence[GraspRecord],
    cfg: BenchmarkConfig,
    out_dir: Path,
    n_cases: int,
    elapsed_s: float,
    notes: Sequence[str] = (),
) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = summarize_records(records, n_cases)
    payload = {
        "config": {
            "limit": cfg.limit,
            "variants": list(cfg.variants),
            "points": cfg.points,
            "seed": cfg.seed,
            "workers": cfg.workers,
            "threads": cfg.threads,
            "hand_model": cfg.hand_model,
            "cvae_weights": cfg.cvae_weights,
            "view_classifier_weights": cfg.view_classifier_weights,
            "completion_weights": cfg.completion_weights,
            "shape_prior": cfg.shape_prior,
            "classifier_weights": cfg.classifier_weights,
            "dcog": asdict(cfg.dcog),
            "evaluation": json.loads(json.dumps(asdict(cfg.evaluation), default=str)),
        },
        "cases": n_cases,
        "notes": list(notes),
        "elapsed_s": elapsed_s,
        "table": table,
        "records": [r.to_json() for r in records],
    }
    (out_dir / "results.json").write_text(json.dumps(payload, indent=1, default=float))
    groups = group_tables(records)
    payload["groups"] = groups
    (out_dir / "results.json").write_text(json.dumps(payload, indent=1, default=float))
    (out_dir / "report.md").write_text(report_markdown(table, cfg, n_cases, notes, groups))
    plot_summary(records, out_dir / "summary.png")
    render_grasps(records, cfg, out_dir)
    from .benchmark_sheet import record_sheet

    record_sheet(records, cfg.variants[0], out_dir / "contact_sheet.png", cfg.hand_model, cfg.seed)
    return table
