"""Object-side structures built once per DCoG run, and the nearest-neighbour queries of each step.

The object cloud does not move during a run, so its KD-tree and its per-class subsets are built
once. Per iteration: finger-region vertices query the object tree (E_dcf); for E_pen only object
points near a hand can be inside it, so each candidate's hand gets a KD-tree that the object
points query with an upper bound (most miss at once), and between these exact refreshes each
point's nearest vertex is walked over the mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor

#: Object points further than this from every hand vertex are taken to be outside the hand: finger
#: radii are under 1 cm, and a point 1.2 cm deep in the palm is a failed grasp anyway.
PEN_RADIUS_M = 0.012


def neighbour_table(faces: np.ndarray, num_vertices: int) -> np.ndarray:
    """(V, D) each vertex and its one-ring neighbours, padded by repeating the vertex itself."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.unique(np.concatenate([e, e[:, ::-1]]), axis=0)
    nbrs = [[v] for v in range(num_vertices)]
    for a, b in e:
        nbrs[a].append(b)
    D = max(len(n) for n in nbrs)
    return np.asarray([n + [n[0]] * (D - len(n)) for n in nbrs], dtype=np.int64)


def refine_nearest(points: Tensor, hands: Tensor, nearest_idx: Tensor, table: Tensor, steps: int = 1) -> Tensor:
    """Walk each point's nearest-vertex guess downhill over the hand's one-ring neighbourhoods.

    points: (B, M, 3); hands: (B, V, 3); nearest_idx: (B, M); table: (V, D) from
    :func:`neighbour_table`. Exact while the hand moves less than an edge between refreshes.
    """
    with torch.no_grad():
        B, M = nearest_idx.shape
        idx = nearest_idx
        for _ in range(steps):
            cand = table[idx]  # (B, M, D)
            pos = hands.gather(1, cand.reshape(B, -1, 1).expand(-1, -1, 3)).reshape(B, M, -1, 3)
            best = ((pos - points[:, :, None]) ** 2).sum(-1).argmin(-1, keepdim=True)
            idx = cand.gather(2, best)[..., 0]
        return idx


@dataclass
class ObjectIndex:
    """points: (N, 3) tensor, metres, internal frame; labels: (N,) int64 numpy;
    contacts: per finger (thumb..pinky) the (N_c, 3) tensor of its class or None."""

    points: Tensor
    points_np: np.ndarray
    labels: np.ndarray
    tree: cKDTree
    contacts: list[Tensor | None]

    @classmethod
    def build(cls, points: np.ndarray, labels: np.ndarray, dtype: torch.dtype, device: torch.device) -> ObjectIndex:
        pts = torch.as_tensor(points, dtype=dtype, device=device)
        contacts = [
            pts[torch.as_tensor(labels == c, device=device)] if np.any(labels == c) else None for c in range(1, 6)
        ]
        return cls(pts, np.asarray(points, dtype=np.float64), labels, cKDTree(points), contacts)

    def nearest_points(self, queries: Tensor) -> Tensor:
        """(B, M, 3) queries -> (B, M, 3) their nearest object points (no gradient to the object)."""
        q = queries.detach().reshape(-1, 3).cpu().numpy()
        _, idx = self.tree.query(q, k=1, workers=1)
        return self.points[torch.as_tensor(idx, device=self.points.device)].reshape(queries.shape)

    def penetration_candidates(self, hands: Tensor, radius: float = PEN_RADIUS_M) -> tuple[Tensor, Tensor, Tensor]:
        """Object points within ``radius`` of each candidate hand, with their nearest hand vertex.

        hands: (B, V, 3). Each hand gets a KD-tree; the object's points query it with an upper
        bound, so points far from the hand cost little. Returns (points (B, M, 3), nearest_idx
        (B, M), valid (B, M)), padded to the largest count M over B (M >= 1).
        """
        h = hands.detach().cpu().numpy()
        per = []
        for b in range(h.shape[0]):
            d, idx = cKDTree(h[b]).query(self.points_np, k=1, distance_upper_bound=radius, workers=1)
            hit = np.isfinite(d)
            per.append((np.flatnonzero(hit), idx[hit]))
        M = max(1, max(len(p) for p, _ in per))
        B = h.shape[0]
        pidx = np.zeros((B, M), dtype=np.int64)
        vidx = np.zeros((B, M), dtype=np.int64)
        valid = np.zeros((B, M), dtype=bool)
        for b, (p, v) in enumerate(per):
            pidx[b, : len(p)] = p
            vidx[b, : len(v)] = v
            valid[b, : len(p)] = True
        dev = self.points.device
        pts = self.points[torch.as_tensor(pidx, device=dev)]
        return pts, torch.as_tensor(vidx, device=dev), torch.as_tensor(valid, device=dev)
