"""The inside of a cloud of a closed surface, as a depth field the hand keeps out of.

E_pen (GrainGrasp Eq. 6) counts object points inside the hand. A finger that has passed through
the surface and lies deeper than its own radius holds no object point, so E_pen no longer sees it,
and a thumb can rest in the middle of a thick book. The inside is known from the points alone,
without normals: on a voxel grid, the cells near a point form a shell, and a cell lies inside the
object when the shell blocks it along all six axis directions (a ray from inside must cross the
surface, a ray from outside escapes on some side). A gap in the shell then lets out the one row of
cells it lines up with, rather than the whole inside. :class:`InteriorGrid` holds each inside
cell's distance to the nearest cloud point, and :func:`interior_depth` reads it at the hand's
vertices by trilinear interpolation, so that its gradient points to the nearest surface. One
camera's view, or an object on a table seen from above, is open on its unseen side: rays escape
there and no cell is inside. A deep cavity open only along a diagonal (a cup at 45 degrees) is
taken for inside, and the hand stays out of it.

Frames and units: DCoG's internal frame (centred at the cloud's centroid), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy import ndimage
from scipy.spatial import cKDTree
from torch import Tensor

#: A cell is this share of the median distance to a point's 8th nearest neighbour, about the mean
#: spacing of a uniformly sampled surface (0.63 of it, for points strewn at random); with the
#: shell a cell thicker on every side, a ray then crosses a sampled surface without meeting the
#: shell less than once in a thousand.
CELL_SHARE = 0.6
#: At most this many cells along an axis (cells grow for clouds too large for it).
MAX_CELLS = 160
#: A cloud with fewer points than this is too sparse to tell an inside.
MIN_POINTS = 200
#: A vertex this close inside the surface is touching it (E_pen's business), not inside.
TOLERANCE_M = 0.003


@dataclass(frozen=True)
class InteriorGrid:
    """The grid lies along the cloud's principal axes, centred on its box there, so that rotating
    the cloud rotates the grid with it. to_cells: (3, 3) and offset: (3,): x · to_cells + offset
    is a point's position in cells, cell (i, j, k) centred at (i, j, k); depth: (X, Y, Z) each
    inside cell's distance to the nearest cloud point less TOLERANCE_M, 0 elsewhere (metres);
    hot: (X − 1, Y − 1, Z − 1) bool, the blocks of 2 x 2 x 2 cells with some depth (what a point
    between their centres reads). The lookups run in numpy (float64); the tensors to_cells_t and
    offset_t carry the interpolation's gradient, in the hand's dtype and device."""

    to_cells: np.ndarray
    offset: np.ndarray
    depth: np.ndarray
    hot: np.ndarray
    to_cells_t: Tensor
    offset_t: Tensor

    @classmethod
    def build(cls, points: np.ndarray, dtype=torch.float32, device="cpu") -> InteriorGrid | None:
        """points: (N, 3) the cloud, metres -> its inside, or None when no cell is inside."""
        p = np.asarray(points, dtype=np.float64)
        if len(p) < MIN_POINTS:
            return None
        spacing = float(np.median(cKDTree(p).query(p, k=9)[0][:, 8]))
        centre = p.mean(0)
        rotation = np.linalg.svd(p - centre, full_matrices=False)[2]
        q = (p - centre) @ rotation.T
        lo, hi = q.min(0), q.max(0)
        cell = max(CELL_SHARE * spacing, float((hi - lo).max()) / (MAX_CELLS - 7), 1e-4)
        # Cells symmetric about the box's centre (an axis's sign flip maps them onto themselves),
        # with empty cells round the cloud so that rays leave the shell.
        half = np.ceil((hi - lo) / 2 / cell).astype(int) + 3
        origin = (lo + hi) / 2 - half * cell
        occupied = np.zeros(2 * half + 1, dtype=bool)
        occupied[tuple(np.floor((q - origin) / cell + 0.5).astype(int).T)] = True
        shell = ndimage.binary_dilation(occupied, structure=np.ones((3, 3, 3), dtype=bool))
        # A shell cell just outside the surface is blocked by the shell cell beyond it: only the
        # cells clear of the shell are told inside or outside.
        inside = blocked_all_ways(shell) & ~shell
        if not inside.any():
            return None
        depth = np.zeros(occupied.shape)
        nearest = cKDTree(q).query(origin + np.argwhere(inside) * cell, k=1)[0]
        depth[inside] = np.maximum(nearest - TOLERANCE_M, 0.0)
        n = np.asarray(depth.shape) - 1
        hot = np.zeros(n, dtype=bool)
        for o in np.ndindex(2, 2, 2):
            hot |= depth[o[0] : o[0] + n[0], o[1] : o[1] + n[1], o[2] : o[2] + n[2]] > 0
        to_cells, offset = rotation.T / cell, -(centre @ rotation.T + origin) / cell

        def t(a):
            return torch.as_tensor(a, dtype=dtype, device=device)

        return cls(to_cells, offset, depth, hot, t(to_cells), t(offset))


#: The eight corners of a block, as offsets along each axis.
_CORNERS = np.array(list(np.ndindex(2, 2, 2)))


def interior_depth(v: Tensor, grid: InteriorGrid) -> Tensor:
    """v: (B, V, 3) points (hand vertices) -> (B, V) their depth inside the object, metres: the
    grid's depth interpolated trilinearly (0 outside the grid). Differentiable in v. Only the
    points in a block of cells with some depth are interpolated; a hand outside costs one lookup
    per vertex."""
    B, V, _ = v.shape
    flat = v.reshape(-1, 3)
    c = flat.detach().cpu().numpy().astype(np.float64) @ grid.to_cells + grid.offset
    i0 = np.floor(c).astype(np.int64)
    n = np.asarray(grid.hot.shape)
    ok = ((i0 >= 0) & (i0 < n)).all(1)
    ids = np.flatnonzero(ok)
    ids = ids[grid.hot[tuple(i0[ids].T)]]
    out = v.new_zeros(B * V)
    if len(ids) == 0:
        return out.view(B, V)
    corner = i0[ids][:, None] + _CORNERS  # (P, 8, 3)
    d = torch.as_tensor(grid.depth[tuple(corner.transpose(2, 0, 1))], dtype=v.dtype, device=v.device)
    at = torch.as_tensor(ids, device=v.device)
    f = flat[at] @ grid.to_cells_t + grid.offset_t - torch.as_tensor(i0[ids], dtype=v.dtype, device=v.device)
    w = torch.stack([1 - f, f], dim=-1)  # (P, 3, 2): each axis's weight for offsets 0 and 1
    w = (w[:, 0, :, None, None] * w[:, 1, None, :, None] * w[:, 2, None, None, :]).reshape(-1, 8)
    return out.index_put((at,), (w * d).sum(1)).view(B, V)


def blocked_all_ways(shell: np.ndarray) -> np.ndarray:
    """shell: (X, Y, Z) bool occupied cells -> (X, Y, Z) bool: the cells with an occupied cell
    strictly beyond them along each of ±x, ±y, ±z."""
    out = np.ones_like(shell)
    for axis in range(3):
        ahead = np.flip(np.logical_or.accumulate(np.flip(shell, axis), axis), axis)  # at or beyond
        behind = np.logical_or.accumulate(shell, axis)
        n = shell.shape[axis]
        beyond = np.zeros_like(shell)
        before = np.zeros_like(shell)
        idx = [slice(None)] * 3
        src = [slice(None)] * 3
        idx[axis], src[axis] = slice(0, n - 1), slice(1, n)
        beyond[tuple(idx)] = ahead[tuple(src)]
        before[tuple(src)] = behind[tuple(idx)]
        out &= beyond & before
    return out
