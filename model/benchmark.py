"""The DCoG benchmark: grasps on the held-out objects, judged by the paper's protocol.

One command (``graingrasp bench grasp``) runs every variant on held-out cases
(:func:`run_benchmark`, this module) and writes ``results.json`` (every grasp), ``report.md``
(the paper's Table 1 columns and the Table 2 ablation, by group of cases), ``summary.png``, a
contact sheet and pictures of a few grasps (:mod:`model.benchmark_report`).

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

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .completion.shape_prior import DEFAULT_SHAPE_PRIOR, SHAPE_PRIORS
from .dcog.config import PAPER_NET_WEIGHT, DCoGConfig, EnergyWeights
from .dcog.generate import DCoGRun
from .errors import InputError
from .evaluation.config import EvaluationConfig
from .evaluation.metrics import GraspMetrics
from .ranking import DEFAULT_ANSWER, DEFAULT_RULE, maps_at_most, second_map_order, wants_second_map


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
        strays = stray_points(lo, hi, k, rng)  # drawn before the indices: the order fixes the stream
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
    case, cfg = args
    return CaseRun(case, cfg, _STATE["pipeline"]).records()


class CaseRun:
    """Every variant of one case, sharing what they can: each view is made once, each map (per
    cloud, source and sample) is drawn once, and each DCoG run (per variant it belongs to and
    sample) is made once with DCoG's own answer; each row then chooses its answer among that run's
    candidates, so rows differing only in that share the run."""

    def __init__(self, case: BenchmarkCase, cfg: BenchmarkConfig, pipe) -> None:
        self.case, self.cfg, self.pipe = case, cfg, pipe
        #: per view: (mesh to score against, cloud, scene, facts)
        self.views: dict[str, tuple] = {}
        #: per (cloud, source, sample): (labels, where they came from); "partial camera" is
        #: "partial"'s cloud, but a CVAE row with a camera draws its map inside its run.
        self.maps: dict[tuple[str, str, int], tuple[np.ndarray, str]] = {}
        #: per (variant, sample): (run with DCoG's own answer, finger weights, seconds)
        self.runs: dict[tuple[str, int], tuple[DCoGRun | None, tuple[float, ...], float]] = {}

    def seen(self, view: str):
        if view not in self.views:
            self.views[view] = case_view(self.case, self.cfg, view)
        return self.views[view]

    def grasp(
        self, name: str, labels: np.ndarray | None, s: int = 0
    ) -> tuple[DCoGRun | None, tuple[float, ...], float]:
        """labels None: the run draws its own CVAE map, on the cloud with its guessed back, as the
        service does for a view with a camera."""
        from .cloud_options import CloudOptions
        from .pipeline import weights_for_map

        if (name, s) not in self.runs:
            _, pts, scene, _ = self.seen(VARIANTS[name].view)
            dcfg = variant_config(self.cfg.dcog, name).with_(seed=self.cfg.dcog.seed + s)
            if labels is None:
                t0 = time.perf_counter()
                res = self.pipe.run(pts, config=dcfg, source="cvae", answer="dcog", cloud=CloudOptions(scene))
                self.runs[name, s] = (res, res.finger_weights, time.perf_counter() - t0)
                return self.runs[name, s]
            fw, _ = weights_for_map(labels, dcfg.finger_weights)
            if sum(fw) == 0:
                self.runs[name, s] = (None, fw, 0.0)  # a map touching no finger gives nothing to grasp toward
            else:
                t0 = time.perf_counter()
                cfg_fw = dcfg.with_(finger_weights=fw)
                res = self.pipe.run(pts, config=cfg_fw, contact_map=labels, answer="dcog", cloud=CloudOptions(scene))
                self.runs[name, s] = (res, fw, time.perf_counter() - t0)
        return self.runs[name, s]

    def source_map(self, source: str, view: str, s: int = 0) -> tuple[np.ndarray, str]:
        key = (view.replace(" camera", ""), source, s)
        if key not in self.maps:
            self.maps[key] = self._draw_map(source, view, s)
        return self.maps[key]

    def _draw_map(self, source: str, view: str, s: int) -> tuple[np.ndarray, str]:
        from .contact.annotate import annotate_contacts
        from .contact.proposer import propose_contacts
        from .data.engine import ANNOTATION_MAX_DISTANCE_M

        case, pipe = self.case, self.pipe
        pts = self.seen(view)[1]
        if source == "cvae":
            return pipe.contact_maps(pts, seed=self.cfg.seed + s).labels[0], source
        if source == "geometric":
            return propose_contacts(pts - pts.mean(0), seed=self.cfg.seed + s), source
        if s:
            raise InputError("held-out maps have one sample per case", "variants")
        if view != "full":
            raise InputError("held-out maps are of the whole surface: 'only opt.' has no other view", "variants")
        if case.heldout_labels is not None:
            if len(case.heldout_labels) != len(pts):
                raise InputError(f"case {case.key} has no held-out map for {len(pts)} points", "heldout")
            return case.heldout_labels, source
        # No held-out grasp: annotate the geometric proposer's grasp on this very cloud.
        geo = self.grasp("geometric maps", self.source_map("geometric", "full")[0])[0]
        if geo is None:
            return np.zeros(len(pts), dtype=np.int64), "annotated"
        labels = annotate_contacts(pts, geo.best.vertices, pipe.regions.tips, max_distance=ANNOTATION_MAX_DISTANCE_M)
        return labels, "annotated"

    def records(self) -> list[GraspRecord]:
        """One record per variant that made a grasp, in the config's order."""
        out = []
        for name in self.cfg.variants:
            record = self.record(name)
            if record is not None:
                out.append(record)
        return out

    def _sample(self, name: str, s: int) -> tuple:
        """Sample ``s`` of the variant: (run with the row's answer or None, finger weights,
        seconds, labels, map source)."""
        v = VARIANTS[name]
        pts, scene = self.seen(v.view)[1:3]
        if v.source == "cvae" and scene is not None and scene.camera is not None:
            res, fw, secs = self.grasp(v.of or name, None, s)
            # The map on the cloud DCoG read: a view's fingers may sit on its guessed back only.
            labels = res.contact_map if res.cloud_map is None else res.cloud_map
            used = res.contact_source
        else:
            labels, used = self.source_map(v.source, v.view, s)
            res, fw, secs = self.grasp(v.of or name, labels, s)
        if res is not None:
            res = self.pipe.answer(res, v.answer, pts, self.cfg.dcog.seed + s)[0]
        return res, fw, secs, labels, used

    def _samples(self, name: str) -> tuple[list[tuple], list[int] | None]:
        """The variant's samples (:meth:`_sample`) and their order when it is given rather than
        ranked: a single drawn map with no natural answer on a whole cloud draws a second, as
        :meth:`model.pipeline.GraspPipeline.grasp` does."""
        v = VARIANTS[name]
        runs = [self._sample(name, s) for s in range(v.samples)]
        first, scene = runs[0][0], self.seen(v.view)[2]
        camera = scene is not None and scene.camera is not None
        drawn = v.source in ("cvae", "geometric")  # held-out and annotated maps are given
        if (
            maps_at_most(v.samples, not drawn, camera, v.answer) > v.samples
            and first is not None
            and wants_second_map(first)
        ):
            runs.append(self._sample(name, 1))
            second = runs[1][0]  # None: its map touched no finger, and the first answer stands
            return runs, None if second is None else second_map_order(first, second)
        return runs, None

    def record(self, name: str) -> GraspRecord | None:
        """The variant's answer judged by the protocol, the hold test, force closure and the
        naturalness verdict (None when no sample made a grasp)."""
        from .evaluation.metrics import evaluate_grasp
        from .evaluation.naturalness import naturalness_from_mano
        from .pipeline import fingers_present

        v, pipe, cfg, case = VARIANTS[name], self.pipe, self.cfg, self.case
        mesh, pts, _, facts = self.seen(v.view)
        runs, order = self._samples(name)
        done = [r for r in runs if r[0] is not None]
        if not done:
            return None
        pooled = pipe.pool([r[0] for r in done], pts, v.rank, cfg.dcog.pen_threshold, cfg.seed, order=order)
        res, fw, _, labels, used = done[pooled.best.sample]
        asset = _STATE["asset"]
        m = evaluate_grasp(res.best.vertices, asset.faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
        natural = naturalness_from_mano(res.best.mano, asset, mesh.vertices, mesh.faces, regions=pipe.regions)
        return GraspRecord(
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
