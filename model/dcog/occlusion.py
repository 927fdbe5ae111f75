"""What a single camera view says about the object's unseen back, and the space behind it.

A cloud seen from one camera is the object's near side. Most objects people grasp (cans,
bottles, boxes, balls, many tools) are close to symmetric about their centre: the hidden side is
the seen side turned about that point. :func:`mirror_completion` finds the centre and reflects
the visible points through it, a guess at the back that gives the contact maps and DCoG a far
side to put fingers on (Bohg et al., "Mind the gap", 2011, complete clouds by symmetry for
grippers). The centre is the one that explains the view best: a reflected point can never lie in
front of the surface the camera saw, nor outside its silhouette, so of the centres behind the
silhouette's middle the shallowest that keeps the reflection hidden is taken (for a convex,
centrally symmetric object, its true centre). A single flat face seen square on says nothing of
depth; the object is then taken to be as deep as the face is narrow.

Between the visible surface and the guessed back lies object. :class:`OcclusionGrid` is a depth
image of the view (a pinhole looking at the cloud's centroid, one cell per point spacing, small
gaps closed) with that occupied slab behind each cell, and :func:`occluded_depth` measures how
deep a point lies inside it; E_scene (:mod:`model.dcog.scene`) pushes hand vertices out, so the
hand never closes through the unseen object. Outside the silhouette nothing is known to be
occupied: fingers may wrap round the sides.

Frames and units: metres, DCoG's internal frame (centred at the cloud's centroid), unless a
function says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor

from ..errors import InputError

#: A vertex this close behind the visible surface is touching it (E_pen's business), not inside.
SURFACE_TOLERANCE_M = 0.003
#: The slab behind a visible point is at least this deep (a thin rim still has some body).
MIN_THICKNESS_M = 0.005
#: A reflected point counts as seen (so the centre is wrong) this far in front of the surface.
SEEN_TOLERANCE_M = 0.004
MAX_CELLS = 256
NEIGHBOURS = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
#: The centre search: depths behind the silhouette's middle, and sideways shifts (a share of its width).
DEPTH_STEPS = 48
SHIFTS = np.linspace(-0.2, 0.2, 7)
#: A reflected point may fall this many cells outside the silhouette (its rim is ragged).
SILHOUETTE_SLACK_CELLS = 2
#: Centres whose reflection is contradicted by at most this much more than the best one's count as
#: consistent.
CONSISTENCY_SLACK = 0.02
#: A view whose points spread less than this across their plane (third over second principal
#: extent) is one flat face.
FLAT_VIEW = 0.05


@dataclass(frozen=True)
class DepthImage:
    """The view as a depth image, in numpy. rotation: (3, 3) rows x, y, z of the camera frame;
    camera: (3,); origin: (2,) the grid corner in image-plane coordinates (x/z, y/z); cell: a
    cell's side there; depth: (H, W) the nearest seen depth (camera z), +inf where nothing is."""

    camera: np.ndarray
    rotation: np.ndarray
    origin: np.ndarray
    cell: float
    depth: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, camera: np.ndarray) -> tuple[DepthImage, np.ndarray]:
        """-> (the image, the points in the camera frame (N, 3))."""
        c = np.asarray(camera, dtype=np.float64)
        rot, q = camera_frame(points, c)
        ab = q[:, :2] / q[:, 2:]
        spacing = float(np.median(cKDTree(ab).query(ab, k=2)[0][:, 1]))
        cell = max(1.5 * spacing, float(np.ptp(ab, axis=0).max()) / (MAX_CELLS - 4), 1e-9)
        origin = ab.min(0) - 2 * cell
        shape = tuple(np.floor((ab.max(0) + 2 * cell - origin) / cell).astype(int) + 1)
        depth = np.full(shape, np.inf)
        ij = np.floor((ab - origin) / cell).astype(int)
        np.minimum.at(depth, (ij[:, 0], ij[:, 1]), q[:, 2])
        return cls(c, rot, origin, cell, _close_gaps(depth)), q

    def cells(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q: (..., 3) camera frame -> (cell indices (..., 2), inside the image (...))."""
        z = q[..., 2]
        ab = q[..., :2] / np.maximum(z, 1e-9)[..., None]
        ij = np.floor((ab - self.origin) / self.cell).astype(int)
        H, W = self.depth.shape
        inside = (z > 0) & (ij[..., 0] >= 0) & (ij[..., 0] < H) & (ij[..., 1] >= 0) & (ij[..., 1] < W)
        return np.where(inside[..., None], ij, 0), inside


def camera_frame(points: np.ndarray, camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """-> (rotation (3, 3) rows x, y, z with z from the camera to the cloud's centroid, the points
    in that frame (N, 3), origin at the camera). Raises InputError when the camera sits at the
    cloud's centre or some points lie behind it."""
    p = np.asarray(points, dtype=np.float64)
    axis = p.mean(0) - camera
    dist = float(np.linalg.norm(axis))
    if dist < 1e-6:
        raise InputError("the camera lies at the object's centre; give where the sensor was", "camera")
    z = axis / dist
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z])
    q = (p - camera) @ rot.T
    behind = int((q[:, 2] <= 1e-3).sum())
    if behind:
        raise InputError(
            f"{behind} of {len(p)} points lie behind the camera or at it: a camera sees all its points "
            "(is it in the cloud's frame and units?)",
            "camera",
        )
    return rot, q


def _close_gaps(depth: np.ndarray, passes: int = 2, min_filled: int = 4) -> np.ndarray:
    """Fill an empty cell with the nearest depth around it when at least ``min_filled`` of its 8
    neighbours are filled: holes between sample points close, the silhouette barely grows."""
    d = depth.copy()
    for _ in range(passes):
        pad = np.pad(d, 1, constant_values=np.inf)
        H, W = d.shape
        around = np.stack([pad[1 + i : 1 + i + H, 1 + j : 1 + j + W] for i, j in NEIGHBOURS])
        filled = np.isfinite(around).sum(0)
        fill = ~np.isfinite(d) & (filled >= min_filled)
        d[fill] = around.min(0)[fill]
    return d


def _spread_back(back: np.ndarray, seen: np.ndarray, passes: int = 4) -> np.ndarray:
    """Cells of the silhouette that no reflected point fell in take the deepest back around them
    (the reflection is sparser than the cells)."""
    b = back.copy()
    for _ in range(passes):
        pad = np.pad(b, 1, constant_values=-np.inf)
        H, W = b.shape
        around = np.stack([pad[1 + i : 1 + i + H, 1 + j : 1 + j + W] for i, j in NEIGHBOURS]).max(0)
        fill = seen & ~np.isfinite(b) & np.isfinite(around)
        b[fill] = around[fill]
    return b


def _grown(mask: np.ndarray, cells: int) -> np.ndarray:
    """The mask grown by ``cells`` in every direction (a square structuring element)."""
    out = mask.copy()
    for _ in range(cells):
        pad = np.pad(out, 1)
        H, W = out.shape
        out = np.logical_or.reduce([pad[1 + i : 1 + i + H, 1 + j : 1 + j + W] for i, j in [(0, 0), *NEIGHBOURS]])
    return out


def symmetry_centre(image: DepthImage, q: np.ndarray) -> np.ndarray:
    """q: (N, 3) the seen points in the camera frame -> (3,) the centre (camera frame) whose
    reflection of them the view contradicts least: fewest reflected points in front of the seen
    surface or outside the silhouette; among equals, the shallowest."""
    lo, hi = q.min(0), q.max(0)
    mid, size = (lo + hi) / 2, hi - lo
    depths = np.linspace(np.median(q[:, 2]), hi[2] + size[:2].max(), DEPTH_STEPS)
    sub = q[:: max(1, len(q) // 1000)]
    near = _grown(np.isfinite(image.depth), SILHOUETTE_SLACK_CELLS)
    centres, bad = [], []
    for dx in SHIFTS * size[0]:
        for dy in SHIFTS * size[1]:
            c = np.stack([np.full_like(depths, mid[0] + dx), np.full_like(depths, mid[1] + dy), depths], 1)
            r = 2 * c[:, None] - sub[None]  # (depths, n, 3)
            ij, inside = image.cells(r)
            d = image.depth[ij[..., 0], ij[..., 1]]
            centres.append(c)
            outside = ~inside | ~near[ij[..., 0], ij[..., 1]]
            seen = np.isfinite(d) & (r[..., 2] < d - SEEN_TOLERANCE_M)
            bad.append((outside | seen).mean(1))
    centres, bad = np.concatenate(centres), np.concatenate(bad)
    # A centre deeper than the true one also hides its reflection: take the shallowest that is
    # about as consistent as the best.
    ok = bad <= bad.min() + CONSISTENCY_SLACK
    centre = centres[ok][np.argmin(centres[ok, 2])]
    sv = np.linalg.svd(q - q.mean(0), compute_uv=False)
    if sv[2] < FLAT_VIEW * sv[1]:
        # One flat face seen square on says nothing of depth: take the object as deep as the face
        # is narrow (a box's face, a can's lid).
        centre[2] = max(centre[2], float(np.median(q[:, 2])) + float(np.ptp(q[:, :2], axis=0).min()) / 2)
    return centre


def mirror_completion(points: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """points: (N, 3) what one camera saw; camera: (3,) (same frame and units) -> (N, 3) their
    reflections through the object's estimated centre (:func:`symmetry_centre`): the guessed back."""
    image, q = DepthImage.of(points, camera)
    return (2 * symmetry_centre(image, q) - q) @ image.rotation + image.camera


@dataclass(frozen=True)
class OcclusionGrid:
    """The depth image as tensors, with the occupied slab behind each cell. camera: (3,);
    rotation: (3, 3); origin: (2,); cell; depth: (H, W) as :class:`DepthImage`; back: (H, W) the
    depth where the slab ends: the deepest reflected point of the cell (the guessed back), at
    least MIN_THICKNESS_M behind the seen surface."""

    camera: Tensor
    rotation: Tensor
    origin: Tensor
    cell: float
    depth: Tensor
    back: Tensor

    @classmethod
    def build(
        cls, points: np.ndarray, camera: np.ndarray, dtype=torch.float32, device="cpu", back: np.ndarray | None = None
    ) -> OcclusionGrid:
        """points: (N, 3) the visible cloud; camera: (3,) where it was seen from; back: (M, 3) its
        guessed back when already made (:func:`mirror_completion`; else it is made here), all in
        the internal frame, metres. Raises InputError when the camera sits inside the cloud or
        behind part of it."""
        image, q = DepthImage.of(points, camera)
        r = 2 * symmetry_centre(image, q) - q if back is None else (back - image.camera) @ image.rotation.T
        ij, inside = image.cells(r)
        back = np.full(image.depth.shape, -np.inf)
        np.maximum.at(back, (ij[inside, 0], ij[inside, 1]), r[inside, 2])
        back = np.maximum(_spread_back(back, np.isfinite(image.depth)), image.depth + MIN_THICKNESS_M)

        def t(a):
            return torch.as_tensor(np.asarray(a), dtype=dtype, device=device)

        return cls(t(image.camera), t(image.rotation), t(image.origin), image.cell, t(image.depth), t(back))


def occluded_depth(v: Tensor, grid: OcclusionGrid) -> Tensor:
    """v: (B, V, 3) points (hand vertices) -> (B, V) how far each lies inside the occupied slab
    behind the visible surface, metres (0 outside it): the distance to its nearer face, so the
    gradient pushes a point out towards the camera or out of the back. Differentiable in v's
    depth along the camera axis; which cell a point falls in is piecewise constant."""
    q = (v - grid.camera) @ grid.rotation.T
    z = q[..., 2]
    ab = q[..., :2] / z.clamp_min(1e-6)[..., None]
    ij = torch.floor((ab - grid.origin) / grid.cell).long()
    H, W = grid.depth.shape
    inside_grid = (z > 0) & (ij[..., 0] >= 0) & (ij[..., 0] < H) & (ij[..., 1] >= 0) & (ij[..., 1] < W)
    ij = torch.where(inside_grid[..., None], ij, torch.zeros_like(ij))
    d = grid.depth[ij[..., 0], ij[..., 1]]
    front = z - d - SURFACE_TOLERANCE_M
    back = grid.back[ij[..., 0], ij[..., 1]] - z - SURFACE_TOLERANCE_M
    deep = torch.minimum(front, back)
    return torch.where(inside_grid & torch.isfinite(d) & (deep > 0), deep, torch.zeros_like(z))
