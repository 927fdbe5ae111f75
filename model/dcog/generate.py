"""One call from an object cloud (any frame, m/cm/mm) to ranked MANO-format grasps.

Frames and units of the result: ``vertices`` and ``trajectory`` are in the caller's frame and
units; MANO parameters are metric (the hand model is in metres) in the caller's axes and origin,
so ``HandLayer(global_orient, hand_pose, betas, transl).vertices / scale`` reproduces
``vertices`` (scale: metres per caller unit).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from ..contact.proposer import propose_contacts
from ..hand.layer import HandLayer
from ..hand.mirror import mirror_axis_angle, mirror_points
from ..hand.regions import HandRegions
from ..hand.rigid import rigid_to_mano
from .config import DCoGConfig
from .inputs import ObjectFrame, validate_cloud, validate_contact_map
from .object_size import object_size, size_notes
from .optimizer import NetEnergy, Progress, run_dcog
from .scene import Scene


@dataclass(frozen=True)
class ManoParams:
    """global_orient (3,) axis-angle about the rest root joint; hand_pose (45,) absolute axis-angle
    (flat-hand convention); betas (10,); transl (3,) metres."""

    global_orient: np.ndarray
    hand_pose: np.ndarray
    betas: np.ndarray
    transl: np.ndarray

    def to_dict(self) -> dict[str, list[float]]:
        return {
            k: np.asarray(getattr(self, k)).astype(float).tolist()
            for k in ("global_orient", "hand_pose", "betas", "transl")
        }

    def mirrored(self) -> ManoParams:
        """The same grasp for the hand of the other side, mirrored through x = 0 (:mod:`model.hand.mirror`)."""
        return ManoParams(
            mirror_axis_angle(self.global_orient),
            mirror_axis_angle(self.hand_pose),
            np.array(self.betas, copy=True),
            mirror_points(self.transl),
        )


@dataclass(frozen=True)
class GraspCandidate:
    rank: int
    direction: int
    mano: ManoParams
    vertices: np.ndarray  # (V, 3) caller frame and units
    energies: dict[str, float]
    penetrating_points: int
    tip_distance_mm: dict[str, float]
    #: The iteration successive halving stopped this direction at (None: it ran to the end).
    pruned_at: int | None = None
    #: The lowest vertex's height above the support plane, caller units (None without a plane).
    plane_clearance: float | None = None
    #: The hand's distance to the nearest avoid-region point, caller units (None without one).
    avoid_clearance: float | None = None

    def mirrored(self) -> GraspCandidate:
        """Through x = 0 of the caller's frame, MANO parameters in the other side's convention."""
        return replace(self, mano=self.mano.mirrored(), vertices=mirror_points(self.vertices))


@dataclass(frozen=True)
class DCoGRun:
    """candidates[0] is the answer: chosen by ``answer_rule``, DCoG's own "dcog" (the lowest E_pen
    above the threshold, the paper's rule) unless the pipeline re-ranked them
    (:func:`model.ranking.choose_answer`).

    trajectories: (T, B, V, 3) every initial direction's hand every ``trajectory_every``
    iterations, caller frame and units (None when not asked for)."""

    hand_model: dict[str, str]
    units: str
    contact_map: np.ndarray
    contact_source: str
    candidates: list[GraspCandidate]
    timings: dict[str, float]
    frame: ObjectFrame
    trajectories: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)
    #: The per-finger weights DCoG ran with (thumb .. pinky).
    finger_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0)
    answer_rule: str = "dcog"
    #: (N,) bool over the caller's points: those DCoG ran on, the others being outliers (None: all).
    kept: np.ndarray | None = None
    #: (M, 3) the cloud DCoG ran on, caller frame and units, when it is not the caller's: without
    #: outliers, and with a camera's guessed back (None: the caller's points).
    cloud: np.ndarray | None = None
    #: (M,) the map DCoG ran with, over ``cloud`` where that is set (``contact_map`` is over the
    #: caller's points: 0 at outliers, nothing of a guessed back); None: ``contact_map``.
    cloud_map: np.ndarray | None = None
    #: With a camera: the cloud's first ``seen`` points are what it saw, the rest their guessed
    #: back (None: a cloud of the whole surface).
    seen: int | None = None
    #: Whether the naturalness verdict, judged on the cloud, calls the answer natural
    #: (:func:`model.ranking.choose_answer`); None: not judged (DCoG's answer rule, no
    #: classifier with a hold head for this hand, no hand given, or a single candidate).
    answer_natural: bool | None = None

    @property
    def best(self) -> GraspCandidate:
        return self.candidates[0]

    @property
    def trajectory(self) -> np.ndarray | None:
        """(T, V, 3) the answer's path, caller frame and units (None when not asked for)."""
        return None if self.trajectories is None else self.trajectories[:, self.best.direction]

    def mirrored(self, hand_model: dict[str, str]) -> DCoGRun:
        """This run through x = 0 of the caller's frame, for the hand ``hand_model`` names (the
        other side's): what a run of that hand on the mirrored cloud gives."""
        return replace(
            self,
            hand_model=dict(hand_model),
            candidates=[c.mirrored() for c in self.candidates],
            frame=replace(self.frame, centroid_m=mirror_points(self.frame.centroid_m)),
            trajectories=None if self.trajectories is None else mirror_points(self.trajectories),
            cloud=None if self.cloud is None else mirror_points(self.cloud),
        )


def generate_grasp(
    layer: HandLayer,
    regions: HandRegions,
    points: np.ndarray,
    contact_map: np.ndarray | None = None,
    *,
    config: DCoGConfig | None = None,
    units: str = "m",
    net_energy: NetEnergy | None = None,
    progress: Progress | None = None,
    scene: Scene | None = None,
) -> DCoGRun:
    """Validate, normalise, optimize and map back.

    points: (N, 3) in ``units``; contact_map: (N,) labels 0..5, or None for the geometric proposer
    (seeded by ``config.seed``); scene: a support plane and the camera, in the points' frame and
    units (:mod:`model.dcog.scene`), or None. Raises :class:`~model.errors.InputError` on bad input, an object
    under 5 mm included; sizes at the edge of a hand's range get a note
    (:mod:`model.dcog.object_size`).
    """
    t_start = time.perf_counter()
    config = config or DCoGConfig()
    pts, frame = validate_cloud(points, units)
    notes = size_notes(object_size(pts))
    if contact_map is None:
        contact_map, source = propose_contacts(pts, seed=config.seed), "geometric"
    else:
        source = "given"
    labels = validate_contact_map(contact_map, len(pts), config.finger_weights)
    dtype, device = layer.v_template.dtype, layer.v_template.device
    terms = None if scene is None or scene.empty else scene.terms(pts, frame, dtype, device)
    run = run_dcog(layer, regions, pts, labels, config, net_energy=net_energy, progress=progress, scene=terms)
    root = layer.root_joint(batch_size=1)
    hands = [frame.to_caller(c.vertices) for c in run.candidates]
    clearances = (scene or Scene()).avoid_clearances(hands)
    candidates = []
    for rank, c in enumerate(run.candidates):
        R = torch.as_tensor(c.R, dtype=dtype, device=device)[None]
        t = torch.as_tensor(c.t + frame.centroid_m, dtype=dtype, device=device)[None]
        go, tr = rigid_to_mano(R, t, root)
        mano = ManoParams(
            global_orient=go[0].cpu().numpy().astype(np.float64),
            hand_pose=c.hand_pose.astype(np.float64),
            betas=np.zeros(layer.num_betas),
            transl=tr[0].cpu().numpy().astype(np.float64),
        )
        candidates.append(
            GraspCandidate(
                rank=rank,
                direction=c.direction,
                mano=mano,
                vertices=hands[rank],
                energies=c.energies,
                penetrating_points=c.penetrating_points,
                tip_distance_mm=c.tip_distance_mm,
                pruned_at=c.pruned_at,
                plane_clearance=None if c.plane_clearance_m is None else c.plane_clearance_m / frame.scale,
                avoid_clearance=clearances[rank],
            )
        )
    total = time.perf_counter() - t_start
    return DCoGRun(
        hand_model=layer.identity(),
        units=units,
        contact_map=labels,
        contact_source=source,
        candidates=candidates,
        timings={"total_s": total, "optimize_s": run.optimize_s},
        frame=frame,
        trajectories=None if run.trajectory is None else frame.to_caller(run.trajectory),
        notes=notes + run.notes,
        finger_weights=tuple(config.finger_weights),
    )
