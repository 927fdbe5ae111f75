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
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from .classifier.weights import TrainedClassifier
from .classifier.weights import load_weights as load_classifier
from .cloud_options import CloudOptions
from .completion.shape_prior import DEFAULT_SHAPE_PRIOR, with_shape_prior
from .completion.weights import LearnedCompletion
from .contact.annotate import scaled_k
from .contact.proposer import PATCH_PER_3000, propose_contacts
from .contact.regions import AVOID_CLEARANCE_M, PointRegion, allowed_points, avoid_mask, contact_mask
from .cvae.network import ContactCVAE
from .cvae.weights import load_weights as load_cvae
from .dcog.config import DCoGConfig
from .dcog.generate import DCoGRun, generate_grasp
from .dcog.inputs import kept_points, unit_scale, validate_cloud
from .dcog.object_size import object_size, size_notes
from .dcog.occlusion import BackGuess
from .dcog.optimizer import Progress
from .dcog.scene import Scene
from .errors import InputError
from .evaluation.diversity import cluster_diversity, tip_spread
from .hand.asset import HandAsset
from .hand.layer import HandLayer
from .hand.mirror import SIDES, mirror_asset, mirror_points
from .hand.regions import hand_regions
from .hand.topology import FINGERS
from .map_choice import resolve_source
from .ranking import (
    DEFAULT_ANSWER,
    DEFAULT_RULE,
    MAX_GRASPS,
    MIN_DISTINCT_M,
    best_of,
    candidate_probabilities,
    choose_answer,
    distinct_grasps,
    maps_at_most,
    second_map_order,
    wants_second_map,
)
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


def _spread(labels: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """(S, K) labels of the kept points -> (S, N) over every input point, 0 at the dropped ones."""
    if kept.all():
        return labels
    full = np.zeros((*labels.shape[:-1], len(kept)), dtype=labels.dtype)
    full[..., kept] = labels
    return full


def _on_cloud(region: PointRegion | None, inside: np.ndarray | None, kept: np.ndarray, cloud: np.ndarray):
    """A region's (N,) mask over the input, carried onto the cloud DCoG runs on: the kept points
    then any guessed back. A mask names input points only; a box or sphere also takes the back's."""
    if region is None:
        return None
    if region.kind == "mask":
        return np.concatenate([inside[kept], np.zeros(len(cloud) - int(kept.sum()), dtype=bool)])
    return region.select(cloud)


@dataclass(frozen=True)
class _Prepared:
    """A cloud as maps and DCoG read it. kept: (N,) bool, the input points grasped on (outliers
    out); points: (M, 3) the kept points, then a camera view's guessed back (caller units);
    scene: the caller's scene, completed when it has a camera; contact / avoid: (M,) bool masks of
    the regions on ``points``, or None; notes: what was done to the input."""

    kept: np.ndarray
    points: np.ndarray
    scene: Scene
    contact: np.ndarray | None
    avoid: np.ndarray | None
    notes: list[str]


def _violates_avoid(c, scale: float) -> bool:
    """c: a GraspCandidate (caller units, ``scale`` metres each); True when it comes closer than
    AVOID_CLEARANCE_M to its avoid region."""
    return c.avoid_clearance is not None and c.avoid_clearance * scale < AVOID_CLEARANCE_M


def _clear_of_avoid_first(res: DCoGRun) -> tuple[DCoGRun, list[str]]:
    """The run with candidates that keep clear of the avoid region ahead of those that do not,
    each group in its order; a note when none keeps clear."""
    bad = [_violates_avoid(c, res.frame.scale) for c in res.candidates]
    order = [i for i, b in enumerate(bad) if not b] + [i for i, b in enumerate(bad) if b]
    cands = [replace(res.candidates[i], rank=r) for r, i in enumerate(order)]
    notes = []
    if all(bad):
        mm = res.candidates[0].avoid_clearance * res.frame.scale * 1e3
        notes.append(
            f"no candidate kept {AVOID_CLEARANCE_M * 1e3:.0f} mm from avoid_region: the answer comes {mm:.1f} mm"
        )
    return replace(res, candidates=cands), notes


def _given_map(contact_map, kept: np.ndarray, num_points: int) -> np.ndarray:
    """A caller's map (N,) over the input -> (num_points,) over the cloud DCoG runs on: the kept
    points' labels, then 0 on any guessed back. InputError when it has the wrong length."""
    given = np.asarray(contact_map)
    if given.ndim != 1 or len(given) != len(kept):
        raise InputError(f"contact_map has {len(given)} labels but the cloud has {len(kept)} points", "contact_map")
    return np.concatenate([given[kept], np.zeros(num_points - int(kept.sum()), dtype=given.dtype)])


def _check_map_options(finger_weights: tuple[float, ...], temperature: float) -> None:
    if len(finger_weights) != 5 or not all(np.isfinite(w) and w >= 0 for w in finger_weights):
        raise InputError(f"finger_weights needs 5 finite values >= 0, got {tuple(finger_weights)}", "finger_weights")
    if not (np.isfinite(temperature) and temperature >= 0):
        raise InputError(f"temperature must be finite and >= 0, got {temperature}", "temperature")
    if not any(w > 0 for w in finger_weights):
        raise InputError("finger_weights are all 0: no finger would touch the object", "finger_weights")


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
        left: HandAsset | None = None,
        view_classifier: TrainedClassifier | None = None,
        completion: BackGuess | None = None,
    ):
        if asset.side != "right":
            raise InputError(f"the pipeline's hand must be a right hand, got a {asset.side} one", "hand")
        if left is not None and left.side != "left":
            raise InputError(f"left must be a left hand, got a {left.side} one", "left")
        self.asset = asset
        #: The left hand: a user's, or this right hand mirrored (:mod:`model.hand.mirror`).
        self.left_asset = left if left is not None else mirror_asset(asset)
        self._left_runner: GraspPipeline | None = None if left is not None else self
        self._dtype = dtype
        self.device = device
        self.layer = HandLayer(asset, dtype=dtype).to(device)
        self.regions = hand_regions(asset)
        self.cvae = None if cvae is None else cvae.to(device).eval()
        self.notes: list[str] = []
        self.classifier = self._for_this_hand(classifier, device)
        #: The classifier for one-sided clouds seen from a known camera, or None (the classifier's).
        self.view_classifier = self._for_this_hand(view_classifier, device)
        #: The learned guess of a camera view's unseen back, or None (the rim-sphere guess).
        self.completion = completion
        #: What :meth:`from_weights` loaded (empty for a pipeline built from modules).
        self.weights: list[WeightsInfo] = []

    def _for_this_hand(self, classifier: TrainedClassifier | None, device: str) -> TrainedClassifier | None:
        """The classifier on ``device``, or None (with a note) when it was trained for another hand."""
        if classifier is None:
            return None
        if classifier.hand_model.get("hash") != self.asset.hash:
            # Its input is a fixed set of hand vertex ids: meaningless on another mesh.
            self.notes.append(
                f"E_net is off: the classifier was trained for hand {classifier.hand_model.get('name')!r} "
                f"({classifier.hand_model.get('hash')}), this is {self.asset.name!r} ({self.asset.hash})"
            )
            return None
        classifier.model.to(device)
        return classifier

    def judge(self, camera_view: bool) -> TrainedClassifier | None:
        """The classifier that scores grasps of a cloud: the view classifier for one camera's
        completed view (``camera_view``) when one is loaded, else the classifier."""
        if camera_view and self.view_classifier is not None:
            return self.view_classifier
        return self.classifier

    @classmethod
    def from_weights(
        cls,
        hand: HandAsset,
        cvae: str | Path | None = "shipped",
        classifier: str | Path | None = "shipped",
        device: str = "cpu",
        dtype: torch.dtype = torch.float32,
        left: HandAsset | None = None,
        view_classifier: str | Path | None = "shipped",
        completion: str | Path | None = "shipped",
        shape_prior: str = DEFAULT_SHAPE_PRIOR,
    ) -> GraspPipeline:
        """The pipeline of a hand and its weights files, each 'shipped' (this package's), a path, or
        'none' / None: cvae (None: geometric maps), classifier (None: no E_net, DCoG's answers),
        view_classifier (scores of one-sided clouds seen from a known camera; None, or 'shipped'
        where none is shipped: the classifier's), completion (the guess of such a cloud's unseen
        back; None, or 'shipped' where none is shipped: the rim-sphere guess); left: a left hand of
        its own (a user's MANO_LEFT.pkl), or None for ``hand`` mirrored; shape_prior: 'rays', a
        sphere, cylinder or box fitted to such a cloud stands in for its back where one explains it
        (the rays' exits from it), the completion elsewhere, and the hand keeps out of all of it
        (:mod:`model.completion.shape_prior`); 'off': the completion alone. Raises the loaders'
        InputError for a missing or bad file or shape_prior."""
        loaded: dict[str, object] = {}
        weights = []
        parts = (
            ("cvae", cvae, load_cvae),
            ("classifier", classifier, load_classifier),
            ("completion", completion, LearnedCompletion.load),
        )
        if classifier is not None and classifier != "none":
            parts += (("classifier_view", view_classifier, load_classifier),)
        for part, spec, load in parts:
            path = resolve_weights(None if spec is None else str(spec), part)
            if path is None:
                continue
            loaded[part] = load(path, device)
            module = loaded[part].model if part.startswith(("classifier", "completion")) else loaded[part]
            weights.append(describe_weights(part, str(spec), path, module))
        pipe = cls(
            hand,
            loaded.get("cvae"),
            loaded.get("classifier"),
            device=device,
            dtype=dtype,
            left=left,
            view_classifier=loaded.get("classifier_view"),
            completion=with_shape_prior(loaded.get("completion"), shape_prior),
        )
        pipe.weights = weights
        return pipe

    def hand(self, side: str = "right") -> HandAsset:
        """The hand of that side ('right' or 'left')."""
        if side not in SIDES:
            raise InputError(f"hand must be one of {SIDES}, got {side!r}", "hand")
        return self.asset if side == "right" else self.left_asset

    def _mirror_runner(self) -> GraspPipeline:
        """The right-hand pipeline whose grasps, mirrored, are the left hand's: this one for a left
        hand that is this right one mirrored, else one over the left hand's mirror image."""
        if self._left_runner is None:
            self._left_runner = GraspPipeline(
                mirror_asset(self.left_asset),
                self.cvae,
                self.classifier,
                device=self.device,
                dtype=self._dtype,
                view_classifier=self.view_classifier,
                completion=self.completion,
            )
        return self._left_runner

    def contact_maps(
        self,
        points: np.ndarray,
        units: str = "m",
        n_samples: int = 1,
        seed: int = 0,
        source: str = "cvae",
        finger_weights: tuple[float, ...] = ALL_FINGERS,
        temperature: float = 1.0,
        hand: str = "right",
        cloud: CloudOptions | None = None,
    ) -> ContactMaps:
        """Per-fingertip contact maps for a cloud (N, 3) in ``units``: ``n_samples`` draws of
        z ~ N(0, temperature² I). Every finger with a non-zero weight (thumb..pinky) gets points in
        every map, the others none. cloud (:class:`~model.cloud_options.CloudOptions`): outliers
        are left out unless told otherwise, with label 0 and a note saying how many; with a camera
        the maps are drawn on the cloud with its guessed back
        (:meth:`model.dcog.scene.Scene.completed`) and returned for its points; fingers get points
        inside the contact region and outside the avoid region only. hand 'left': the maps of the
        mirrored cloud (the CVAE learnt right hands), which are the left hand's point for point."""
        if hand not in SIDES:
            raise InputError(f"hand must be one of {SIDES}, got {hand!r}", "hand")
        if source not in MAP_SOURCES:
            raise InputError(f"map source must be one of {MAP_SOURCES}, got {source!r}", "source")
        if not 1 <= n_samples <= MAX_MAP_SAMPLES:
            raise InputError(f"n_samples must be in 1..{MAX_MAP_SAMPLES}, got {n_samples}", "n_samples")
        _check_map_options(finger_weights, temperature)
        validate_cloud(points, units)  # before mirroring, so that a bad cloud is an InputError
        p, cloud = np.asarray(points, dtype=np.float64), cloud or CloudOptions()
        if hand == "left":
            p, cloud = mirror_points(p), cloud.mirrored()
        prep = self._prepare(p, units, cloud, announce=False)
        allowed = allowed_points(prep.contact, prep.avoid, prep.points, unit_scale(units))
        labels, used, more = self._draw(
            prep.points, units, n_samples, seed, source, finger_weights, temperature, allowed
        )
        return ContactMaps(_spread(labels[:, : int(prep.kept.sum())], prep.kept), used, seed, prep.notes + more)

    def _prepare(self, points: np.ndarray, units: str, cloud: CloudOptions, announce: bool = True) -> _Prepared:
        """The cloud (N, 3) in ``units`` as maps and DCoG read it: outliers out (unless
        ``cloud.remove_outliers`` is False), a camera view's guessed back added, the regions
        carried onto the result. announce: note the guessed back (a grasp's notes say it)."""
        kept, notes = kept_points(points, units, cloud.remove_outliers)
        p = np.asarray(points, dtype=np.float64)
        c_in, a_in = contact_mask(cloud.contact_region, p, kept), avoid_mask(cloud.avoid_region, p, kept)
        pts, scene = (cloud.scene or Scene()).completed(p[kept], unit_scale(units), self.completion)
        if announce and scene.seen is not None:
            notes.append(
                f"the camera saw one side: {len(scene.back)} points on a guessed far side stand in for the unseen back"
            )
            describe = getattr(self.completion, "describe", None)
            if describe is not None:
                notes.append(describe(scene.seen, scene.camera, unit_scale(units)))
        contact = _on_cloud(cloud.contact_region, c_in, kept, pts)
        avoid = _on_cloud(cloud.avoid_region, a_in, kept, pts)
        return _Prepared(kept, pts, scene, contact, avoid, notes)

    def _draw(
        self,
        cloud: np.ndarray,
        units: str,
        n_samples: int,
        seed: int,
        source: str,
        finger_weights: tuple[float, ...],
        temperature: float,
        allowed: np.ndarray | None,
    ) -> tuple[np.ndarray, str, list[str]]:
        """Maps on the cloud as DCoG gets it (cleaned, completed; (M, 3) in ``units``) -> ((S, M)
        labels, the source used, notes); allowed: (M,) the points fingers may get, or None. A
        view's cloud holds its guessed back, and the map reads it, so fingers may go there: a hand
        that closes round an object needs contacts on its far side, which the camera did not see."""
        net = self.cvae
        pts, _ = validate_cloud(cloud, units)
        notes = size_notes(object_size(pts))
        if source == "geometric" or net is None:
            notes += [] if source == "geometric" else ["no CVAE loaded: geometric contact proposer"]
            ids = np.arange(len(pts)) if allowed is None else np.flatnonzero(allowed)
            labels = np.zeros((n_samples, len(pts)), dtype=np.int64)
            # A region's patches are as large as the whole cloud's would be, up to a tenth of it.
            k = None if allowed is None else min(scaled_k(len(pts), PATCH_PER_3000), max(1, len(ids) // 10))
            for s in range(n_samples):
                labels[s, ids] = propose_contacts(pts[ids], seed=seed + s, patch_k=k)
            for c, w in enumerate(finger_weights, start=1):
                if w <= 0:
                    labels[labels == c] = 0
            return labels, "geometric", notes
        dtype = next(net.parameters()).dtype
        xyz = torch.as_tensor(pts, dtype=dtype, device=self.device)
        g = torch.Generator(device=self.device).manual_seed(seed)
        labels = net.sample(
            xyz, n_samples, generator=g, finger_weights=finger_weights, temperature=temperature, allowed=allowed
        )
        return labels.cpu().numpy().astype(np.int64), "cvae", notes

    def run(
        self,
        points: np.ndarray,
        units: str = "m",
        config: DCoGConfig | None = None,
        contact_map: np.ndarray | None = None,
        source: str = "auto",
        use_net: bool = True,
        progress: Progress | None = None,
        answer: str = DEFAULT_ANSWER,
        cloud: CloudOptions | None = None,
    ) -> DCoGRun:
        """One DCoG run of the right hand: the given map, or one sampled from ``source`` ('cvae',
        'geometric', or 'auto': the default for the kind of input, :mod:`model.map_choice`) with
        ``config.seed`` that gives every finger with a non-zero weight its points; E_net when a
        classifier for this hand is loaded and ``use_net``; the answer among DCoG's candidates
        chosen by ``answer`` (:func:`model.ranking.choose_answer`: "hold", the classifier's hold
        head, or "dcog"). cloud (:class:`~model.cloud_options.CloudOptions`): with a camera the
        cloud is taken as what it saw, and each point moved along its ray to where the ray is
        guessed to leave the object is added as the unseen back
        (:meth:`model.dcog.scene.Scene.completed`) for the map and DCoG, which may put fingers
        on it; a support plane and an avoid region enter E_scene; a drawn map gives fingers points
        inside the contact region only and none inside the avoid region. The map in the result
        keeps one label per input point (0 at outliers); ``result.cloud`` is what DCoG ran on when
        that is not the input."""
        config = config or DCoGConfig()
        prep = self._prepare(points, units, cloud or CloudOptions())
        notes = list(self.notes) + prep.notes
        pts, scene, kept = prep.points, prep.scene, prep.kept
        if prep.avoid is not None:
            scene = replace(scene, avoid=pts[prep.avoid])
        if contact_map is None:
            source, chosen = resolve_source(source, scene.camera is not None, scene.support_plane is not None)
            allowed = allowed_points(prep.contact, prep.avoid, pts, unit_scale(units))
            draws, map_source, more = self._draw(
                pts, units, 1, config.seed, source, config.finger_weights, 1.0, allowed
            )
            labels = draws[0]
            notes += chosen + more
        else:
            map_source, labels = "given", _given_map(contact_map, kept, len(pts))
        net = None
        judge = self.judge(scene.seen is not None)
        if use_net and judge is not None and config.weights.net > 0:
            net = judge.energy(len(labels), seed=config.seed)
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
        res = replace(res, seen=None if scene.seen is None else len(scene.seen))
        res, answer_notes = self.answer(res, answer, pts, config.seed)
        notes += answer_notes
        if scene.avoid is not None:
            res, avoid_notes = _clear_of_avoid_first(res)
            notes += avoid_notes
        if not kept.all() or len(pts) > len(kept):
            spread = _spread(res.contact_map[: int(kept.sum())], kept)
            res = replace(res, cloud_map=res.contact_map, contact_map=spread, kept=kept, cloud=pts)
        if use_net and config.weights.net > 0 and net is None and self.classifier is None and not self.notes:
            notes.append("E_net is off: no classifier loaded")
        # The size notes come from both steps.
        return replace(res, contact_source=map_source, notes=list(dict.fromkeys(notes + res.notes)))

    def answer(self, run: DCoGRun, rule: str, points: np.ndarray, seed: int = 0) -> tuple[DCoGRun, list[str]]:
        """The run with its candidates in ``rule``'s order, with this pipeline's classifier
        (:func:`model.ranking.choose_answer`) -> (run, notes). points: (N, 3), the run's frame
        and units: the caller's cloud, read as the run's own (``run.cloud``) where DCoG ran on
        it cleaned or completed; a camera view's run is scored by :meth:`judge`'s classifier.
        The most likely natural survivor answers (the run posed this pipeline's right hand)."""
        cloud = points if run.cloud is None else run.cloud
        return choose_answer(run, rule, self.judge(run.seen is not None), cloud, seed, (self.asset, self.regions))

    def grasp(
        self,
        points: np.ndarray,
        units: str = "m",
        config: DCoGConfig | None = None,
        n_samples: int = 1,
        contact_map: np.ndarray | None = None,
        source: str = "auto",
        progress: Progress | None = None,
        answer: str = DEFAULT_ANSWER,
        rank: str = DEFAULT_RULE,
        hand: str = "right",
        n_grasps: int = 1,
        cloud: CloudOptions | None = None,
    ) -> Grasp:
        """Grasps of ``n_samples`` contact maps (the given one each time, or draws from ``source``,
        sample s with seed ``config.seed + s`` for its map and its DCoG run), pooled into one
        ranked :class:`~model.result.Grasp`; ``answer`` chooses within each run
        (:meth:`run`), ``rank`` among the runs (:meth:`pool`); ``cloud`` as in :meth:`run`.
        points: (N, 3) in ``units``. hand: 'right', or 'left' for
        the right hand's grasps of the cloud mirrored through x = 0, mirrored back
        (:mod:`model.hand.mirror`): MANO parameters in the left hand's convention. n_grasps: how
        many distinct grasps ``selected`` names (:meth:`pool`). With one drawn map of a whole
        cloud answered by the hold rule (a classifier with a hold head judging), where the answer
        is not natural (:func:`model.ranking.wants_second_map`), the map of sample 1 is drawn and
        grasped too, and its natural answer, if it has one, answers (``runs`` then holds both,
        and a note says so).
        progress(done, total) counts DCoG iterations over all samples; where a second map may be
        drawn (:func:`model.ranking.maps_at_most`), total counts it from the start, and the work
        may end at half of it."""
        if hand not in SIDES:
            raise InputError(f"hand must be one of {SIDES}, got {hand!r}", "hand")
        if hand == "left":
            g = self._mirror_runner().grasp(
                mirror_points(np.asarray(points, dtype=np.float64)),
                units=units,
                config=config,
                n_samples=n_samples,
                contact_map=contact_map,
                source=source,
                progress=progress,
                answer=answer,
                rank=rank,
                n_grasps=n_grasps,
                cloud=(cloud or CloudOptions()).mirrored(),
            )
            notes = ["left hand: the right hand's grasp of the cloud mirrored in x, mirrored back"]
            notes += list(self.left_asset.meta.get("notes", []))
            out = g.mirrored(self.left_asset.identity())
            return replace(out, notes=notes + out.notes)
        config = config or DCoGConfig()
        if not 1 <= n_samples <= MAX_MAP_SAMPLES:
            raise InputError(f"n_samples must be in 1..{MAX_MAP_SAMPLES}, got {n_samples}", "n_samples")
        t0 = time.perf_counter()

        def sample(s: int, of: int) -> DCoGRun:
            def step(i: int, n: int) -> None:
                if progress is not None:
                    progress(s * n + i, of * n)

            cfg = config.with_(seed=config.seed + s)
            return self.run(points, units, cfg, contact_map, source, progress=step, answer=answer, cloud=cloud)

        camera = cloud is not None and cloud.scene is not None and cloud.scene.camera is not None
        most = maps_at_most(n_samples, contact_map is not None, camera, answer)
        runs = [sample(s, most) for s in range(n_samples)]  # the total counts a second map from the start
        order = None
        if most > n_samples and wants_second_map(runs[0]):
            runs.append(sample(1, 2))
            order = second_map_order(*runs)
        g = self.pool(runs, points, rank, config.pen_threshold, config.seed, started=t0, n_grasps=n_grasps, order=order)
        if order is None:
            return g
        outcome = "its natural grasp answers" if g.best.sample == 1 else "the first answer stands"
        note = f"the first map gave no natural grasp, so a second map was drawn (seed + 1): {outcome}"
        return replace(g, notes=[note] + g.notes)

    def pool(
        self,
        runs: Sequence[DCoGRun],
        points: np.ndarray,
        rank: str = DEFAULT_RULE,
        pen_threshold: float = 0.0,
        seed: int = 0,
        started: float | None = None,
        n_grasps: int = 1,
        order: Sequence[int] | None = None,
    ) -> Grasp:
        """The runs' candidates in one list: the runs ranked by ``rank``
        (:func:`model.ranking.best_of`), then each run's candidates in its own order, with the
        classifier's p(good) and p(holds) of every candidate. points: (N, 3) the cloud the runs
        were grasped on, in their frame and units; started: ``time.perf_counter()`` when the work
        began (for ``timings["total_s"]``; default: now); n_grasps: up to this many grasps whose
        fingertips lie MIN_DISTINCT_M apart on average are named in ``selected``, best first by
        the classifier's hold (else success) probability (:func:`model.ranking.distinct_grasps`),
        with their diversity. order: the runs' order, given (a retried single-map request's,
        :func:`model.ranking.second_map_order`) instead of ranked by ``rank``."""
        if not 1 <= n_grasps <= MAX_GRASPS:
            raise InputError(f"n_grasps must be in 1..{MAX_GRASPS}, got {n_grasps}", "n_grasps")
        t0 = time.perf_counter() if started is None else started
        if runs[0].cloud is not None:  # the runs were grasped on the cloud cleaned or completed
            points = runs[0].cloud
        retried, notes = order is not None, []
        if order is None:
            order, notes = best_of(runs, rank, self.judge(runs[0].seen is not None), points, pen_threshold, seed)
        # A run whose answer goes into the avoid region ranks after those whose answers keep clear.
        order = sorted(order, key=lambda s: _violates_avoid(runs[s].best, runs[s].frame.scale))
        probs = [self._probabilities(points, r, "success", seed) for r in runs]
        holds = [self._probabilities(points, r, "hold", seed) for r in runs]
        pooled = [(int(s), *x) for s in order for x in zip(runs[s].candidates, probs[s], holds[s], strict=True)]
        candidates = [RankedCandidate(rank, s, c, p, h) for rank, (s, c, p, h) in enumerate(pooled)]
        for s, r in enumerate(runs):  # a retried single-map request's notes are one request's
            notes += [f"sample {s}: {n}" if len(runs) > 1 and not retried else n for n in r.notes]
        notes = list(dict.fromkeys(notes))
        best = candidates[0]
        scale = runs[best.sample].frame.scale
        selected, diversity = [0], None
        if n_grasps > 1:
            tips = np.stack([c.vertices[self.asset.tip_vertex_ids] for c in candidates])
            scores = [
                c.hold_probability if c.hold_probability is not None else c.classifier_probability for c in candidates
            ]
            finished = [c.candidate.pruned_at is None for c in candidates]
            selected = distinct_grasps(tips, scores, finished, n_grasps, MIN_DISTINCT_M / scale)
            diversity = self._diversity([candidates[i] for i in selected], tips[selected], scale)
            if len(selected) < n_grasps:
                notes.append(
                    f"{len(selected)} of the {n_grasps} grasps asked for: the other candidates' fingertips lie within "
                    f"{MIN_DISTINCT_M * 100:.0f} cm of theirs on average (more samples give more candidates)"
                )
        return Grasp(
            hand_model=dict(runs[best.sample].hand_model),
            units=runs[best.sample].units,
            candidates=candidates,
            runs=list(runs),
            joints=self.joints(best.candidate.mano) / scale,
            timings={"total_s": time.perf_counter() - t0, "optimize_s": sum(r.timings["optimize_s"] for r in runs)},
            notes=notes,
            selected=selected,
            diversity=diversity,
        )

    def _diversity(self, chosen: list[RankedCandidate], tips: np.ndarray, scale: float) -> dict[str, float] | None:
        """tips: (K, 5, 3) caller units -> tip spread (caller units) and GraspTTA's cluster
        entropy and size over the K grasps' 21 keypoints, with ceil(K / 2) clusters (one cluster
        per grasp would make every set maximal)."""
        if len(chosen) < 2:
            return None
        keypoints = np.stack([self.joints(c.candidate.mano) for c in chosen])
        entropy, size = cluster_diversity(keypoints, k=(len(chosen) + 1) // 2, seed=0)
        return {"tip_spread": tip_spread(tips), "cluster_entropy": entropy, "cluster_size": size}

    def joints(self, mano) -> np.ndarray:
        """mano: :class:`~model.dcog.generate.ManoParams` -> (21, 3) float64 metres: the 16 MANO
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

    def _probabilities(self, points: np.ndarray, run: DCoGRun, head: str, seed: int) -> list[float | None]:
        clf = self.judge(run.seen is not None)
        if clf is None or (head == "hold" and not clf.model.cfg.hold_head):
            return [None] * len(run.candidates)
        return candidate_probabilities(clf, points, run, seed, head).tolist()
