"""Exact point-to-triangle distances, vectorised (Ericson, Real-Time Collision Detection, 5.1.5)."""

from __future__ import annotations

import numpy as np


def closest_points_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Closest point of each triangle to each point, broadcasting.

    p, a, b, c: (..., 3) broadcastable -> (..., 3) closest points.
    """
    ab, ac, ap = b - a, c - a, p - a
    d1 = (ab * ap).sum(-1)
    d2 = (ac * ap).sum(-1)
    bp = p - b
    d3 = (ab * bp).sum(-1)
    d4 = (ac * bp).sum(-1)
    cp = p - c
    d5 = (ab * cp).sum(-1)
    d6 = (ac * cp).sum(-1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    eps = 1e-30
    denom = va + vb + vc
    v = vb / np.where(np.abs(denom) < eps, eps, denom)
    w = vc / np.where(np.abs(denom) < eps, eps, denom)
    out = a + ab * v[..., None] + ac * w[..., None]  # interior
    # Edge and vertex regions, from the least to the most specific, so later ones win.
    t_bc = (d4 - d3) / np.where(np.abs((d4 - d3) + (d5 - d6)) < eps, eps, (d4 - d3) + (d5 - d6))
    out = np.where(((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0))[..., None], b + (c - b) * t_bc[..., None], out)
    t_ac = d2 / np.where(np.abs(d2 - d6) < eps, eps, d2 - d6)
    out = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[..., None], a + ac * t_ac[..., None], out)
    t_ab = d1 / np.where(np.abs(d1 - d3) < eps, eps, d1 - d3)
    out = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[..., None], a + ab * t_ab[..., None], out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[..., None], c, out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[..., None], b, out)
    out = np.where(((d1 <= 0) & (d2 <= 0))[..., None], a, out)
    return out


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Unsigned distance from each point (N, 3) to a triangle mesh; (N,) in the input's units."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    pts = np.asarray(points, dtype=np.float64)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        q = pts[s : s + chunk, None, :]
        cp = closest_points_on_triangles(q, tri[None, :, 0], tri[None, :, 1], tri[None, :, 2])
        out[s : s + chunk] = np.sqrt(((cp - q) ** 2).sum(-1).min(1))
    return out
