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

DIS_SCALE = 500.0
DCT_SCALE = 0.5 / 3.0
DCF_SCALE = 1.0 / 3.0
PEN_SCALE = 1e4


def drop(x: Tensor, p: float, generator: torch.Generator | None) -> Tensor:
    """Drop(x, p): zero each element with probability p and rescale the rest by 1/(1-p).

    Like inverted dropout, so the expected value is unchanged; ``generator`` makes it reproducible.
    """
    if p <= 0:
        return x
    keep = torch.rand(x.shape, generator=generator, device=x.device, dtype=x.dtype) >= p
    return x * keep / (1.0 - p)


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
    tips: list[Tensor],
    tip_normals: list[Tensor],
    contacts: list[Tensor | None],
    finger_weights: Tensor,
    p: float,
    generator: torch.Generator | None,
) -> TipTerms:
    """E_dis and E_dct.

    tips / tip_normals: per finger (thumb..pinky) the tip-region vertices and unit normals
    (B, n_c, 3); contacts: per finger the object points of that class (N_c, 3) or None when the
    class is empty; finger_weights: (5,) factors on E_dis.

    E_dis = 500 Σ_c w_c mean_i Drop(min_j |T_i^c − O_j^c|², p)
    E_dct = (0.5/3) Σ_c mean_i Drop(|N(T_i^c) − u(O_k^c − T_i^c)|², p), k the nearest of class c
    """
    B = tips[0].shape[0]
    dis = tips[0].new_zeros(B)
    dct = tips[0].new_zeros(B)
    sq = tips[0].new_zeros(B, 5)
    for c, (t, n, o) in enumerate(zip(tips, tip_normals, contacts, strict=True)):
        if o is None:
            continue
        k = nearest(t, o)
        nn = o[k]  # (B, n_c, 3)
        d = nn - t
        d2 = (d * d).sum(-1)
        sq[:, c] = d2.detach().mean(1)
        if finger_weights[c] > 0:
            dis = dis + finger_weights[c] * drop(d2, p, generator).mean(1)
        align = ((n - unit(d)) ** 2).sum(-1)
        dct = dct + drop(align, p, generator).mean(1)
    return TipTerms(DIS_SCALE * dis, DCT_SCALE * dct, sq)


def finger_energy(
    finger: Tensor, finger_normals: Tensor, nearest_points: Tensor, p: float, generator: torch.Generator | None
) -> Tensor:
    """E_dcf = (1/3) mean_i Drop(|N(F_i) − u(O_k̇ − F_i)|², p), k̇ the nearest object point.

    finger / finger_normals: (B, M, 3) finger-region vertices and unit normals; nearest_points:
    (B, M, 3) their nearest object points (found by the caller, e.g. with a KD-tree). -> (B,)
    """
    align = ((finger_normals - unit(nearest_points - finger)) ** 2).sum(-1)
    return DCF_SCALE * drop(align, p, generator).mean(1)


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
