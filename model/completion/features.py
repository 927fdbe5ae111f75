"""What the back-depth network reads of a view, and how its output turns back into depths.

A view is normalised to be read the same at any size, distance and orientation: the seen points
in the camera frame (:func:`model.dcog.occlusion.camera_frame`, z from the camera towards the
cloud's centroid), centred on their centroid and divided by their RMS radius ``s``. Per point the
network reads that position, its ray's direction (perspective: a near camera's rays fan out), and
the rim-sphere guess of the object's thickness along the ray (:func:`model.dcog.occlusion.
back_depths`), so that it learns a correction to a guess that is already right for spheres and
cans. It answers the thickness along the ray, in units of ``s``.

Frames and units: the caller's camera frame, metres (``unit_m`` converts), unless said otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..dcog.occlusion import MIN_THICKNESS_M, back_depths, rim_points

#: Per-point inputs: centred, scaled position (3), ray direction (3), guessed thickness (1).
N_FEATURES = 7


@dataclass(frozen=True)
class ViewFeatures:
    """features: (N, N_FEATURES) float32; dist: (N,) each point's distance from the camera;
    scale: s, the view's RMS radius (same units as dist)."""

    features: np.ndarray
    dist: np.ndarray
    scale: float


def view_scale(q: np.ndarray) -> float:
    """q: (N, 3) seen points -> s, their RMS radius about their centroid (q's units)."""
    q = np.asarray(q, dtype=np.float64)
    return max(float(np.sqrt(((q - q.mean(0)) ** 2).sum(1).mean())), 1e-9)


def view_features(q: np.ndarray, unit_m: float = 1.0) -> ViewFeatures:
    """q: (N, 3) seen points in the camera frame (caller units, ``unit_m`` metres each)."""
    q = np.asarray(q, dtype=np.float64)
    dist = np.linalg.norm(q, axis=1)
    centred = q - q.mean(0)
    scale = view_scale(q)
    guess = (back_depths(q, unit_m) - dist) / scale
    f = np.concatenate([centred / scale, q / dist[:, None], guess[:, None]], axis=1)
    return ViewFeatures(f.astype(np.float32), dist, scale)


def turned(x, angle, mirror):
    """x: (B, N, N_FEATURES) torch features; angle: (B,) radians about the camera axis; mirror: (B,)
    bool, x mirrored first -> the same views as a camera turned about its axis would read them
    (the thickness behind each point does not change)."""
    import torch

    c, s = torch.cos(angle), torch.sin(angle)
    flip = torch.where(mirror, -1.0, 1.0).to(x.dtype)
    rot = torch.zeros(x.shape[0], 3, 3, dtype=x.dtype)
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c * flip, -s, s * flip, c, 1.0
    rot = rot.to(x.device)
    out = x.clone()
    out[..., 0:3] = x[..., 0:3] @ rot.transpose(1, 2)
    out[..., 3:6] = x[..., 3:6] @ rot.transpose(1, 2)
    return out


#: The bands of :func:`radial_bands`, outermost first.
BANDS = ("rim", "middle", "centre")


def radial_bands(q: np.ndarray) -> np.ndarray:
    """q: (N, 3) seen points, camera frame -> (N,) int, each point's third of the view by its
    image-plane distance to the outline's rim points (:func:`model.dcog.occlusion.rim_points`):
    0 the third nearest the outline, 1 the middle third, 2 the innermost (where the object is
    thickest and its depth least known)."""
    q = np.asarray(q, dtype=np.float64)
    ab = q[:, :2] / q[:, 2:]
    d = cKDTree(ab[rim_points(q)]).query(ab)[0]
    return np.digitize(d, np.percentile(d, [100 / 3, 200 / 3]))


def depths_from_thickness(thickness: np.ndarray, vf: ViewFeatures, unit_m: float = 1.0) -> np.ndarray:
    """thickness: (N,) the network's answer, units of vf.scale -> (N,) back depths from the camera
    (caller units), at least MIN_THICKNESS_M behind the seen point."""
    return vf.dist + np.maximum(np.asarray(thickness, dtype=np.float64) * vf.scale, MIN_THICKNESS_M / unit_m)
