"""DCoG's options as one dataclass, passed in explicitly (never read from the environment)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..errors import InputError

#: The paper's λ_net (Section IV-A): ``EnergyWeights(net=PAPER_NET_WEIGHT)`` runs DCoG with E_net.
PAPER_NET_WEIGHT = 0.6


@dataclass(frozen=True)
class EnergyWeights:
    """The paper's λ values (Section IV-A) plus the joint-limit term, which the paper does not have,
    except λ_net, 0 by default.

    E = i_c·dis·E_dis + (i_s − i_c + 1)·dc·(dct·E_dct + dcf·E_dcf) + net·E_net + pen·E_pen + limit·E_limit
        + scene·E_scene
    E_limit is the anatomy prior: joint angles outside their range of motion
    plus ``collision`` times the overlap of one part of the hand with another
    (:mod:`model.hand.collision`: fingers crossing, fingertips in the palm). With ``limit`` > 0
    every step also projects the joints into their range, so a limit is never exceeded.
    Setting a weight to 0 removes that term (the ablations of Table 2). E_scene (ours) keeps the
    hand above a support plane and out of the space behind a camera's visible surface
    (:mod:`model.dcog.scene`); it is 0 for a cloud given without either.

    E_net is off by default because the benchmark says it does not pay: on the 78 validation cases
    the shipped classifier as E_net cost the CVAE's grasps 12.8 points of six-direction strict
    success (paired 95 % interval −24 to −2), and the classifier before it changed nothing
    measurable, at about 7 % of a run's time. The classifier ranks best-of-n instead
    (:mod:`model.ranking`); ``net=PAPER_NET_WEIGHT`` is the paper's setting.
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
    """Options of one DCoG run.

    iterations: i_s; directions: initial palm directions optimized as one batch; drop_p: the
    probability of Drop(·, p); lr: Adam's learning rate for pose (rad), rotation (rad) and
    translation (m); finger_weights: per-finger factors on E_dis (thumb, index, middle, ring,
    pinky), 0 removes a finger from E_dis (determinable generation); approach_offset_m: how far
    beyond the object (along the approach axis) the middle finger region starts; pen_threshold:
    the answer is the candidate with the lowest E_pen above this; seed: makes Drop and every
    random choice reproducible; pen_refresh: E_pen's exact nearest-vertex search runs every this
    many iterations, a walk over the mesh in between (1: exact every step); net_every: E_net (the
    classifier) is evaluated every this many iterations and replaced by its linearisation about
    that point in between, so its gradient pulls every step (1: exact every step; one classifier
    pass costs about as much as a whole iteration, see ``bench/dcog_speed.py``). The defaults, 10
    and 20, are twice the spacing first used (5, 10), 13 % faster, and within that setting's
    intervals on the unbiased benchmark (docs/dcog.md);
    trajectory_every: keep hand vertices every k
    iterations (0: none); prune: successive halving, (iteration, keep) pairs: after that iteration
    only the ``keep`` directions with the lowest total energy go on (the others are returned as
    they were, ranked last); () runs every direction to the end. The default keeps 3 of 6 after
    60 of 300 iterations: on 12 training-split runs the direction the full run chose was among the
    3 lowest energies at iteration 60 in 11 (docs/dcog.md);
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
