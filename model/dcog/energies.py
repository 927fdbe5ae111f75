"""DCoG's energies as pure, batched functions (GrainGrasp Section IV-A).

Shapes: B candidate hands (palm directions), V hand vertices, N object points; everything in
metres in DCoG's internal frame. Each energy returns (B,) so that candidates are ranked by their
own values; the optimizer sums over B, which keeps the candidates' gradients independent.

Nearest-neighbour *indices* are found without gradients (they are piecewise constant); distances
and directions are then recomputed from gathered points so gradients flow into the hand.

Normalisation constants (×500 on E_dis, ×0.5/3 on E_dct, ×1/3 on E_dcf, ×1e4 on E_pen with
squared distances) are those of the GrainGrasp research code, so the paper's λ values keep their
balance: it averages squared components where the paper writes squared norms.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor

from .config import EnergyWeights

DIS_SCALE = 500.0
DCT_SCALE = 0.5 / 3.0
DCF_SCALE = 1.0 / 3.0
PEN_SCALE = 1e4


def drop(x: Tensor, p: float, u: Tensor | None) -> Tensor:
    """Drop(x, p): zero each element with probability p and rescale the rest by 1/(1-p).

    Like inverted dropout, so the expected value is unchanged. u: uniform [0, 1) samples of x's
    shape (drawn by the caller from a seeded generator, so a run is reproducible and this function
    stays pure); None or p <= 0: no drop.
    """
    if p <= 0 or u is None:
        return x
    return x * (u >= p) / (1.0 - p)


def unit(x: Tensor, eps: float = 1e-9) -> Tensor:
    """u(x) = x / |x| along the last axis, safe at zero."""
    return x / x.norm(dim=-1, keepdim=True).clamp_min(eps)


def nearest(queries: Tensor, targets: Tensor) -> Tensor:
    """Index of the nearest target for every query, without gradients.

    queries: (B, M, 3); targets: (N, 3) shared or (B, N, 3) -> (B, M) int64.
    """
    with torch.no_grad():
        if targets.dim() == 2:
            targets = targets.expand(queries.shape[0], -1, -1)
        return torch.cdist(queries, targets).argmin(-1)


class TipTerms(NamedTuple):
    """E_dis (B,), E_dct (B,) and the per-finger mean squared tip distances (B, 5) in m²."""

    dis: Tensor
    dct: Tensor
    tip_sq_dist: Tensor


def tip_energies(
    tips: Tensor,
    tip_normals: Tensor,
    tip_mask: Tensor,
    contacts: Tensor,
    contact_mask: Tensor,
    finger_weights: Tensor,
    p: float,
    u: Tensor | None = None,
) -> TipTerms:
    """E_dis and E_dct, all five fingers in one batch.

    tips / tip_normals: (B, 5, T, 3) per finger (thumb..pinky) its tip-region vertices and unit
    normals, padded to the largest region; tip_mask: (5, T) bool, True for real vertices; contacts:
    (5, K, 3) per finger the object points of its class, padded; contact_mask: (5, K) bool;
    finger_weights: (5,) factors on E_dis; u: (2, B, 5, T) uniform samples for the two Drops, or
    None. A finger whose class is empty adds nothing.

    E_dis = 500 Σ_c w_c mean_i Drop(min_j |T_i^c − O_j^c|², p)
    E_dct = (0.5/3) Σ_c mean_i Drop(|N(T_i^c) − u(O_k^c − T_i^c)|², p), k the nearest of class c
    """
    B, _, T, _ = tips.shape
    with torch.no_grad():
        # Padding points sit far away, so they are never the nearest.
        q = tips.detach().transpose(0, 1).reshape(5, B * T, 3)
        k = torch.cdist(q, contacts).argmin(-1).reshape(5, B, T).transpose(0, 1)  # (B, 5, T)
    finger = torch.arange(5, device=tips.device)[None, :, None]
    d = contacts[finger, k] - tips  # (B, 5, T, 3), gradients into the hand only
    d2 = (d * d).sum(-1)
    present = contact_mask.any(1)
    valid = (tip_mask & present[:, None]).to(tips.dtype)  # (5, T)
    per_tip = valid / tip_mask.sum(1, keepdim=True).clamp_min(1)  # the mean over each finger's tips
    sq = (d2.detach() * per_tip).sum(-1)
    dis = (drop(d2, p, None if u is None else u[0]) * per_tip * finger_weights[:, None]).sum((1, 2))
    align = ((tip_normals - unit(d)) ** 2).sum(-1)
    dct = (drop(align, p, None if u is None else u[1]) * per_tip).sum((1, 2))
    return TipTerms(DIS_SCALE * dis, DCT_SCALE * dct, sq)


def finger_energy(
    finger: Tensor, finger_normals: Tensor, nearest_points: Tensor, p: float, u: Tensor | None = None
) -> Tensor:
    """E_dcf = (1/3) mean_i Drop(|N(F_i) − u(O_k̇ − F_i)|², p), k̇ the nearest object point.

    finger / finger_normals: (B, M, 3) finger-region vertices and unit normals; nearest_points:
    (B, M, 3) their nearest object points (found by the caller, e.g. with a KD-tree); u: (B, M)
    uniform samples for Drop, or None. -> (B,)
    """
    align = ((finger_normals - unit(nearest_points - finger)) ** 2).sum(-1)
    return DCF_SCALE * drop(align, p, u).mean(1)


def penetration_energy(
    points: Tensor, hand: Tensor, hand_normals: Tensor, nearest_idx: Tensor, valid: Tensor
) -> tuple[Tensor, Tensor]:
    """E_pen (Jiang et al. 2021): object points inside the hand, judged by their nearest hand vertex.

    points: (B, M, 3) object points considered per candidate (padded); hand, hand_normals:
    (B, V, 3); nearest_idx: (B, M) nearest hand vertex of each point; valid: (B, M) bool, False for
    padding. A point is inside when it lies behind its nearest vertex's outward normal:
    (h − o)·n_h > 0. Returns (E_pen (B,) = 1e4 Σ inside·|h − o|², inside count (B,)).
    """
    idx = nearest_idx.unsqueeze(-1).expand(-1, -1, 3)
    h = hand.gather(1, idx)
    n = hand_normals.gather(1, idx)
    d = h - points
    inside = ((d * n).sum(-1) > 0) & valid
    e = ((d * d).sum(-1) * inside).sum(1)
    return PEN_SCALE * e, inside.sum(1)


class Energies(NamedTuple):
    """Every DCoG term per candidate, (B,) each: E_dis, E_dct, E_dcf, E_net (0 when not computed),
    E_pen, the joint-limit penalty, E_scene (0 without a scene); and for reports inside (B,) the
    penetrating object points and tip_sq_dist (B, 5) the mean squared tip distances, m²."""

    dis: Tensor
    dct: Tensor
    dcf: Tensor
    net: Tensor
    pen: Tensor
    limit: Tensor
    scene: Tensor
    inside: Tensor
    tip_sq_dist: Tensor


#: The terms of :class:`Energies` that enter the total (and candidates' reports), in order.
TERMS = ("dis", "dct", "dcf", "net", "pen", "limit", "scene")


def total_energy(e: Energies, w: EnergyWeights, i: int, iterations: int) -> Tensor:
    """The paper's Eq. (E) with its adaptive schedule, per candidate (B,).

    E = i·λ_dis·E_dis + (i_s − i + 1)·λ_dc·(λ_dct·E_dct + λ_dcf·E_dcf) + λ_net·E_net + λ_pen·E_pen
        + λ_limit·E_limit + λ_scene·E_scene

    i: the iteration, 1..i_s (the paper's i_c; +1 so that E_dc keeps a weight at the last step).
    E_net may be its linearisation about the last point the classifier was evaluated at (see
    :mod:`model.dcog.optimizer`), which has the same gradient there.
    """
    return (
        i * w.dis * e.dis
        + (iterations - i + 1) * w.dc * (w.dct * e.dct + w.dcf * e.dcf)
        + w.net * e.net
        + w.pen * e.pen
        + w.limit * e.limit
        + w.scene * e.scene
    )
