"""Object clouds from one depth image: back-projection, the table plane, and the object on it.

A depth image is a 16-bit PNG in millimetres or a float32 ``.npy`` in metres (0, NaN or Inf: no
reading), read with Pillow. With pinhole intrinsics (fx, fy, cx, cy in pixels) every valid pixel
becomes a point in the camera's frame (OpenCV's: x right, y down, z forward, metres; the camera
is at the origin). The dominant plane, found by RANSAC, is the table: its normal is turned towards
the camera, so the object is on the normal's side. The object is the mask's pixels when a mask
comes with the image (non-zero = object), else the connected cluster of points above the table
nearest the image centre.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import PurePath

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import InputError

#: RANSAC: a point within this of the plane is on it (metres), and tries.
PLANE_TOLERANCE_M = 0.006
PLANE_TRIES = 300
#: A plane holding fewer than this share of the points is not taken for a table.
MIN_TABLE_SHARE = 0.15
#: Points this high above the table, at least, belong to what stands on it (metres).
ABOVE_TABLE_M = 0.008
#: The fewest points an object may have.
MIN_OBJECT_POINTS = 64
#: Points handed to DCoG at most (a random, seeded subset).
MAX_POINTS = 3000
FORMATS = ("png", "npy")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels: focal lengths fx, fy and the principal point cx, cy."""

    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def of(cls, d) -> Intrinsics:
        """From a mapping {fx, fy, cx, cy} or 4 numbers; InputError naming the field."""
        names = ("fx", "fy", "cx", "cy")
        if not isinstance(d, dict):
            try:
                d = dict(zip(names, [float(x) for x in d], strict=True))
            except (TypeError, ValueError):
                raise InputError("intrinsics must be {fx, fy, cx, cy} (pixels)", "intrinsics") from None
        missing = [n for n in names if n not in d]
        if missing:
            raise InputError(f"intrinsics needs fx, fy, cx and cy (pixels); missing {', '.join(missing)}", "intrinsics")
        vals = {}
        for n in names:
            try:
                vals[n] = float(d[n])
            except (TypeError, ValueError):
                raise InputError(f"intrinsics.{n} must be a number, got {d[n]!r}", f"intrinsics.{n}") from None
            if not np.isfinite(vals[n]):
                raise InputError(f"intrinsics.{n} must be finite", f"intrinsics.{n}")
        for n in ("fx", "fy"):
            if vals[n] <= 0:
                raise InputError(
                    f"intrinsics.{n} must be positive (a focal length in pixels), got {vals[n]}", f"intrinsics.{n}"
                )
        return cls(**vals)


def _format(name: str) -> str:
    fmt = PurePath(name).suffix.lower().lstrip(".") or name.lower()
    if fmt not in FORMATS:
        raise InputError(f"{name!r}: a depth image is a 16-bit .png (millimetres) or a float32 .npy (metres)", "depth")
    return fmt


def read_depth(data: bytes, name: str, units: str | None = None) -> np.ndarray:
    """data: the file's bytes; name: its file name or format ('png', 'npy'); units: 'mm' or 'm'
    (default: mm for a PNG, m for a .npy) -> (H, W) float64 metres, 0 where there is no reading."""
    fmt = _format(name)
    if units not in (None, "mm", "m"):
        raise InputError(f"depth_units must be 'mm' or 'm', got {units!r}", "depth_units")
    if fmt == "png":
        from PIL import Image, UnidentifiedImageError

        try:
            img = Image.open(io.BytesIO(data))
            img.load()
        except (UnidentifiedImageError, OSError, ValueError) as exc:
            raise InputError(f"could not read the depth PNG ({exc})", "depth") from None
        if img.mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise InputError(
                f"a depth PNG must be 16-bit greyscale (millimetres), this one is mode {img.mode!r}", "depth"
            )
        d = np.asarray(img, dtype=np.float64) * (0.001 if units in (None, "mm") else 1.0)
    else:
        try:
            a = np.load(io.BytesIO(data), allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise InputError(f"could not read the depth .npy ({exc})", "depth") from None
        if a.dtype.kind != "f":
            raise InputError(f"a depth .npy must be float32 (metres), got dtype {a.dtype}", "depth")
        d = a.astype(np.float64) * (0.001 if units == "mm" else 1.0)
    if d.ndim != 2 or min(d.shape) < 8:
        raise InputError(f"a depth image must be 2-D (H, W), at least 8 x 8; got shape {d.shape}", "depth")
    d = np.where(np.isfinite(d), d, 0.0)
    if (d < 0).any():
        raise InputError(f"depth must not be negative ({int((d < 0).sum())} pixels are)", "depth")
    if not (d > 0).any():
        raise InputError("the depth image has no reading: every pixel is 0", "depth")
    return d


def read_mask(data: bytes, name: str, shape: tuple[int, int]) -> np.ndarray:
    """A mask PNG or .npy the size of the depth image -> (H, W) bool, True for the object."""
    suffix = PurePath(name).suffix.lower()
    try:
        if suffix == ".npy":
            m = np.load(io.BytesIO(data), allow_pickle=False)
        else:
            from PIL import Image

            m = np.asarray(Image.open(io.BytesIO(data)))
    except Exception as exc:  # Pillow and numpy raise many types on a corrupt file
        raise InputError(f"could not read the mask ({type(exc).__name__}: {exc})", "mask") from None
    if m.ndim == 3:
        m = m.any(-1)
    if m.shape != tuple(shape):
        raise InputError(
            f"the mask is {m.shape[1]} x {m.shape[0]} but the depth image is {shape[1]} x {shape[0]}", "mask"
        )
    m = m != 0
    if not m.any():
        raise InputError("the mask is empty: mark the object's pixels non-zero", "mask")
    return m


def back_project(depth: np.ndarray, k: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """depth: (H, W) metres -> (points (M, 3) camera frame, metres; pixels (M, 2) row, column) of
    the pixels with a reading."""
    rows, cols = np.nonzero(depth > 0)
    z = depth[rows, cols]
    x = (cols - k.cx) * z / k.fx
    y = (rows - k.cy) * z / k.fy
    return np.stack([x, y, z], 1), np.stack([rows, cols], 1)


def fit_plane(points: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """RANSAC -> (unit normal towards the camera at the origin, a point on it, inliers (M,) bool),
    or None when no plane holds MIN_TABLE_SHARE of the points."""
    rng = np.random.default_rng(seed)
    best, best_in = None, None
    for _ in range(PLANE_TRIES):
        a, b, c = points[rng.choice(len(points), 3, replace=False)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-12:
            continue
        n = n / np.linalg.norm(n)
        inl = np.abs((points - a) @ n) < PLANE_TOLERANCE_M
        if best_in is None or inl.sum() > best_in.sum():
            best, best_in = (n, a), inl
    if best is None or best_in.mean() < MIN_TABLE_SHARE:
        return None
    # Refit on the inliers (least squares), then face the camera.
    p = points[best_in]
    centre = p.mean(0)
    n = np.linalg.svd(p - centre, full_matrices=False)[2][2]
    if n @ (0 - centre) < 0:
        n = -n
    return n, centre, np.abs((points - centre) @ n) < PLANE_TOLERANCE_M


@dataclass(frozen=True)
class DepthObject:
    """points: (N, 3) the object, camera frame, metres; plane: (normal, point) of the table (the
    normal towards the camera), or None; notes: what was found."""

    points: np.ndarray
    plane: tuple[np.ndarray, np.ndarray] | None
    notes: list[str] = field(default_factory=list)

    def sensor(self, camera=None, support_plane: dict | None = None) -> tuple[list[float], dict | None]:
        """(camera, support plane {"normal", "point"}): the ones a request gives, else this
        image's: the camera at the origin of its frame and the fitted table."""
        if camera is None:
            camera = [0.0, 0.0, 0.0]
        if support_plane is None and self.plane is not None:
            support_plane = {"normal": self.plane[0].tolist(), "point": self.plane[1].tolist()}
        return list(camera), support_plane


def object_from_depth(
    depth: np.ndarray, k: Intrinsics, mask: np.ndarray | None = None, seed: int = 0, max_points: int = MAX_POINTS
) -> DepthObject:
    """The object in one depth image (see the module docstring). Raises InputError when nothing
    but the table is seen."""
    pts, pix = back_project(depth, k)
    H, W = depth.shape
    notes = [f"depth image {W} x {H}: {len(pts)} pixels with a reading"]
    on_object = None if mask is None else mask[pix[:, 0], pix[:, 1]]
    table = fit_plane(pts if on_object is None else pts[~on_object], seed) if len(pts) >= 3 else None
    plane = None if table is None else (table[0], table[1])
    if plane is not None:
        notes.append(f"a table plane was fitted (normal {np.round(plane[0], 3).tolist()} in the camera frame)")
    if on_object is not None:
        obj = pts[on_object]
        notes.append(f"the object is the mask's {len(obj)} pixels with a reading")
    else:
        height = np.full(len(pts), np.inf) if plane is None else (pts - plane[1]) @ plane[0]
        free = height > ABOVE_TABLE_M
        obj = _nearest_cluster(pts[free], pix[free], k)
        notes.append(f"the object is the cluster of {len(obj)} points nearest the image centre (no mask given)")
    if len(obj) < MIN_OBJECT_POINTS:
        raise InputError(
            f"the object has {len(obj)} points with a reading; at least {MIN_OBJECT_POINTS} are needed "
            "(send a mask, or a closer view)",
            "mask" if mask is not None else "depth",
        )
    if len(obj) > max_points:
        obj = obj[np.sort(np.random.default_rng(seed).choice(len(obj), max_points, replace=False))]
        notes.append(f"{max_points} of its points are used")
    return DepthObject(obj, plane, notes)


def read_object(
    data: bytes,
    name: str,
    intrinsics,
    mask: bytes | None = None,
    mask_name: str = "mask.png",
    units: str | None = None,
    seed: int = 0,
) -> DepthObject:
    """The object in a depth image file (:func:`read_depth`, :func:`read_mask`,
    :func:`object_from_depth`); intrinsics: {fx, fy, cx, cy} or 4 numbers."""
    k = Intrinsics.of(intrinsics)
    depth = read_depth(data, name, units)
    m = None if mask is None else read_mask(mask, mask_name, depth.shape)
    return object_from_depth(depth, k, m, seed=seed)


def _nearest_cluster(pts: np.ndarray, pix: np.ndarray, k: Intrinsics) -> np.ndarray:
    """The connected cluster (neighbours within 3 point spacings) whose pixels' mean lies nearest
    the principal point."""
    if len(pts) < MIN_OBJECT_POINTS:
        raise InputError("nothing stands above the table in this depth image (send a mask)", "depth")
    tree = cKDTree(pts)
    spacing = float(np.median(tree.query(pts, k=2)[0][:, 1]))
    pairs = tree.query_pairs(3 * max(spacing, 1e-4), output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts)))
    _, label = connected_components(graph, directed=False)
    sizes = np.bincount(label)
    best, best_d = None, np.inf
    for c in np.nonzero(sizes >= MIN_OBJECT_POINTS)[0]:
        r, col = pix[label == c].mean(0)
        d = np.hypot(r - k.cy, col - k.cx)
        if d < best_d:
            best, best_d = c, d
    if best is None:
        raise InputError("no object of 64 points or more stands above the table (send a mask)", "depth")
    return pts[label == best]
