"""The DCoG loop: Adam over every candidate hand at once, with the adaptive schedule.

Parameterisation (per candidate b, all in the candidate's own hand frame so that the run is
rotation-equivariant): hand_pose (45,) absolute axis-angle; a rotation r (3,) composed on the
right of the initial rotation, R = R0 exp(r); a translation δ (3,) expressed in the initial hand
frame, T = T0 + R0 δ. A posed vertex is v = R (v_art − pivot) + T, v_art the articulated hand.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch
from torch import Tensor

from ..hand.collision import capsule_energy
from ..hand.layer import HandLayer
from ..hand.limits import clamp_to_limits
from ..hand.regions import HandRegions
from ..hand.topology import FINGERS
from .adam import RowAdam
from .config import DCoGConfig
from .energies import TERMS, Energies, total_energy
from .objective import POSE, SHIFT, StepInputs, drop_samples, energies, posed
from .problem import DCoGProblem, HandView, build_problem
from .proximity import PenetrationCandidates, nearest_object_points
from .scene import PLANE_TOLERANCE_M, SceneTerms

#: E_limit's collision part, per squared metre of overlap: E_pen's scale, so 1 mm of one finger
#: inside another costs what an object point 1 mm inside the hand does.
COLLISION_SCALE = 1e4

ENERGY_NAMES = TERMS
Progress = Callable[[int, int], None]


class NetEnergy(Protocol):
    """The optional classifier term: the hand vertex ids it reads, and (hand points (B, H, 3) at
    those ids, object points (N, 3)) -> −log p (B,)."""

    hand_ids: Tensor

    def __call__(self, hand_points: Tensor, obj_points: Tensor) -> Tensor: ...


@dataclass
class OptimizedHand:
    """One optimized hand, internal frame (metres, centred at the cloud's centroid).

    R, t: the rigid motion of the articulated hand, v = R v_art + t; hand_pose: (45,) absolute
    axis-angle; vertices: (V, 3); energies: final values without Drop; penetrating_points: object
    points inside the hand by E_pen's test; direction: which initial palm direction it came from;
    pruned_at: the iteration its optimisation stopped at because others had a lower energy (None:
    it ran every iteration); plane_clearance_m: the lowest vertex's height above the support plane
    (None without one).
    """

    direction: int
    hand_pose: np.ndarray
    R: np.ndarray
    t: np.ndarray
    vertices: np.ndarray
    energies: dict[str, float]
    penetrating_points: int
    tip_distance_mm: dict[str, float]
    pruned_at: int | None = None
    plane_clearance_m: float | None = None


@dataclass
class OptimizedHands:
    """candidates: ranked, the answer first (candidates that ran every iteration before pruned ones);
    chosen_direction: the answer's initial direction;
    trajectory: (T, B, V, 3) vertices of every direction every ``trajectory_every`` iterations (or
    None), indexed by direction (a pruned direction stays where it stopped), so that whichever
    candidate is finally chosen has its path."""

    candidates: list[OptimizedHand]
    chosen_direction: int
    optimize_s: float
    iterations: int
    trajectory: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)
    #: (iterations, B, 3) per iteration and initial direction: the total energy, E_pen and E_dis
    #: (with Drop) as the optimizer saw them; NaN once a direction was pruned.
    history: np.ndarray | None = None


def rank_candidates(pen: np.ndarray, dis: np.ndarray, threshold: float) -> np.ndarray:
    """Rank candidates: the lowest E_pen above the threshold first (paper Fig. 2); candidates at or
    below it (no contact at all) after them, closest contacts (E_dis) first."""
    above = pen > threshold
    key = np.where(above, pen, np.inf)
    order = sorted(range(len(pen)), key=lambda b: (not above[b], key[b] if above[b] else dis[b]))
    return np.asarray(order)


class DCoGStep:
    """One run's iteration: the nearest-neighbour state (E_pen's candidates, the classifier's last
    gradient) and the call from parameters x (B, 51) to posed hands and :class:`Energies`.

    E_net is evaluated every ``config.net_every`` iterations; in between it is replaced by its
    linearisation about the hand points it was last evaluated at, E_net(p₀) + g·(p − p₀), which
    keeps a steady pull of the same gradient instead of a pulse k times as strong every k steps.
    """

    def __init__(self, problem: DCoGProblem, view: HandView, config: DCoGConfig, net: NetEnergy | None):
        self.problem, self.view, self.config = problem, view, config
        self.net = net if net is not None and config.weights.net > 0 and view.net_idx is not None else None
        self.pen: PenetrationCandidates | None = None
        self.net_at: tuple[Tensor, Tensor, Tensor] | None = None  # (points p₀, E_net(p₀), g)
        self.rows: Tensor | None = None  # the candidates still optimised (None: all)

    def keep(self, rows: Tensor) -> None:
        """Optimise only these candidates (ids into the problem's directions) from now on."""
        self.rows, self.pen, self.net_at = rows, None, None

    def __call__(
        self, x: Tensor, drop_p: float, u: Tensor | None, search: bool, evaluate_net: bool
    ) -> tuple[Energies, Tensor, Tensor, Tensor]:
        """-> (energies, vertices (B, S, 3), R (B, 3, 3), T (B, 3)); search: refresh E_pen's
        candidates; evaluate_net: run the classifier now (else its linearisation)."""
        pb, view = self.problem, self.view
        R0, T0 = (pb.R0, pb.T0) if self.rows is None else (pb.R0[self.rows], pb.T0[self.rows])
        v, n, R, T = posed(x, R0, T0, pb.pivot, view.skin)
        if search or self.pen is None:
            self.pen = PenetrationCandidates.search(pb.obj, v)
            pen_nearest = self.pen.nearest_idx
        else:
            pen_nearest = self.pen.follow(v, pb.neighbours)
        fv = v[:, view.finger_idx]
        dcf_targets = pb.obj.points[nearest_object_points(pb.obj, fv)]
        net = v.new_zeros(v.shape[0])
        if self.net is not None and not torch.is_grad_enabled():
            net = self.net(v[:, view.net_idx], pb.obj.points)
        elif self.net is not None:
            hp = v[:, view.net_idx]
            if evaluate_net or self.net_at is None:
                p0 = hp.detach().requires_grad_(True)
                with torch.enable_grad():
                    e0 = self.net(p0, pb.obj.points)
                    (g,) = torch.autograd.grad(e0.sum(), p0)
                self.net_at = (p0.detach(), e0.detach(), g)
            p0, e0, g = self.net_at
            net = e0 + (g * (hp - p0)).sum((1, 2))
        scene = v.new_zeros(v.shape[0]) if pb.scene is None else pb.scene.energy(v)
        step = StepInputs(dcf_targets, self.pen.points, pen_nearest, self.pen.valid, net, scene, drop_p, u)
        e = energies(v, n, x[:, POSE], pb, view, step)
        if pb.capsules is not None:
            ids, w, radii, pairs = pb.capsules
            collision = capsule_energy(v, ids, w, radii, pairs)
            e = e._replace(limit=e.limit + self.config.weights.collision * COLLISION_SCALE * collision)
        return e, v, R, T


def run_dcog(
    layer: HandLayer,
    regions: HandRegions,
    points: np.ndarray,
    labels: np.ndarray,
    config: DCoGConfig,
    *,
    net_energy: NetEnergy | None = None,
    progress: Progress | None = None,
    scene: SceneTerms | None = None,
) -> OptimizedHands:
    """Optimize ``config.directions`` hands onto a contact map.

    points: (N, 3) float, metres, internal frame (centred); labels: (N,) int64 validated contact
    map; scene: a support plane and camera view in this frame (E_scene), or None. The layer's
    dtype and device are used throughout.
    """
    net_ids = None if net_energy is None else np.asarray(net_energy.hand_ids.cpu())
    problem = build_problem(layer, regions, points, labels, config, net_ids, scene)
    B, iters, w = problem.directions, config.iterations, config.weights
    gen = torch.Generator(device=problem.R0.device).manual_seed(config.seed)
    x_all = torch.cat([problem.pose0.repeat(B, 1), problem.pose0.new_zeros(B, 6)], dim=1)
    rows = torch.arange(B, device=x_all.device)
    pruned_at = [None] * B
    x = x_all.clone().requires_grad_(True)
    opt = RowAdam(x, config.lr)
    step = DCoGStep(problem, problem.loop, config, net_energy)
    T_tips, M_dcf = problem.loop.tip_idx.shape[1], problem.loop.finger_idx.shape[0]
    traj: list[np.ndarray] = []
    hist = torch.full((iters, B, 3), float("nan"), dtype=x.dtype)
    prune = dict(p for p in config.prune if p[1] < B)

    t0 = time.perf_counter()
    for i in range(1, iters + 1):
        x.grad = None
        # Drop's samples are drawn for every direction, pruned or not, so a survivor's run does not
        # depend on which others were pruned.
        u = drop_samples(gen, B, T_tips, M_dcf, x)[rows] if config.drop_p > 0 else None
        e, _, _, _ = step(x, config.drop_p, u, (i - 1) % config.pen_refresh == 0, (i - 1) % config.net_every == 0)
        total = total_energy(e, w, i, iters)
        total.sum().backward()
        hist[i - 1, rows.cpu()] = torch.stack([total.detach(), e.pen.detach(), e.dis.detach()], 1).cpu()
        opt.step(x, x.grad)
        with torch.no_grad():
            if config.weights.limit > 0:
                # Joint limits are hard, not only an energy: a soft penalty alone lets E_dis twist and
                # spread joints far past their range and keep fingers crossing (docs/naturalness.md).
                x[:, POSE] = clamp_to_limits(x[:, POSE], problem.frames, problem.limits)
            x_all[rows] = x
        if i in prune:
            keep = torch.argsort(total.detach())[: prune[i]].sort().values
            for b in rows[~torch.isin(torch.arange(len(rows), device=rows.device), keep)].tolist():
                pruned_at[b] = i
            rows = rows[keep]
            x = x.detach()[keep].requires_grad_(True)
            opt.keep(keep)
            step.keep(rows)
        if config.trajectory_every and (i % config.trajectory_every == 0 or i == 1):
            with torch.no_grad():
                traj.append(posed(x_all, problem.R0, problem.T0, problem.pivot, problem.full.skin)[0].cpu().numpy())
        if progress is not None:
            progress(i, iters)
    optimize_s = time.perf_counter() - t0

    cands = _finished(problem, config, net_energy, x_all, pruned_at)
    trajectory = np.stack(traj) if traj else None
    return OptimizedHands(cands, cands[0].direction, optimize_s, iters, trajectory, history=hist.numpy())


def _finished(
    problem: DCoGProblem, config: DCoGConfig, net_energy: NetEnergy | None, x_all: Tensor, pruned_at: list[int | None]
) -> list[OptimizedHand]:
    """Every direction's final hand (x_all: (B, 51)), lifted onto a support plane where it dips
    below, with its energies on the full hand: survivors first, each group in DCoG's order
    (:func:`rank_candidates`)."""
    with torch.no_grad():
        if problem.scene is not None and problem.scene.plane is not None:
            _lift_onto_plane(problem, x_all)
        e, v, R, T = DCoGStep(problem, problem.full, config, net_energy)(x_all, 0.0, None, True, True)
    ev = {k: getattr(e, k).cpu().numpy() for k in ENERGY_NAMES}
    alive = np.array([p is None for p in pruned_at])
    order = rank_candidates(ev["pen"], ev["dis"], config.pen_threshold)
    order = np.concatenate([order[alive[order]], order[~alive[order]]])  # survivors first
    Rn, Tn, piv = R.cpu().numpy(), T.cpu().numpy(), problem.pivot.cpu().numpy()
    vn, pn = v.cpu().numpy(), x_all[:, POSE].cpu().numpy()
    inside = e.inside.cpu().numpy()
    tip_mm = np.sqrt(e.tip_sq_dist.cpu().numpy()) * 1e3
    has_plane = problem.scene is not None and problem.scene.plane is not None
    clear = problem.scene.clearance(v).min(1).values.cpu().numpy() if has_plane else None
    return [
        OptimizedHand(
            direction=int(b),
            hand_pose=pn[b],
            R=Rn[b],
            t=Tn[b] - Rn[b] @ piv,
            vertices=vn[b],
            energies={k: float(ev[k][b]) for k in ENERGY_NAMES},
            penetrating_points=int(inside[b]),
            tip_distance_mm={f: float(tip_mm[b, c]) for c, f in enumerate(FINGERS)},
            pruned_at=pruned_at[b],
            plane_clearance_m=None if clear is None else float(clear[b]),
        )
        for b in order
    ]


def _lift_onto_plane(problem: DCoGProblem, x: Tensor) -> None:
    """Move each hand whose lowest vertex lies more than PLANE_TOLERANCE_M below the support plane
    up along its normal until it touches it, in place on x (B, 51): the answer may lose a contact,
    never go through the table. T = T0 + R0 δ, so a world shift s·n is δ += R0ᵀ s·n."""
    v = posed(x, problem.R0, problem.T0, problem.pivot, problem.full.skin)[0]
    low = problem.scene.clearance(v).min(1).values
    lift = torch.where(low < -PLANE_TOLERANCE_M, -low, torch.zeros_like(low))
    n = problem.scene.plane[0]
    x[:, SHIFT] += (problem.R0.transpose(1, 2) @ (lift[:, None] * n)[..., None])[..., 0]
