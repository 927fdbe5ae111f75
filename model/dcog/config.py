"""DCoG's options as one dataclass, passed in explicitly (never read from the environment)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..errors import InputError

#: The paper's λ_net (Section IV-A): ``EnergyWeights(net=PAPER_NET_WEIGHT)`` runs DCoG with E_net.
PAPER_NET_WEIGHT = 0.6


@dataclass(frozen=True)
class EnergyWeights:
    """The λ weights of DCoG's total energy (:func:`model.dcog.energies.total_energy`), each a
    dimensionless factor on its term; 0 removes the term (the paper's Table 2 ablations):

        E = i·dis·E_dis + (i_s − i + 1)·dc·(dct·E_dct + dcf·E_dcf) + net·E_net + pen·E_pen
            + limit·E_limit + scene·E_scene,  i = 1 … i_s

    dis (0.5), dct (0.8), dcf (0.6), dc (1.0), pen (10): the paper's λ (Section IV-A) for the
    fingertips' distance to their contacts, the tips' and the finger regions' directions towards
    the object, and the object points inside the hand.
    net (0): λ_net on E_net, the grasp classifier's −log p. Off: as a pull during the run it
    costs strict success, so the classifier chooses among the finished hands instead
    (:mod:`model.ranking`); ``net=PAPER_NET_WEIGHT`` is the paper's setting.
    limit (10): the anatomy prior E_limit (not in the paper): joint angles past their range of
    motion (radians²) plus ``collision`` times the overlap of parts of the hand that may not touch
    (:mod:`model.hand.collision`: fingers crossing, fingertips in the palm). With limit > 0 every
    step also projects the joints into their range, so no answer exceeds a limit.
    collision (1): the self-overlap's factor inside E_limit.
    scene (10): E_scene (ours): keeps the hand above a support plane, out of the space behind a
    camera's visible surface and clear of avoid regions (:mod:`model.dcog.scene`); it is 0 for a
    cloud given without any of them. Same weight as E_pen, whose scale it shares.
    """

    dis: float = 0.5
    dct: float = 0.8
    dcf: float = 0.6
    dc: float = 1.0
    net: float = 0.0
    pen: float = 10.0
    limit: float = 10.0
    collision: float = 1.0
    scene: float = 10.0


@dataclass(frozen=True)
class DCoGConfig:
    """Options of one DCoG run (how the defaults were chosen: docs/dcog.md).

    iterations (300): i_s, the Adam steps of the run (the paper's); 1 to 5000.
    directions (6): initial palm directions, optimised together as one batch (spread by
    :mod:`model.dcog.initialization`): more starts, more chances that one closes well; 1 to 64.
    drop_p (0.2): the probability of Drop(·, p), the paper's random dropping of contact-term
    elements (inverted dropout, :func:`model.dcog.energies.drop`); in [0, 1).
    lr (0.01): Adam's learning rate, radians for the finger pose and the rotation, metres for the
    translation.
    weights (:class:`EnergyWeights`): the λ of each energy term.
    finger_weights ((1, 1, 1, 1, 1)): dimensionless factors on E_dis per finger (thumb, index,
    middle, ring, pinky); 0 takes a finger out of E_dis, so that a map can leave fingers free
    (the paper's determinable generation). Finite, non-negative, not all 0.
    approach_offset_m (0.015): metres beyond the object's extent, along each approach axis, where
    the initial hand's middle-finger region starts, so that every start is clear of the object.
    pen_threshold (0): DCoG's own answer is the candidate with the lowest E_pen above this value
    (E_pen's units; the paper's rule, Fig. 2); 0 counts any penetration.
    pen_refresh (10): iterations between E_pen's exact nearest-vertex searches, a walk over the
    hand mesh in between; the search is E_pen's costliest part (1: exact every step).
    net_every (20): iterations between evaluations of E_net, which in between is its
    linearisation about the last one, so that its gradient pulls every step; one classifier pass
    costs about a whole iteration (1: exact every step).
    seed (0): seeds Drop and every random choice, so that a run is reproducible.
    trajectory_every (0): keep every direction's hand vertices every this many iterations, for
    viewing a run (0: none, nothing kept).
    prune (((60, 3),)): successive halving, (iteration, keep) pairs in iteration order: after that
    iteration only the ``keep`` directions with the lowest total energy go on, the others are
    returned as they were, ranked last. Saves time, and the full run's answer is nearly always
    among the survivors. () runs every direction to the end.
    """

    iterations: int = 300
    directions: int = 6
    drop_p: float = 0.2
    lr: float = 0.01
    weights: EnergyWeights = field(default_factory=EnergyWeights)
    finger_weights: tuple[float, float, float, float, float] = (1.0, 1.0, 1.0, 1.0, 1.0)
    approach_offset_m: float = 0.015
    pen_threshold: float = 0.0
    pen_refresh: int = 10
    net_every: int = 20
    seed: int = 0
    trajectory_every: int = 0
    prune: tuple[tuple[int, int], ...] = ((60, 3),)

    def __post_init__(self) -> None:
        if not 1 <= self.iterations <= 5000:
            raise InputError(f"iterations must be in 1..5000, got {self.iterations}", field="iterations")
        if not 1 <= self.directions <= 64:
            raise InputError(f"directions must be in 1..64, got {self.directions}", field="directions")
        if not 0.0 <= self.drop_p < 1.0:
            raise InputError(f"drop_p must be in [0, 1), got {self.drop_p}", field="drop_p")
        if not self.lr > 0:
            raise InputError(f"lr must be positive, got {self.lr}", field="lr")
        fw = self.finger_weights
        if len(fw) != 5:
            raise InputError(
                f"finger_weights needs 5 values (thumb, index, middle, ring, pinky), got {len(fw)}",
                field="finger_weights",
            )
        if any(not (w >= 0 and w < float("inf")) for w in fw):
            raise InputError(f"finger_weights must be finite and non-negative, got {list(fw)}", field="finger_weights")
        if sum(fw) == 0:
            raise InputError("finger_weights are all zero: at least one finger must pull", field="finger_weights")
        if self.pen_refresh < 1:
            raise InputError("pen_refresh must be >= 1", field="pen_refresh")
        if self.net_every < 1:
            raise InputError("net_every must be >= 1", field="net_every")
        for it, keep in self.prune:
            if it < 1 or keep < 1:
                raise InputError(f"prune entries must be (iteration >= 1, keep >= 1), got {(it, keep)}", field="prune")
        if list(self.prune) != sorted(self.prune):
            raise InputError(f"prune entries must be in iteration order, got {list(self.prune)}", field="prune")
        if self.trajectory_every < 0:
            raise InputError("trajectory_every must be >= 0", field="trajectory_every")

    def with_(self, **changes) -> DCoGConfig:
        return replace(self, **changes)
