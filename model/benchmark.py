"""The DCoG benchmark: grasps on the held-out objects, judged by the paper's protocol.

One command (``graingrasp bench grasp``) runs every variant on held-out cases and writes
``results.json`` (every grasp), ``report.md`` (the paper's Table 1 columns and the Table 2
ablation), ``summary.png`` and pictures of a few grasps.

A case is a test-split object and how it is presented: in its catalogue pose and size (``seed``
None), or scaled and posed at random exactly as the data engine does (``seed`` given); then it may
carry the contact map annotated from a held-out grasp that passed the protocol (a data-engine run
on the test split), the paper's "only opt." input. The default cases are the committed, stratified
list of :mod:`model.benchmark_cases`, which no method's success chose; there "only opt." takes the
map annotated from the geometric proposer's DCoG grasp on the same case, whatever its outcome,
exactly as the data engine annotates its grasps (the paper annotates ObMan's grasps, which pass its
protocol 52 % of the time). Variants pick the map source (the CVAE, that
held-out map, or the geometric proposer) and switch energy terms off, as the paper's ablation
does, plus the anatomy term that we add (joint limits and hand collision). Per case, 3,000
surface points are sampled (seeded), each source makes one map (seeded), a finger the map leaves
out gets weight 0, DCoG runs, and the chosen hand is evaluated against the mesh with gravity along
+y of the object's frame, and beside that with the six-direction hold test, force closure (ε,
μ = 0.5) and naturalness (:mod:`model.evaluation.naturalness`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .completion.shape_prior import DEFAULT_SHAPE_PRIOR, SHAPE_PRIORS, shape_prior_words
from .dcog.config import PAPER_NET_WEIGHT, DCoGConfig, EnergyWeights
from .dcog.grasp import GraspResult
from .errors import InputError
from .evaluation.config import EvaluationConfig
from .evaluation.grasp import GraspMetrics
from .evaluation.summary import paired_difference, summarize, wilson_interval
from .ranking import DEFAULT_ANSWER, DEFAULT_RULE


@dataclass(frozen=True)
class Variant:
    """source: where the contact map comes from; weights: EnergyWeights changes; samples: maps
    drawn (seeds seed .. seed + samples − 1, the first the single-sample row's), each grasped, and
    the answer chosen by ``rank`` (:func:`model.ranking.best_of`); answer: how each run's answer is
    chosen among its candidates (:func:`model.ranking.choose_answer`); of: the single-sample
    variant whose runs are pooled (shared with that row when both run); by_default: whether a run
    without --variants includes it; view: what the grasp is made from (:data:`VIEWS`), always
    scored against the whole mesh."""

    source: str
    weights: dict[str, float] = field(default_factory=dict)
    samples: int = 1
    rank: str = "dcog"
    answer: str = DEFAULT_ANSWER
    of: str | None = None
    by_default: bool = True
    view: str = "full"


#: What a grasp can be made from: the whole surface; one random camera's view without telling
#: DCoG where the camera was, and with it; that view with 1-2 mm of depth noise and 3 % stray
#: points; the object resting on a table (z = 0, the plane passed in; the points the table hides,
#: under 2 mm, left out). "full strays": the whole surface with 5 % of its points replaced by strays
#: uniform inside twice the object's box.
VIEWS = ("full", "full strays", "partial", "partial camera", "partial noisy", "table")


#: The paper's Table 1 rows ("complete", "only opt.") and Table 2 ablation, plus our baselines.
VARIANTS: dict[str, Variant] = {
    "complete": Variant("cvae"),
    "only opt.": Variant("heldout"),
    "geometric maps": Variant("geometric"),
    "complete (DCoG answer)": Variant("cvae", answer="dcog", of="complete", by_default=False),
    "geometric (DCoG answer)": Variant("geometric", answer="dcog", of="geometric maps", by_default=False),
    "geometric w/o E_dc": Variant("geometric", {"dc": 0.0}, by_default=False),
    "w/o E_dct": Variant("cvae", {"dct": 0.0}),
    "w/o E_dcf": Variant("cvae", {"dcf": 0.0}),
    "w/o E_dc": Variant("cvae", {"dc": 0.0}),
    "with E_net": Variant("cvae", {"net": PAPER_NET_WEIGHT}),
    "w/o joint limits": Variant("cvae", {"limit": 0.0}),
    "w/o hand collision": Variant("cvae", {"collision": 0.0}),
    "complete best-of-4": Variant("cvae", samples=4, rank=DEFAULT_RULE, of="complete"),
    "complete best-of-4 by success": Variant("cvae", samples=4, rank="classifier", of="complete"),
    "complete best-of-4 by E_pen": Variant("cvae", samples=4, rank="dcog", of="complete"),
    "partial view (no camera)": Variant("cvae", view="partial", by_default=False),
    "partial view + camera": Variant("cvae", view="partial camera", by_default=False),
    "partial + noise + outliers": Variant("cvae", view="partial noisy", by_default=False),
    "partial view + camera best-of-4": Variant(
        "cvae", view="partial camera", samples=4, rank=DEFAULT_RULE, of="partial view + camera", by_default=False
    ),
    "partial view + camera (DCoG answer)": Variant(
        "cvae", view="partial camera", answer="dcog", of="partial view + camera", by_default=False
    ),
    "on a table (plane given)": Variant("cvae", view="table", by_default=False),
    "whole + 5 % strays": Variant("cvae", view="full strays", by_default=False),
}
#: What ``graingrasp bench grasp`` runs without --variants: the paper's rows and ablations (best-of-n
#: rows cost n grasps a case and, like the extra geometric ablation, are asked for by name).
DEFAULT_VARIANTS = tuple(name for name, v in VARIANTS.items() if v.samples == 1 and v.by_default)


@dataclass(frozen=True)
class BenchmarkConfig:
    """limit: how many cases; variants: names from VARIANTS; points: samples per object; seed:
    sampling, map and DCoG seed; workers: processes (each with ``threads`` torch threads); pictures:
    how many grasps of the first variant to draw; cvae_weights / classifier_weights: 'shipped' (the
    package's), a path, or None (no CVAE: only geometric and held-out maps; no classifier: E_net off
    in every row); view_classifier_weights: the classifier of views with a camera (None, or
    'shipped' where none is shipped: classifier_weights'); completion_weights: the guess of a camera
    view's unseen back ('shipped', a path, or None: the rim-sphere guess); shape_prior: 'rays', a
    fitted sphere, cylinder or box stands in for it where one explains the view, 'off' none
    (:mod:`model.completion.shape_prior`)."""

    limit: int = 20
    variants: tuple[str, ...] = DEFAULT_VARIANTS
    dcog: DCoGConfig = field(default_factory=DCoGConfig)
    evaluation: EvaluationConfig = field(default_factory=lambda: EvaluationConfig(hold_test=True))
    points: int = 3000
    seed: int = 0
    workers: int = 1
    threads: int = 2
    pictures: int = 6
    hand_model: str = "builtin"
    cvae_weights: str | None = "shipped"
    classifier_weights: str | None = "shipped"
    view_classifier_weights: str | None = "shipped"
    completion_weights: str | None = "shipped"
    shape_prior: str = DEFAULT_SHAPE_PRIOR

    def __post_init__(self) -> None:
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise InputError(f"unknown variants {unknown}; choose from {list(VARIANTS)}", "variants")
        if self.shape_prior not in SHAPE_PRIORS:
            raise InputError(f"shape_prior must be one of {SHAPE_PRIORS}, got {self.shape_prior!r}", "shape_prior")
        if self.cvae_weights is None and any(VARIANTS[v].source == "cvae" for v in self.variants):
            raise InputError("variants with CVAE maps need cvae_weights", "cvae_weights")


@dataclass
class BenchmarkCase:
    """object_id; seed: None for the catalogue pose and size, else the data engine's attempt seed;
    heldout_labels: (N,) the map of a held-out grasp on exactly this cloud, or None."""

    object_id: str
    seed: int | None = None
    heldout_labels: np.ndarray | None = field(default=None, repr=False)

    @property
    def key(self) -> str:
        return self.object_id if self.seed is None else f"{self.object_id}@{self.seed}"


@dataclass
class GraspRecord:
    object_id: str
    case: str
    seed: int | None
    variant: str
    map_source: str
    finger_weights: list[float]
    used_net: bool
    metrics: dict
    optimize_s: float
    total_s: float
    chosen_direction: int
    tip_distance_mm: dict[str, float]
    energies: dict[str, float]
    #: Per finger (thumb..pinky): whether the chosen map gives it points.
    map_fingers: list[bool] = field(default_factory=list)
    #: (V, 3) metres, the chosen hand; kept for pictures, not written to JSON.
    hand_vertices: np.ndarray | None = field(default=None, repr=False)
    #: What the grasp was made from (:data:`VIEWS`), and for a view what it showed and held.
    view: str = "full"
    view_facts: dict = field(default_factory=dict)
    #: The chosen hand's MANO parameters in the case's object frame, metres (:meth:`ManoParams.to_dict`).
    mano: dict = field(default_factory=dict)
    #: The chosen hand's naturalness (:meth:`model.evaluation.naturalness.Naturalness.as_dict`).
    naturalness: dict = field(default_factory=dict)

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


def cases_from_heldout(run_dir: str | Path, limit: int | None = None) -> list[BenchmarkCase]:
    """Cases from a data-engine run on the test split: per attempt with a kept grasp, the posed
    object and the map of its best-ranked kept grasp. Attempts without one are left out (the
    report says how many)."""
    from .data.engine import read_log

    run = Path(run_dir)
    recs = read_log(run)
    if not recs:
        raise InputError(f"{run} holds no data-engine attempts (run `graingrasp data make --split test`)", "heldout")
    cases = []
    for r in recs:
        kept = [c for c in r["candidates"] if c["success"]]
        if not kept:
            continue
        with np.load(run / min(kept, key=lambda c: c["rank"])["file"], allow_pickle=False) as z:
            labels = z["labels"].astype(np.int64)
        cases.append(BenchmarkCase(r["object_id"], int(r["seed"]), labels))
    return cases[:limit] if limit is not None else cases


def variant_config(base: DCoGConfig, name: str) -> DCoGConfig:
    w = asdict(base.weights)
    w.update(VARIANTS[name].weights)
    return replace(base, weights=EnergyWeights(**w))


_STATE: dict = {}


def _init_worker(cfg: BenchmarkConfig) -> None:
    import torch

    from .hand.asset import load_hand_asset
    from .pipeline import GraspPipeline

    torch.set_num_threads(cfg.threads)
    asset = load_hand_asset(cfg.hand_model)
    pipe = GraspPipeline.from_weights(
        asset,
        cfg.cvae_weights,
        cfg.classifier_weights,
        view_classifier=cfg.view_classifier_weights,
        completion=cfg.completion_weights,
        shape_prior=cfg.shape_prior,
    )
    _STATE.update(asset=asset, pipeline=pipe)


#: Views (camera, strays, the table's sample) draw from a stream of their own. Seeded with the
#: case's seed alone, as posed_object seeds the object's pose, the camera's direction would follow
#: the pose (bench/view_seed_independence.py).
VIEW_STREAM = 31_337


def view_seed(cfg: BenchmarkConfig, case_seed: int | None) -> int:
    """The seed of a case's view under benchmark seed ``cfg.seed``: independent of the streams that
    pose the object and sample its surface."""
    return int(np.random.default_rng([cfg.seed, case_seed or 0, VIEW_STREAM]).integers(2**31))


def case_view(case: BenchmarkCase, cfg: BenchmarkConfig, view: str):
    """(mesh to score against, cloud (N, 3), scene or None, facts) for one case seen as ``view``."""
    from .dcog.scene import Scene, SupportPlane
    from .io.cloud import sample_mesh
    from .objects.views import SENSOR_NOISE_M, SENSOR_STRAY_FRACTION, camera_view, resting_on_table, stray_points

    mesh, pts = case_object(case, cfg)
    if view == "full":
        return mesh, pts, None, {}
    seed = view_seed(cfg, case.seed)
    if view == "full strays":
        rng = np.random.default_rng(seed)
        lo, hi = pts.min(0), pts.max(0)
        k = int(round(0.05 * len(pts)))
        noisy = pts.copy()
        strays = stray_points(lo, hi, k, rng)  # drawn before the indices, as the committed figures were
        noisy[rng.choice(len(pts), k, replace=False)] = strays
        return mesh, noisy, None, {"outliers": k}
    if view == "table":
        rest = resting_on_table(mesh)
        dense = sample_mesh(rest, 2 * cfg.points, seed)
        shown = dense[dense[:, 2] >= 0.002][: cfg.points]
        plane = SupportPlane.of([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        return rest, shown, Scene(support_plane=plane), {"points": len(shown)}
    noisy = view == "partial noisy"
    noise = SENSOR_NOISE_M if noisy else (0.0, 0.0)
    v = camera_view(mesh, cfg.points, seed, noise_m=noise, outlier_fraction=SENSOR_STRAY_FRACTION if noisy else 0.0)
    scene = None if view == "partial" else Scene.of(camera=v.camera)
    facts = {"visible_fraction": v.visible_fraction, "outliers": int(v.outliers.sum())}
    return mesh, v.points, scene, facts


def case_object(case: BenchmarkCase, cfg: BenchmarkConfig):
    from .data.engine import posed_object
    from .io.cloud import sample_mesh
    from .objects import load_object

    if case.seed is None:
        mesh = load_object(case.object_id)
        return mesh, sample_mesh(mesh, cfg.points, cfg.seed)
    mesh, pts, _, _ = posed_object(case.object_id, case.seed, cfg.points)
    return mesh, pts


def _run_case(args: tuple[BenchmarkCase, BenchmarkConfig]) -> list[GraspRecord]:
    from .contact.annotate import annotate_contacts
    from .contact.proposer import propose_contacts
    from .data.engine import ANNOTATION_MAX_DISTANCE_M
    from .evaluation.grasp import evaluate_grasp
    from .evaluation.naturalness import naturalness_from_mano
    from .pipeline import fingers_present, weights_for_map

    case, cfg = args
    pipe = _STATE["pipeline"]
    views: dict[str, tuple] = {}  # per view: (mesh to score against, cloud, scene, facts)

    def seen(view: str):
        if view not in views:
            views[view] = case_view(case, cfg, view)
        return views[view]

    # per (cloud, source, sample): (labels, where they came from); "partial camera" is "partial"'s
    # cloud, but a CVAE row with a camera draws its map inside its run (on the completed cloud).
    maps: dict[tuple[str, str, int], tuple[np.ndarray, str]] = {}
    # per (variant, sample), run once: (result with DCoG's own answer, finger weights, seconds); each
    # row then chooses its answer among the candidates, so rows differing only in that share the run.
    grasps: dict[tuple[str, int], tuple[GraspResult | None, tuple[float, ...], float]] = {}

    def grasp(name: str, labels: np.ndarray | None, s: int = 0) -> tuple[GraspResult | None, tuple[float, ...], float]:
        """labels None: the run draws its own CVAE map, on the cloud with its guessed back, as the
        service does for a view with a camera."""
        if (name, s) not in grasps:
            _, pts, scene, _ = seen(VARIANTS[name].view)
            dcfg = variant_config(cfg.dcog, name).with_(seed=cfg.dcog.seed + s)
            if labels is None:
                t0 = time.perf_counter()
                res = pipe.run(pts, config=dcfg, source="cvae", answer="dcog", scene=scene)
                grasps[name, s] = (res, res.finger_weights, time.perf_counter() - t0)
                return grasps[name, s]
            fw, _ = weights_for_map(labels, dcfg.finger_weights)
            if sum(fw) == 0:
                grasps[name, s] = (None, fw, 0.0)  # a map touching no finger gives nothing to grasp toward: a failure
            else:
                t0 = time.perf_counter()
                cfg_fw = dcfg.with_(finger_weights=fw)
                res = pipe.run(pts, config=cfg_fw, contact_map=labels, answer="dcog", scene=scene)
                grasps[name, s] = (res, fw, time.perf_counter() - t0)
        return grasps[name, s]

    def source_map(source: str, view: str, s: int = 0) -> tuple[np.ndarray, str]:
        key = (view.replace(" camera", ""), source, s)
        if key not in maps:
            maps[key] = _source_map(source, view, s)
        return maps[key]

    def _source_map(source: str, view: str, s: int) -> tuple[np.ndarray, str]:
        pts = seen(view)[1]
        if source == "cvae":
            return pipe.contact_maps(pts, seed=cfg.seed + s).labels[0], source
        if source == "geometric":
            return propose_contacts(pts - pts.mean(0), seed=cfg.seed + s), source
        if s:
            raise InputError("held-out maps have one sample per case", "variants")
        if view != "full":
            raise InputError("held-out maps are of the whole surface: 'only opt.' has no other view", "variants")
        if case.heldout_labels is not None:
            if len(case.heldout_labels) != len(pts):
                raise InputError(f"case {case.key} has no held-out map for {len(pts)} points", "heldout")
            return case.heldout_labels, source
        # No held-out grasp: annotate the geometric proposer's grasp on this very cloud.
        geo = grasp("geometric maps", source_map("geometric", "full")[0])[0]
        if geo is None:
            return np.zeros(len(pts), dtype=np.int64), "annotated"
        labels = annotate_contacts(pts, geo.best.vertices, pipe.regions.tips, max_distance=ANNOTATION_MAX_DISTANCE_M)
        return labels, "annotated"

    out = []
    for name in cfg.variants:
        v = VARIANTS[name]
        mesh, pts, _, facts = seen(v.view)
        runs = []  # per sample: (result, finger weights, seconds, labels, map source)
        for s in range(v.samples):
            camera = seen(v.view)[2] is not None and seen(v.view)[2].camera is not None
            if v.source == "cvae" and camera:
                res, fw, secs = grasp(v.of or name, None, s)
                # The map on the cloud DCoG read: a view's fingers may sit on its guessed back only.
                labels = res.contact_map if res.cloud_map is None else res.cloud_map
                used = res.contact_source
            else:
                labels, used = source_map(v.source, v.view, s)
                res, fw, secs = grasp(v.of or name, labels, s)
            if res is not None:
                res = pipe.answer(res, v.answer, pts, cfg.dcog.seed + s)[0]
            runs.append((res, fw, secs, labels, used))
        done = [r for r in runs if r[0] is not None]
        if not done:
            continue
        pooled = pipe.pool([r[0] for r in done], pts, v.rank, cfg.dcog.pen_threshold, cfg.seed)
        res, fw, _, labels, used = done[pooled.best.sample]
        m = evaluate_grasp(res.best.vertices, _STATE["asset"].faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
        natural = naturalness_from_mano(res.best.mano, _STATE["asset"], mesh.vertices, mesh.faces, regions=pipe.regions)
        out.append(
            GraspRecord(
                object_id=case.object_id,
                case=case.key,
                seed=case.seed,
                variant=name,
                map_source=used,
                finger_weights=list(fw),
                used_net=pipe.classifier is not None and variant_config(cfg.dcog, name).weights.net > 0,
                metrics=_metrics_dict(m),
                optimize_s=sum(r[0].timings["optimize_s"] for r in done),
                total_s=sum(r[2] for r in runs),
                chosen_direction=res.best.direction,
                tip_distance_mm=res.best.tip_distance_mm,
                energies=res.best.energies,
                map_fingers=list(fingers_present(labels)),
                hand_vertices=res.best.vertices.astype(np.float32),
                view=v.view,
                view_facts=dict(facts, plane_clearance_m=res.best.plane_clearance),
                mano=res.best.mano.to_dict(),
                naturalness=natural.as_dict(),
            )
        )
    return out


def _metrics_dict(m: GraspMetrics) -> dict:
    d = m.as_dict()
    d["object_cleaning"] = (
        asdict(m.object_cleaning) if not isinstance(d["object_cleaning"], dict) else d["object_cleaning"]
    )
    return d


def run_benchmark(
    cases: Sequence[BenchmarkCase | str], cfg: BenchmarkConfig, progress: Callable[[int, int], None] | None = None
) -> list[GraspRecord]:
    """Run every variant on every case (an object id means its catalogue pose); records in case order."""
    jobs = [(c if isinstance(c, BenchmarkCase) else BenchmarkCase(c), cfg) for c in cases]
    records: list[GraspRecord] = []
    if cfg.workers <= 1:
        _init_worker(cfg)
        for k, job in enumerate(jobs, start=1):
            records.extend(_run_case(job))
            if progress:
                progress(k, len(jobs))
        return records
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(cfg.workers, initializer=_init_worker, initargs=(cfg,)) as pool:
        for k, recs in enumerate(pool.imap(_run_case, jobs), start=1):
            records.extend(recs)
            if progress:
                progress(k, len(jobs))
    return records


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
            # Maps that give every finger points, over every case (records from before this was kept: None).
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
