"""How sensors see an object: the points one camera sees, with depth noise and stray returns, and
the object resting on a table.

Visibility is hidden-point removal (Katz, Tal and Basri, 2007) on a dense surface sample: points
are flipped about a sphere around the camera, and those on the convex hull of the flipped set
and the camera are the ones it sees; points on faces turned away from the camera are dropped as
well. It needs no ray caster, and on a closed mesh it keeps the near side.

Frames and units: the mesh's (metres for the catalogue's objects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

#: Dense samples per returned point, before visibility and subsampling.
OVERSAMPLE = 6
#: The HPR sphere's radius as a power of ten of the farthest point's distance (Katz et al.'s γ).
HPR_GAMMA = 2.5
#: A depth sensor's noise: σ along each ray drawn from this range, metres; and the share of its
#: points that are strays. The benchmark's noisy view and the data engine's noisy views use both.
SENSOR_NOISE_M = (0.001, 0.002)
SENSOR_STRAY_FRACTION = 0.03


@dataclass(frozen=True)
class View:
    """points: (N, 3) what the camera saw; camera: (3,) where from; visible_fraction: the share of
    the surface's area it sees (of the dense sample); outliers: (N,) bool, stray returns."""

    points: np.ndarray
    camera: np.ndarray
    visible_fraction: float
    outliers: np.ndarray


def stray_points(lo: np.ndarray, hi: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """(k, 3) points uniform inside twice the box lo..hi (about its centre): stray returns."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return (lo + hi) / 2 + (rng.random((k, 3)) - 0.5) * 2 * (hi - lo)


def visible_mask(points: np.ndarray, camera: np.ndarray, gamma: float = HPR_GAMMA) -> np.ndarray:
    """points: (N, 3); camera: (3,) -> (N,) bool, the points hidden-point removal keeps."""
    p = np.asarray(points, dtype=np.float64) - camera
    r = np.linalg.norm(p, axis=1, keepdims=True)
    radius = float(r.max()) * 10**gamma
    flipped = p + 2 * (radius - r) * p / r
    hull = ConvexHull(np.vstack([flipped, np.zeros(3)]))
    seen = np.zeros(len(p) + 1, dtype=bool)
    seen[hull.vertices] = True
    return seen[:-1]


def random_camera(mesh: trimesh.Trimesh, rng: np.random.Generator, distance: tuple[float, float] = (3.0, 6.0)):
    """A camera looking at the mesh from a uniformly random direction, ``distance`` times its
    bounding radius away (-> (3,))."""
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    centre = mesh.bounds.mean(0)
    radius = float(np.linalg.norm(mesh.extents)) / 2
    return centre + d * radius * rng.uniform(*distance)


def camera_view(
    mesh: trimesh.Trimesh,
    n_points: int,
    seed: int,
    camera: np.ndarray | None = None,
    noise_m: tuple[float, float] = (0.0, 0.0),
    outlier_fraction: float = 0.0,
) -> View:
    """``n_points`` points of the mesh as one camera sees them (a random one unless given): depth
    noise of σ drawn from ``noise_m`` (metres) along each point's ray, then a share
    ``outlier_fraction`` replaced by stray points uniform in twice the object's box."""
    rng = np.random.default_rng(seed)
    cam = random_camera(mesh, rng) if camera is None else np.asarray(camera, dtype=np.float64)
    dense, face = trimesh.sample.sample_surface(mesh, OVERSAMPLE * n_points, seed=int(rng.integers(2**31)))
    # HPR keeps a few points just round a silhouette edge; a face turned away is never seen.
    facing = np.einsum("ij,ij->i", mesh.face_normals[face], cam - dense) > 0
    seen = visible_mask(dense, cam) & facing
    pts = dense[seen]
    pick = rng.choice(len(pts), size=n_points, replace=len(pts) < n_points)
    pts = pts[pick]
    sigma = rng.uniform(*noise_m)
    if sigma > 0:
        ray = (pts - cam) / np.linalg.norm(pts - cam, axis=1, keepdims=True)
        pts = pts + ray * rng.normal(0.0, sigma, size=(len(pts), 1))
    out = np.zeros(len(pts), dtype=bool)
    k = int(round(outlier_fraction * len(pts)))
    if k:
        idx = rng.choice(len(pts), size=k, replace=False)
        pts[idx] = stray_points(*mesh.bounds, k, rng)
        out[idx] = True
    return View(pts, cam, float(seen.mean()), out)


def exit_distances(mesh: trimesh.Trimesh, camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    """points: (N, 3) seen from camera (3,) -> (N,) how far from the camera each point's ray
    leaves the mesh, the mesh's units (NaN where it misses): the truth a guessed back is judged by."""
    d = np.asarray(points, dtype=np.float64) - camera
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hits, ray, _ = mesh.ray.intersects_location(np.repeat(np.asarray(camera, dtype=np.float64)[None], len(d), 0), d)
    far = np.full(len(d), np.nan)
    np.fmax.at(far, ray, np.einsum("ij,ij->i", hits - camera, d[ray]))
    return far


def resting_on_table(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh in its most probable stable resting pose on the plane z = 0 (lowest point at 0),
    centred over the origin in x and y."""
    transforms, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1, threshold=0.0)
    out = mesh.copy()
    if len(transforms):
        out.apply_transform(transforms[int(np.argmax(probs))])
    lo, hi = out.bounds
    out.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return out
