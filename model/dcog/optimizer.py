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

import numpy as np
import torch
from torch import Tensor

from ..hand.asset import FINGERS
from ..hand.layer import HandLayer
from ..hand.limits import angle_frames, joint_limits_deg, limit_penalty
from ..hand.poses import pregrasp_pose
from ..hand.regions import HandRegions
from ..hand.rotations import axis_angle_to_matrix
from .config import DCoGConfig
from .energies import finger_energy, penetration_energy, tip_energies
from .initialization import initial_hands
from .proximity import ObjectIndex, neighbour_table, refine_nearest

ENERGY_NAMES = ("dis", "dct", "dcf", "net", "pen", "limit")
Progress = Callable[[int, int], None]
#: Optional classifier term: (hand vertices (B, V, 3), object points (N, 3)) -> -log p (B,).
NetEnergy = Callable[[Tensor, Tensor], Tensor]


@dataclass
class Candidate:
    """One optimized hand, internal frame (metres, centred at the cloud's centroid).

    R, t: the rigid motion of the articulated hand, v = R v_art + t; hand_pose: (45,) absolute
    axis-angle; vertices: (V, 3); energies: final values without Drop; penetrating_points: object
    points inside the hand by E_pen's test; direction: which initial palm direction it came from.
    """

    direction: int
    hand_pose: np.ndarray
    R: np.ndarray
    t: np.ndarray
    vertices: np.ndarray
    energies: dict[str, float]
    penetrating_points: int
    tip_distance_mm: dict[str, float]


@dataclass
class DCoGRun:
    """candidates: ranked, the answer first; chosen_direction: the answer's initial direction;
    trajectory: (T, V, 3) vertices of the answer every ``trajectory_every`` iterations (or None)."""

    candidates: list[Candidate]
    chosen_direction: int
    optimize_s: float
    iterations: int
    trajectory: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)


def rank_candidates(pen: np.ndarray, dis: np.ndarray, threshold: float) -> np.ndarray:
    """Rank candidates: the lowest E_pen above the threshold first (paper Fig. 2); candidates at or
    below it (no contact at all) after them, closest contacts (E_dis) first."""
    above = pen > threshold
    key = np.where(above, pen, np.inf)
    order = sorted(range(len(pen)), key=lambda b: (not above[b], key[b] if above[b] else dis[b]))
    return np.asarray(order)


def run_dcog(
    layer: HandLayer,
    regions: HandRegions,
    points: np.ndarray,
    labels: np.ndarray,
    config: DCoGConfig,
    *,
    net_energy: NetEnergy | None = None,
    progress: Progress | None = None,
) -> DCoGRun:
    """Optimize ``config.directions`` hands onto a contact map.

    points: (N, 3) float, metres, internal frame (centred); labels: (N,) int64 validated contact
    map. The layer's dtype and device are used throughout.
    """
    dtype, device = layer.v_template.dtype, layer.v_template.device
    B, iters, w = config.directions, config.iterations, config.weights
    gen = torch.Generator(device=device).manual_seed(config.seed)
    obj = ObjectIndex.build(points, labels, dtype, device)
    asset = layer.asset
    tip_ids = [torch.as_tensor(regions.tips[f], device=device) for f in FINGERS]
    finger_ids = torch.as_tensor(np.concatenate([regions.fingers[f] for f in FINGERS]), device=device)
    fw = torch.as_tensor(config.finger_weights, dtype=dtype, device=device)
    frames = torch.as_tensor(angle_frames(asset.rest_joints()), dtype=dtype, device=device)
    limits = torch.as_tensor(np.deg2rad(joint_limits_deg()), dtype=dtype, device=device)

    pose0 = pregrasp_pose(asset)
    with torch.no_grad():
        art = layer(hand_pose=torch.as_tensor(pose0, dtype=dtype, device=device)[None], return_normals=False)
    init = initial_hands(
        points, labels, art.vertices[0].cpu().numpy(), art.joints[0].cpu().numpy(),
        regions.fingers["middle"], int(asset.tip_vertex_ids[FINGERS.index("thumb")]), B, config.approach_offset_m,
        config.init_strategy,
    )  # fmt: skip
    R0 = torch.as_tensor(init.R0, dtype=dtype, device=device)
    T0 = torch.as_tensor(init.T0, dtype=dtype, device=device)
    pivot = torch.as_tensor(init.pivot, dtype=dtype, device=device)

    pose = torch.as_tensor(pose0, dtype=dtype, device=device).repeat(B, 1).requires_grad_(True)
    rot = torch.zeros(B, 3, dtype=dtype, device=device, requires_grad=True)
    shift = torch.zeros(B, 3, dtype=dtype, device=device, requires_grad=True)
    opt = torch.optim.Adam([pose, rot, shift], lr=config.lr)
    table = torch.as_tensor(neighbour_table(asset.faces, asset.num_vertices), device=device)
    traj: list[np.ndarray] = []
    pen_state: list = []

    def pose_hands(p: Tensor, r: Tensor, s: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Posed vertices (B, V, 3) and unit normals (B, V, 3), and the rigid motion R, T."""
        R = R0 @ axis_angle_to_matrix(r)
        T = T0 + (R0 @ s[..., None])[..., 0]
        out = layer(hand_pose=p, normals="skinned")
        Rt = R.transpose(1, 2)
        return (out.vertices - pivot) @ Rt + T[:, None], out.normals @ Rt, R, T

    def energies(v: Tensor, n: Tensor, p: Tensor, drop_p: float, refresh: bool, net: bool = True) -> dict[str, Tensor]:
        tips = tip_energies([v[:, i] for i in tip_ids], [n[:, i] for i in tip_ids], obj.contacts, fw, drop_p, gen)
        fv = v[:, finger_ids]
        dcf = finger_energy(fv, n[:, finger_ids], obj.nearest_points(fv), drop_p, gen)
        # Exact candidates and nearest vertices every few steps; in between the nearest vertex is
        # walked over the mesh (the object points near the hand change little from step to step).
        if refresh or not pen_state:
            pen_state[:] = obj.penetration_candidates(v)
        else:
            pts0, vidx0, valid0 = pen_state
            pen_state[:] = [pts0, refine_nearest(pts0, v, vidx0, table), valid0]
        pts, vidx, valid = pen_state
        pen, inside = penetration_energy(pts, v, n, vidx, valid)
        e = {"dis": tips.dis, "dct": tips.dct, "dcf": dcf, "pen": pen, "limit": limit_penalty(p, frames, limits)}
        use_net = net and net_energy is not None and w.net > 0
        e["net"] = net_energy(v, obj.points) if use_net else torch.zeros_like(pen)
        e["_inside"] = inside
        e["_tip_sq"] = tips.tip_sq_dist
        return e

    t0 = time.perf_counter()
    for i in range(1, iters + 1):
        opt.zero_grad(set_to_none=True)
        v, n, _, _ = pose_hands(pose, rot, shift)
        net_now = (i - 1) % config.net_every == 0
        e = energies(v, n, pose, config.drop_p, (i - 1) % config.pen_refresh == 0, net_now)
        total = (
            i * w.dis * e["dis"]
            + (iters - i + 1) * w.dc * (w.dct * e["dct"] + w.dcf * e["dcf"])
            + w.net * config.net_every * e["net"]
            + w.pen * e["pen"]
            + w.limit * e["limit"]
        ).sum()
        total.backward()
        opt.step()
        if config.trajectory_every and (i % config.trajectory_every == 0 or i == 1):
            traj.append(v.detach().cpu().numpy())
        if progress is not None:
            progress(i, iters)
    optimize_s = time.perf_counter() - t0

    with torch.no_grad():
        v, n, R, T = pose_hands(pose, rot, shift)
        e = energies(v, n, pose, 0.0, True)
    ev = {k: e[k].cpu().numpy() for k in ENERGY_NAMES}
    order = rank_candidates(ev["pen"], ev["dis"], config.pen_threshold)
    Rn, Tn, piv = R.cpu().numpy(), T.cpu().numpy(), pivot.cpu().numpy()
    vn, pn = v.cpu().numpy(), pose.detach().cpu().numpy()
    inside = e["_inside"].cpu().numpy()
    tip_mm = np.sqrt(e["_tip_sq"].cpu().numpy()) * 1e3
    cands = [
        Candidate(
            direction=int(b),
            hand_pose=pn[b],
            R=Rn[b],
            t=Tn[b] - Rn[b] @ piv,
            vertices=vn[b],
            energies={k: float(ev[k][b]) for k in ENERGY_NAMES},
            penetrating_points=int(inside[b]),
            tip_distance_mm={f: float(tip_mm[b, c]) for c, f in enumerate(FINGERS)},
        )
        for b in order
    ]
    trajectory = np.stack([t[order[0]] for t in traj]) if traj else None
    return DCoGRun(cands, int(order[0]), optimize_s, iters, trajectory)
