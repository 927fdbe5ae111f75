"""What :meth:`model.pipeline.GraspPipeline.grasp` returns: the grasps of n contact maps pooled
into one ranked list, with the answer first.

Frames and units: vertices, joints and trajectories are in the caller's frame and units; MANO
parameters are metric (the hand model is in metres) in the caller's axes and origin, so
``HandLayer(**mano).vertices / scale`` reproduces ``vertices`` (scale: metres per caller unit).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .dcog.generate import DCoGRun, GraspCandidate, ManoParams
from .hand.mirror import mirror_points

#: The units of every MANO translation the pipeline returns, whatever the cloud's units.
MANO_UNITS = "m"


@dataclass(frozen=True)
class RankedCandidate:
    """One hand of a pooled grasp.

    rank: its place among every sample's candidates (0 is the answer); sample: the contact map it
    was optimized onto; candidate: the DCoG candidate (MANO parameters, vertices (V, 3) caller
    frame and units, energies); classifier_probability, hold_probability: the classifier's p(good
    grasp) = exp(−E_net) and its hold head's p(strict six-direction success), read at the final
    hand whether or not E_net pulled (None without a classifier, or without a hold head)."""

    rank: int
    sample: int
    candidate: GraspCandidate
    classifier_probability: float | None
    hold_probability: float | None

    @property
    def direction(self) -> int:
        return self.candidate.direction

    @property
    def mano(self) -> ManoParams:
        return self.candidate.mano

    @property
    def vertices(self) -> np.ndarray:
        return self.candidate.vertices

    @property
    def energies(self) -> dict[str, float]:
        return self.candidate.energies

    def mirrored(self) -> RankedCandidate:
        return replace(self, candidate=self.candidate.mirrored())


@dataclass(frozen=True)
class Grasp:
    """candidates: every sample's candidates, the samples in the ranking rule's order and each
    sample's candidates in its answer rule's order, so ``candidates[0]`` is the answer. runs: the
    DCoG run of each contact map, in sample order (``runs[s].contact_map`` is map s). joints:
    (21, 3) caller units, the answer's 16 MANO joints then its 5 fingertips. timings: ``total_s``
    (maps, DCoG and ranking) and ``optimize_s`` (DCoG alone, summed over samples). selected:
    indices into candidates of the distinct grasps asked for (``n_grasps``), best first, the
    answer first (:func:`model.ranking.distinct_grasps`); diversity: how different they are
    (``tip_spread``, caller units; ``cluster_entropy`` and ``cluster_size``,
    :func:`model.evaluation.diversity.cluster_diversity`), None for one grasp."""

    hand_model: dict[str, str]
    units: str
    candidates: list[RankedCandidate]
    runs: list[DCoGRun]
    joints: np.ndarray
    timings: dict[str, float]
    notes: list[str] = field(default_factory=list)
    selected: list[int] = field(default_factory=lambda: [0])
    diversity: dict[str, float] | None = None

    @property
    def grasps(self) -> list[RankedCandidate]:
        """The distinct grasps asked for, best first (the answer first)."""
        return [self.candidates[i] for i in self.selected]

    @property
    def best(self) -> RankedCandidate:
        return self.candidates[0]

    @property
    def mano(self) -> ManoParams:
        return self.best.mano

    @property
    def vertices(self) -> np.ndarray:
        """(V, 3) the answer's hand, caller frame and units."""
        return self.best.vertices

    @property
    def run(self) -> DCoGRun:
        """The DCoG run the answer came from."""
        return self.runs[self.best.sample]

    @property
    def contact_map(self) -> np.ndarray:
        """(N,) labels 0..5 of the map the answer was optimized onto."""
        return self.run.contact_map

    @property
    def contact_source(self) -> str:
        """'cvae', 'geometric' or 'given'."""
        return self.run.contact_source

    @property
    def finger_weights(self) -> tuple[float, ...]:
        """thumb .. pinky, as DCoG ran the answer's map (a finger its map leaves out has weight 0)."""
        return self.run.finger_weights

    @property
    def trajectory(self) -> np.ndarray | None:
        """(T, V, 3) the answer's path, caller frame and units (None when not asked for)."""
        return self.run.trajectory

    @property
    def side(self) -> str:
        """'right' or 'left': the hand these grasps are for."""
        return self.hand_model.get("side", "right")

    def mirrored(self, hand_model: dict[str, str]) -> Grasp:
        """These grasps through x = 0 of the caller's frame, for the other side's hand
        (``hand_model``, its identity): vertices and joints mirrored, MANO parameters in that
        hand's convention (:mod:`model.hand.mirror`)."""
        return replace(
            self,
            hand_model=dict(hand_model),
            candidates=[c.mirrored() for c in self.candidates],
            runs=[r.mirrored(hand_model) for r in self.runs],
            joints=mirror_points(self.joints),
        )
