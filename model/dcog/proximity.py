"""Object-side structures built once per DCoG run, and the nearest-neighbour queries of each step.

The object cloud does not move during a run, so its KD-tree and its per-class subsets are built
once. Per iteration, E_dcf's finger vertices query that tree (exact). For E_pen only object points
near a hand can be inside it: every few iterations each hand gets a KD-tree that the object points
inside its box query (with an upper bound, so points far from the hand cost little); in between,
each point's nearest vertex is walked over the mesh as the hand moves.

The finger queries are exact every iteration: DCoG's Adam steps move the fingers by about a
millimetre an iteration, more than the gap between a query's nearest and 8th-nearest points on a
3,000-point cloud, so a candidate list kept between iterations goes stale at once, and an
approximate walk over the cloud leaves queries on points that are not the nearest. E_pen walks
the mesh rather than keeping a short list of nearest vertices per object point, because the hand
slides along the object and the true nearest vertex soon leaves any fixed list.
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
#: The object tree's leaf size: E_dcf's queries sit 1-2 cm off the surface, where scipy's default
#: of 16 visits many leaves; larger leaves answer such queries sooner and near ones about as fast.
_LEAF = 64
#: Padding coordinate for classes with fewer points: far from anything, so never a nearest point.
_FAR = 1e3


@dataclass
class ObjectIndex:
    """points: (N, 3) tensor, metres, internal frame; labels: (N,) int64 numpy; tree: its KD-tree;
    contacts: (5, K, 3) per finger (thumb..pinky) the points of its class, padded to the largest
    class with far-away points; contact_mask: (5, K) bool, True for real points."""

    points: Tensor
    points_np: np.ndarray
    labels: np.ndarray
    tree: cKDTree
    contacts: Tensor
    contact_mask: Tensor

    @classmethod
    def build(cls, points: np.ndarray, labels: np.ndarray, dtype: torch.dtype, device: torch.device) -> ObjectIndex:
        pts_np = np.asarray(points, dtype=np.float64)
        groups = [np.flatnonzero(labels == c) for c in range(1, 6)]
        K = max(1, max(len(g) for g in groups))
        contacts = np.full((5, K, 3), _FAR)
        mask = np.zeros((5, K), dtype=bool)
        for c, g in enumerate(groups):
            contacts[c, : len(g)] = pts_np[g]
            mask[c, : len(g)] = True
        return cls(
            torch.as_tensor(pts_np, dtype=dtype, device=device),
            pts_np,
            labels,
            cKDTree(pts_np, leafsize=_LEAF),
            torch.as_tensor(contacts, dtype=dtype, device=device),
            torch.as_tensor(mask, device=device),
        )


def nearest_object_points(obj: ObjectIndex, queries: Tensor) -> Tensor:
    """(B, M, 3) queries -> (B, M) int64 ids of their nearest object points (no gradient)."""
    q = queries.detach().reshape(-1, 3).cpu().numpy()
    _, idx = obj.tree.query(q, k=1, workers=1)
    return torch.as_tensor(idx, device=obj.points.device).reshape(queries.shape[:-1])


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
    :func:`neighbour_table`. Exact while the hand moves less than an edge between searches.
    """
    with torch.no_grad():
        B, M = nearest_idx.shape
        D = table.shape[1]
        # Coordinates-major, so each gather and difference runs over contiguous rows (the skinning's
        # own layout, where this transpose is free).
        h = hands.transpose(1, 2)
        p = points.transpose(1, 2)[..., None]  # (B, 3, M, 1)
        idx = nearest_idx
        for _ in range(steps):
            cand = table[idx]  # (B, M, D)
            pos = h.gather(2, cand.reshape(B, 1, M * D).expand(B, 3, M * D)).view(B, 3, M, D)
            best = ((pos - p) ** 2).sum(1).argmin(-1, keepdim=True)
            idx = cand.gather(2, best)[..., 0]
        return idx


@dataclass
class PenetrationCandidates:
    """Object points near each hand and their nearest hand vertex, kept between searches.

    points: (B, M, 3) the points (padded); nearest_idx: (B, M) ids into the hand's vertices, walked
    over the mesh as the hand moves (:meth:`follow`); valid: (B, M) bool, False for padding.
    """

    points: Tensor
    nearest_idx: Tensor
    valid: Tensor

    @classmethod
    def search(cls, obj: ObjectIndex, hands: Tensor, radius: float = PEN_RADIUS_M) -> PenetrationCandidates:
        """hands: (B, V, 3). Each hand gets a KD-tree that the object points inside its box (grown by
        ``radius``) query with that upper bound. Padded to the largest count M over B (M >= 1)."""
        h = hands.detach().cpu().numpy()
        B = h.shape[0]
        lo, hi = h.min(1) - radius, h.max(1) + radius  # (B, 3)
        near_box = np.all((obj.points_np[None] >= lo[:, None]) & (obj.points_np[None] <= hi[:, None]), axis=2)
        per = []
        for b in range(B):
            pid = np.flatnonzero(near_box[b])
            d, idx = cKDTree(h[b]).query(obj.points_np[pid], k=1, distance_upper_bound=radius, workers=1)
            hit = np.isfinite(d)
            per.append((pid[hit], idx[hit]))
        M = max(1, max(len(p) for p, _ in per))
        pidx = np.zeros((B, M), dtype=np.int64)
        vidx = np.zeros((B, M), dtype=np.int64)
        valid = np.zeros((B, M), dtype=bool)
        for b, (p, v) in enumerate(per):
            pidx[b, : len(p)] = p
            vidx[b, : len(v)] = v
            valid[b, : len(p)] = True
        dev = obj.points.device
        return cls(
            obj.points[torch.as_tensor(pidx, device=dev)],
            torch.as_tensor(vidx, device=dev),
            torch.as_tensor(valid, device=dev),
        )

    def follow(self, hands: Tensor, table: Tensor) -> Tensor:
        """Walk every point's nearest vertex one step over the mesh to the hands (B, V, 3) as they
        are now, keep it, and return it (B, M)."""
        self.nearest_idx = refine_nearest(self.points, hands, self.nearest_idx, table)
        return self.nearest_idx
