"""What :meth:`model.pipeline.GraspPipeline.grasp` returns: the grasps of n contact maps pooled
into one ranked list, with the answer first.

Frames and units: vertices, joints and trajectories are in the caller's frame and units; MANO
parameters are metric (the hand model is in metres) in the caller's axes and origin, so
``HandLayer(**mano).vertices / scale`` reproduces ``vertices`` (scale: metres per caller unit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dcog.grasp import GraspCandidate, GraspResult, ManoParams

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


@dataclass
class Grasp:
    """candidates: every sample's candidates, the samples in the ranking rule's order and each
    sample's candidates in its answer rule's order, so ``candidates[0]`` is the answer. runs: the
    DCoG run of each contact map, in sample order (``runs[s].contact_map`` is map s). joints:
    (21, 3) caller units, the answer's 16 MANO joints then its 5 fingertips. timings: ``total_s``
    (maps, DCoG and ranking) and ``optimize_s`` (DCoG alone, summed over samples)."""

    hand_model: dict[str, str]
    units: str
    candidates: list[RankedCandidate]
    runs: list[GraspResult]
    joints: np.ndarray
    timings: dict[str, float]
    notes: list[str] = field(default_factory=list)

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
    def run(self) -> GraspResult:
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
