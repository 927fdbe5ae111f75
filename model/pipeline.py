"""GrainGrasp end to end: contact maps from the CVAE, DCoG onto each, and one ranked answer.

A :class:`GraspPipeline` holds the state that is loaded once (the hand layer, its regions, the
CVAE, the classifier; :meth:`GraspPipeline.from_weights` builds it) and offers the operations of
the service: per-fingertip contact maps for a cloud (:meth:`~GraspPipeline.contact_maps`), and
grasps (:meth:`~GraspPipeline.grasp`: n maps drawn, DCoG onto each, their candidates pooled and
ranked into a :class:`~model.result.Grasp`). :meth:`~GraspPipeline.run` (one DCoG run on one map)
and :meth:`~GraspPipeline.pool` (runs ranked into a Grasp) are its two steps, for callers such as
the benchmark that share runs between rankings. Clouds cross this boundary in the caller's frame
and units (``units``); inside, everything is metres in a frame centred at the cloud's centroid,
which is the frame the networks were trained in.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .classifier.weights import TrainedClassifier
from .classifier.weights import load_weights as load_classifier
from .contact.proposer import propose_contacts
from .cvae.network import ContactCVAE
from .cvae.weights import load_weights as load_cvae
from .dcog.config import DCoGConfig
from .dcog.grasp import GraspResult, generate_grasp
from .dcog.inputs import validate_cloud
from .dcog.object_size import object_size, size_notes
from .dcog.optimizer import Progress
from .dcog.scene import Scene
from .errors import InputError
from .geometry.outliers import outlier_mask
from .hand.asset import HandAsset
from .hand.layer import HandLayer
from .hand.regions import hand_regions
from .hand.topology import FINGERS
from .ranking import DEFAULT_ANSWER, DEFAULT_RULE, best_of, candidate_probabilities, choose_answer
from .result import Grasp, RankedCandidate
from .weights import WeightsInfo, describe_weights, resolve_weights

MAP_SOURCES = ("cvae", "geometric")
MAX_MAP_SAMPLES = 32
ALL_FINGERS = (1.0, 1.0, 1.0, 1.0, 1.0)


@dataclass
class ContactMaps:
    """labels: (S, N) int64, 0 none, 1 thumb .. 5 pinky, one row per sample z; source: 'cvae' or
    'geometric'; seed: the seed the samples came from."""

    labels: np.ndarray
    source: str
    seed: int
    notes: list[str] = field(default_factory=list)


def kept_points(points: np.ndarray, units: str, remove_outliers: bool = True) -> tuple[np.ndarray, list[str]]:
    """(N,) bool, the points a cloud is grasped on (all but its statistical outliers, or all), and a
    note when some are dropped. Raises the cloud checks' InputError first."""
    validate_cloud(points, units)
    p = np.asarray(points, dtype=np.float64)
    if not remove_outliers:
        return np.ones(len(p), dtype=bool), []
    out = outlier_mask(p)
    if not out.any():
        return ~out, []
    return ~out, [f"{int(out.sum())} of {len(p)} points were dropped as outliers (far from every other point)"]


def _spread(labels: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """(S, K) labels of the kept points -> (S, N) over every input point, 0 at the dropped ones."""
    if kept.all():
        return labels
    full = np.zeros((*labels.shape[:-1], len(kept)), dtype=labels.dtype)
    full[..., kept] = labels
    return full


def fingers_present(labels: np.ndarray) -> tuple[bool, ...]:
    counts = np.bincount(np.asarray(labels, dtype=np.int64), minlength=6)
    return tuple(bool(counts[c] > 0) for c in range(1, 6))


def weights_for_map(labels: np.ndarray, finger_weights: tuple[float, ...]) -> tuple[tuple[float, ...], list[str]]:
    """A predicted map decides which fingers take part: a finger it gives no points gets weight 0."""
    present = fingers_present(labels)
    w = tuple(float(x) if p else 0.0 for x, p in zip(finger_weights, present, strict=True))
    dropped = [f for f, x, p in zip(FINGERS, finger_weights, present, strict=True) if x > 0 and not p]
    notes = [f"the contact map gives no points to {', '.join(dropped)}: weight 0"] if dropped else []
    return w, notes


class GraspPipeline:
    """asset: the hand; cvae / classifier: trained parts (None: geometric maps / no E_net);
    device, dtype: where and in what precision the hand and networks run."""

    def __init__(
        self,
        asset: HandAsset,
        cvae: ContactCVAE | None = None,
        classifier: TrainedClassifier | None = None,
        device: str = "cpu",
        dtype: torch.dtype = torch.float32,
    ):
        self.asset = asset
        self.device = device
        self.layer = HandLayer(asset, dtype=dtype).to(device)
        self.regions = hand_regions(asset)
        self.cvae = None if cvae is None else cvae.to(device).eval()
        self.notes: list[str] = []
        self.classifier = classifier
        if classifier is not None and classifier.hand_model.get("hash") != asset.hash:
            # Its input is a fixed set of hand vertex ids: meaningless on another mesh.
            self.notes.append(
                f"E_net is off: the classifier was trained for hand {classifier.hand_model.get('name')!r} "
                f"({classifier.hand_model.get('hash')}), this is {asset.name!r} ({asset.hash})"
            )
            self.classifier = None
        if self.classifier is not None:
            self.classifier.model.to(device)
        #: What :meth:`from_weights` loaded (empty for a pipeline built from modules).
        self.weights: list[WeightsInfo] = []

    @classmethod
    def from_weights(
        cls,
        hand: HandAsset,
        cvae: str | Path | None = "shipped",
        classifier: str | Path | None = "shipped",
        device: str = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> GraspPipeline:
        """The pipeline of a hand and two weights files, each 'shipped' (this package's), a path,
        or 'none' / None (geometric maps; no classifier). Raises the loaders' InputError for a
        missing or bad file."""
        loaded: dict[str, object] = {}
        weights = []
        for part, spec, load in (("cvae", cvae, load_cvae), ("classifier", classifier, load_classifier)):
            path = resolve_weights(None if spec is None else str(spec), part)
            if path is None:
                continue
            loaded[part] = load(path, device)
            module = loaded[part] if part == "cvae" else loaded[part].model
            weights.append(describe_weights(part, str(spec), path, module))
        pipe = cls(hand, loaded.get("cvae"), loaded.get("classifier"), device=device, dtype=dtype)
        pipe.weights = weights
        return pipe

    def contact_maps(
        self,
        points: np.ndarray,
        units: str = "m",
        n_samples: int = 1,
        seed: int = 0,
        source: str = "cvae",
        finger_weights: tuple[float, ...] = ALL_FINGERS,
        temperature: float = 1.0,
        remove_outliers: bool = True,
        camera=None,
    ) -> ContactMaps:
        """Per-fingertip contact maps for a cloud (N, 3) in ``units``: ``n_samples`` draws of
        z ~ N(0, temperature² I). Every finger with a non-zero weight (thumb..pinky) gets points in
        every map, the others none. Outliers (:mod:`model.geometry.outliers`) are left out unless
        ``remove_outliers`` is False; they get label 0 and a note says how many. camera: (3,) where
        a one-sided cloud was seen from (its frame and units): the maps are drawn on the cloud with
        its guessed back (:meth:`model.dcog.scene.Scene.completed`) and returned for its points."""
        if source not in MAP_SOURCES:
            raise InputError(f"map source must be one of {MAP_SOURCES}, got {source!r}", "source")
        if not 1 <= n_samples <= MAX_MAP_SAMPLES:
            raise InputError(f"n_samples must be in 1..{MAX_MAP_SAMPLES}, got {n_samples}", "n_samples")
        if len(finger_weights) != 5 or not all(np.isfinite(w) and w >= 0 for w in finger_weights):
            raise InputError(
                f"finger_weights needs 5 finite values >= 0, got {tuple(finger_weights)}", "finger_weights"
            )
        if not (np.isfinite(temperature) and temperature >= 0):
            raise InputError(f"temperature must be finite and >= 0, got {temperature}", "temperature")
        if not any(w > 0 for w in finger_weights):
            raise InputError("finger_weights are all 0: no finger would touch the object", "finger_weights")
        kept, notes = kept_points(points, units, remove_outliers)
        seen = np.asarray(points, dtype=np.float64)[kept]
        shown, _ = Scene.of(camera=camera).completed(seen)
        pts, _ = validate_cloud(shown, units)
        notes += size_notes(object_size(pts))
        if source == "geometric" or self.cvae is None:
            notes += [] if source == "geometric" else ["no CVAE loaded: geometric contact proposer"]
            labels = np.stack([propose_contacts(pts, seed=seed + s) for s in range(n_samples)])
            for c, w in enumerate(finger_weights, start=1):
                if w <= 0:
                    labels[labels == c] = 0
            return ContactMaps(_spread(labels[:, : len(seen)], kept), "geometric", seed, notes)
        dtype = next(self.cvae.parameters()).dtype
        xyz = torch.as_tensor(pts, dtype=dtype, device=self.device)
        g = torch.Generator(device=self.device).manual_seed(seed)
        labels = self.cvae.sample(xyz, n_samples, generator=g, finger_weights=finger_weights, temperature=temperature)
        labels = labels.cpu().numpy()
        return ContactMaps(_spread(labels[:, : len(seen)].astype(np.int64), kept), "cvae", seed, notes)

    def run(
        self,
        points: np.ndarray,
        units: str = "m",
        config: DCoGConfig | None = None,
        contact_map: np.ndarray | None = None,
        source: str = "cvae",
        use_net: bool = True,
        progress: Progress | None = None,
        answer: str = DEFAULT_ANSWER,
        scene: Scene | None = None,
        remove_outliers: bool = True,
    ) -> GraspResult:
        """One DCoG run: the given map, or one sampled from ``source`` with ``config.seed`` that gives
        every finger with a non-zero weight its points; E_net when a classifier for this hand is
        loaded and ``use_net``; the answer among DCoG's candidates chosen by ``answer``
        (:func:`model.ranking.choose_answer`: "hold", the classifier's hold head, or "dcog");
        scene: a support plane and camera in the points' frame and units (E_scene), or None; with a
        camera the cloud is taken as what it saw, and its mirror image through the silhouette's
        rim is added as the unseen back (:meth:`model.dcog.scene.Scene.completed`) for the map
        and DCoG. Statistical outliers are left out unless ``remove_outliers`` is False. The map
        in the result keeps one label per input point (0 at outliers); ``result.cloud`` is what
        DCoG ran on when that is not the input."""
        config = config or DCoGConfig()
        notes = list(self.notes)
        kept, clean_notes = kept_points(points, units, remove_outliers)
        notes += clean_notes
        scene = scene or Scene()
        pts, scene = scene.completed(np.asarray(points, dtype=np.float64)[kept])
        if scene.seen is not None:
            notes.append(f"the camera saw one side: {len(scene.seen)} mirrored points stand in for the unseen back")
        if contact_map is None:
            maps = self.contact_maps(pts, units, 1, config.seed, source, config.finger_weights, 1.0, False)
            labels, map_source = maps.labels[0], maps.source
            notes += maps.notes
        else:
            map_source = "given"
            given = np.asarray(contact_map)
            if given.ndim != 1 or len(given) != len(kept):
                raise InputError(
                    f"contact_map has {len(given)} labels but the cloud has {len(kept)} points", "contact_map"
                )
            labels = np.concatenate([given[kept], np.zeros(len(pts) - int(kept.sum()), dtype=given.dtype)])
        net = None
        if use_net and self.classifier is not None and config.weights.net > 0:
            net = self.classifier.energy(len(labels), seed=config.seed)
        res = generate_grasp(
            self.layer,
            self.regions,
            pts,
            labels,
            config=config,
            units=units,
            net_energy=net,
            progress=progress,
            scene=scene,
        )
        res, answer_notes = self.answer(res, answer, pts, config.seed)
        notes += answer_notes
        res.contact_source = map_source
        if not kept.all() or len(pts) > len(kept):
            res.contact_map = _spread(res.contact_map[: int(kept.sum())], kept)
            res.kept, res.cloud = kept, pts
        if use_net and config.weights.net > 0 and net is None and self.classifier is None and not self.notes:
            notes.append("E_net is off: no classifier loaded")
        res.notes = list(dict.fromkeys(notes + res.notes))  # the size notes come from both steps
        return res

    def answer(self, run: GraspResult, rule: str, points: np.ndarray, seed: int = 0) -> tuple[GraspResult, list[str]]:
        """The run with its candidates in ``rule``'s order, with this pipeline's classifier
        (:func:`model.ranking.choose_answer`) -> (run, notes). points: (N, 3), the run's frame
        and units."""
        return choose_answer(run, rule, self.classifier, points, seed)

    def grasp(
        self,
        points: np.ndarray,
        units: str = "m",
        config: DCoGConfig | None = None,
        n_samples: int = 1,
        contact_map: np.ndarray | None = None,
        source: str = "cvae",
        progress: Progress | None = None,
        answer: str = DEFAULT_ANSWER,
        rank: str = DEFAULT_RULE,
        scene: Scene | None = None,
        remove_outliers: bool = True,
    ) -> Grasp:
        """Grasps of ``n_samples`` contact maps (the given one each time, or draws from ``source``,
        sample s with seed ``config.seed + s`` for its map and its DCoG run), pooled into one
        ranked :class:`~model.result.Grasp`; ``answer`` chooses within each run
        (:meth:`run`), ``rank`` among the runs (:meth:`pool`); scene and remove_outliers as in
        :meth:`run`. points: (N, 3) in ``units``.
        progress(done, total) counts DCoG iterations over all samples."""
        config = config or DCoGConfig()
        if not 1 <= n_samples <= MAX_MAP_SAMPLES:
            raise InputError(f"n_samples must be in 1..{MAX_MAP_SAMPLES}, got {n_samples}", "n_samples")
        t0 = time.perf_counter()
        runs = []
        for s in range(n_samples):

            def step(i: int, n: int, s: int = s) -> None:
                if progress is not None:
                    progress(s * n + i, n_samples * n)

            cfg = config.with_(seed=config.seed + s)
            runs.append(
                self.run(
                    points,
                    units,
                    cfg,
                    contact_map,
                    source,
                    progress=step,
                    answer=answer,
                    scene=scene,
                    remove_outliers=remove_outliers,
                )
            )
        return self.pool(runs, points, rank, config.pen_threshold, config.seed, started=t0)

    def pool(
        self,
        runs: Sequence[GraspResult],
        points: np.ndarray,
        rank: str = DEFAULT_RULE,
        pen_threshold: float = 0.0,
        seed: int = 0,
        started: float | None = None,
    ) -> Grasp:
        """The runs' candidates in one list: the runs ranked by ``rank``
        (:func:`model.ranking.best_of`), then each run's candidates in its own order, with the
        classifier's p(good) and p(holds) of every candidate. points: (N, 3) the cloud the runs
        were grasped on, in their frame and units; started: ``time.perf_counter()`` when the work
        began (for ``timings["total_s"]``; default: now)."""
        t0 = time.perf_counter() if started is None else started
        if runs[0].cloud is not None:  # the runs were grasped on the cloud cleaned or completed
            points = runs[0].cloud
        order, notes = best_of(runs, rank, self.classifier, points, pen_threshold, seed)
        probs = [self._probabilities(points, r, "success", seed) for r in runs]
        holds = [self._probabilities(points, r, "hold", seed) for r in runs]
        pooled = [(int(s), *x) for s in order for x in zip(runs[s].candidates, probs[s], holds[s], strict=True)]
        candidates = [RankedCandidate(rank, s, c, p, h) for rank, (s, c, p, h) in enumerate(pooled)]
        for s, r in enumerate(runs):
            notes += [f"sample {s}: {n}" if len(runs) > 1 else n for n in r.notes]
        best = candidates[0]
        return Grasp(
            hand_model=dict(runs[best.sample].hand_model),
            units=runs[best.sample].units,
            candidates=candidates,
            runs=list(runs),
            joints=self.joints(best.candidate.mano) / runs[best.sample].frame.scale,
            timings={"total_s": time.perf_counter() - t0, "optimize_s": sum(r.timings["optimize_s"] for r in runs)},
            notes=notes,
        )

    def joints(self, mano) -> np.ndarray:
        """mano: :class:`~model.dcog.grasp.ManoParams` -> (21, 3) float64 metres: the 16 MANO
        joints then the 5 fingertips."""
        with torch.no_grad():
            out = self.layer(
                global_orient=torch.as_tensor(mano.global_orient)[None],
                hand_pose=torch.as_tensor(mano.hand_pose)[None],
                betas=torch.as_tensor(mano.betas)[None],
                transl=torch.as_tensor(mano.transl)[None],
                return_normals=False,
            )
        return out.keypoints[0].cpu().numpy().astype(np.float64)

    def _probabilities(self, points: np.ndarray, run: GraspResult, head: str, seed: int) -> list[float | None]:
        clf = self.classifier
        if clf is None or (head == "hold" and not clf.model.cfg.hold_head):
            return [None] * len(run.candidates)
        return candidate_probabilities(clf, points, run, seed, head).tolist()
