"""What a single camera view says about the object's unseen back, and the space behind it.

A cloud seen from one camera is the object's near side. Most objects people grasp (cans,
bottles, boxes, balls, many tools) are close to symmetric about the surface where the camera's
rays graze them, the silhouette's rim: a can seen from the side is as deep behind its rim as in
front of it (Bohg et al., "Mind the gap", 2011, complete clouds by symmetry for grippers).
:func:`back_depths` reflects each seen point along its own ray through the middle of the ray's
chord, read off a sphere fitted to the rim (a grazing ray is a chord of length 0 at its rim
point); this holds under perspective, where a near camera sees the rim well in front of a round
object's middle. A single flat face seen square on says nothing of depth; the object is then
taken to be as deep as the face is narrow. :func:`ray_completion` turns the depths into points,
a guessed back that gives DCoG a far side.

Between the visible surface and the guessed back lies object. :class:`OcclusionGrid` is a depth
image of the view (a pinhole looking at the cloud's centroid, cells about a point's
nearest-neighbour distance wide, small gaps closed, larger ones left open) with that occupied
slab behind each cell, and :func:`occluded_depth` measures how deep a point lies inside it;
E_scene (:mod:`model.dcog.scene`) pushes hand vertices out of it, and E_pen keeps them out of
the completed cloud, so the hand does not close through the unseen object. Outside the
silhouette nothing is known to be occupied: fingers may wrap round the sides.

Frames and units: metres, DCoG's internal frame (centred at the cloud's centroid), unless a
function says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
from scipy import ndimage
from scipy.spatial import cKDTree
from torch import Tensor

from ..errors import InputError

#: A vertex this close behind the visible surface is touching it (E_pen's business), not inside.
SURFACE_TOLERANCE_M = 0.003
#: The slab behind a visible point is at least this deep (a thin rim still has some body).
MIN_THICKNESS_M = 0.005
#: The silhouette is drawn on cells this many point spacings wide, so that no cell inside it is empty.
SILHOUETTE_CELL_SPACINGS = 3.0
#: The rim's sphere is refitted without points further from it than this many median residuals.
RIM_TRIM = 3.0
MAX_CELLS = 256
NEIGHBOURS = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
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
        # Points seen at random lie closer to their nearest neighbour than their mean spacing, so
        # these cells leave much of a silhouette empty and the slab covers only part of the object
        # behind what was seen. That is meant: the guessed back is not sure enough to keep the
        # hand out of everywhere behind the view, and wider cells that fill the silhouette make
        # worse grasps.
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


def rim_points(q: np.ndarray) -> np.ndarray:
    """q: (N, 3) seen points, camera frame -> (R,) indices of the rim of the silhouette: in each
    cell of its outline (holes inside it filled), the deepest point, the one nearest where the
    camera's rays graze a convex surface."""
    ab = q[:, :2] / q[:, 2:]
    extent = max(float(np.ptp(ab, axis=0).max()), 1e-12)
    # Points on one ray (a noisy sensor's repeated returns) lie 0 apart in the image: the spacing
    # is read between distinct image positions.
    distinct = np.unique(np.round(ab / (1e-6 * extent)), axis=0) * (1e-6 * extent)
    gaps = cKDTree(distinct).query(distinct, k=min(4, len(distinct)))[0][:, 1:].ravel()
    gaps = gaps[gaps > 0]
    cell = SILHOUETTE_CELL_SPACINGS * float(np.median(gaps)) if len(gaps) else extent
    cell = max(cell, extent / MAX_CELLS)
    ij = np.floor((ab - ab.min(0)) / cell).astype(int) + 1
    occupied = np.zeros(tuple(ij.max(0) + 2), dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    solid = ndimage.binary_fill_holes(occupied)
    outline = solid & ~ndimage.binary_erosion(solid)
    on = np.flatnonzero(outline[ij[:, 0], ij[:, 1]])
    key = ij[on, 0] * occupied.shape[1] + ij[on, 1]
    order = np.lexsort((-q[on, 2], key))  # by cell, deepest first
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return on[order][first]


def back_depths(q: np.ndarray, unit_m: float = 1.0) -> np.ndarray:
    """q: (N, 3) the seen points in the camera frame (caller units, ``unit_m`` metres each) ->
    (N,) how far from the camera each point's ray leaves the object: the point reflected through
    the middle of the ray's chord, at least MIN_THICKNESS_M behind it.

    A ray along the unit direction d meets a sphere of centre c in a chord whose middle lies at
    distance d . c; a ray grazing the rim is a chord of length 0 at the rim point. So c is fitted
    to the rim (d_i . c = |r_i|, least squares, trimmed) and every chord's middle read off it:
    exact for a sphere, close for cans, boxes and bottles, whose rims curve less."""
    dist = np.linalg.norm(q, axis=1)
    d = q / dist[:, None]
    rim = rim_points(q)
    if len(rim) < 3:
        rim = np.arange(len(q))
    keep = np.ones(len(rim), dtype=bool)
    for _ in range(2):  # the rim of a can's lid is off the surface of its sides: trim and refit
        c = np.linalg.lstsq(d[rim][keep], dist[rim][keep], rcond=None)[0]
        res = np.abs(d[rim] @ c - dist[rim])
        keep = res <= max(RIM_TRIM * float(np.median(res)), 1e-9)
    middle = d @ c
    sv = np.linalg.svd(q - q.mean(0), compute_uv=False)
    if sv[2] < FLAT_VIEW * sv[1]:
        # One flat face seen square on says nothing of depth: take the object as deep as the face
        # is narrow (a box's face, a can's lid).
        middle = np.maximum(middle, dist + float(np.ptp(q[:, :2], axis=0).min()) / 2)
    return np.maximum(2 * middle - dist, dist + MIN_THICKNESS_M / unit_m)


class BackGuess(Protocol):
    """Anything that guesses a view's back as :func:`back_depths` does (a learned one:
    :class:`model.completion.weights.LearnedCompletion`)."""

    def back_depths(self, q: np.ndarray, unit_m: float = 1.0) -> np.ndarray: ...


def _backs(q: np.ndarray, unit_m: float = 1.0, guess: BackGuess | None = None) -> np.ndarray:
    """q: (N, 3) seen points, camera frame -> (N, 3) each moved along its ray to its back depth
    (``guess``'s, or :func:`back_depths`'s when None), camera frame."""
    depth = back_depths(q, unit_m) if guess is None else guess.back_depths(q, unit_m)
    return q * (depth / np.linalg.norm(q, axis=1))[:, None]


def ray_completion(
    points: np.ndarray, camera: np.ndarray, unit_m: float = 1.0, guess: BackGuess | None = None
) -> np.ndarray:
    """points: (N, 3) what one camera saw; camera: (3,) (same frame and units, ``unit_m`` metres
    each) -> (N, 3) each point moved along its ray to where the ray leaves the object, as
    ``guess`` (a learned completion) says, or the rim sphere (:func:`back_depths`) when None: the
    guessed back."""
    c = np.asarray(camera, dtype=np.float64)
    rot, q = camera_frame(np.asarray(points, dtype=np.float64), c)
    return _backs(q, unit_m, guess) @ rot + c


@dataclass(frozen=True)
class OcclusionGrid:
    """The depth image as tensors, with the occupied slab behind each cell. camera: (3,);
    rotation: (3, 3); origin: (2,); cell; depth: (H, W) as :class:`DepthImage`; back: (H, W) the
    depth where the slab ends: the deepest back point of the cell (the guessed back), at least
    MIN_THICKNESS_M behind the seen surface."""

    camera: Tensor
    rotation: Tensor
    origin: Tensor
    cell: float
    depth: Tensor
    back: Tensor

    @classmethod
    def build(
        cls,
        points: np.ndarray,
        camera: np.ndarray,
        dtype=torch.float32,
        device="cpu",
        back: np.ndarray | None = None,
    ) -> OcclusionGrid:
        """points: (N, 3) the visible cloud; camera: (3,) where it was seen from; back: (M, 3) its
        guessed back when already made (:func:`ray_completion`; else it is made here), all in
        the internal frame, metres. Raises InputError when the camera sits inside the cloud or
        behind part of it."""
        image, q = DepthImage.of(points, camera)
        r = _backs(q) if back is None else (back - image.camera) @ image.rotation.T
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
