"""Triangle-mesh normals and volume, each as a numpy function and its torch twin (``*_torch``,
batched and differentiable). Any consistent length unit; normals follow the faces' winding, so
they point outward on an outward-oriented mesh.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

#: Below this length a normal is a zero vector rather than a direction (no area to point from).
_TINY = 1e-300


def face_normals(vertices: np.ndarray, faces: np.ndarray, unit: bool = True) -> np.ndarray:
    """vertices: (V, 3); faces: (F, 3) int -> (F, 3) float64: unit normals (zero for a face with no
    area), or with ``unit=False`` the cross products, whose length is twice each face's area."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), _TINY) if unit else n


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """vertices: (V, 3); faces: (F, 3) int -> (F,) float64 areas (unit²)."""
    return 0.5 * np.linalg.norm(face_normals(vertices, faces, unit=False), axis=1)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """vertices: (V, 3); faces: (F, 3) int -> (V, 3) float64 area-weighted unit normals (zero for a
    vertex with no incident area)."""
    fn = face_normals(vertices, faces, unit=False)
    n = np.zeros((len(vertices), 3))
    for k in range(3):
        np.add.at(n, np.asarray(faces)[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), _TINY)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The volume (unit³) a closed mesh encloses: positive when its faces wind outward, negative
    when inward. Summed about the vertices' mean, so far from the origin it keeps its digits."""
    v = np.asarray(vertices, dtype=np.float64)
    t = v[np.asarray(faces)] - v.mean(0)
    return float(np.einsum("fk,fk->f", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def face_normals_torch(vertices: Tensor, faces: Tensor, unit: bool = True) -> Tensor:
    """vertices: (B, V, 3); faces: (F, 3) int64 -> (B, F, 3), as :func:`face_normals`."""
    v0, v1, v2 = (vertices[:, faces[:, k]] for k in range(3))
    n = torch.cross(v1 - v0, v2 - v0, dim=-1)
    return n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12) if unit else n


def vertex_normals_torch(vertices: Tensor, faces: Tensor) -> Tensor:
    """vertices: (B, V, 3); faces: (F, 3) int64 -> (B, V, 3) area-weighted unit normals,
    differentiable (a vertex with no incident area gets a zero vector)."""
    fn = face_normals_torch(vertices, faces, unit=False)  # length = 2 * area
    n = torch.zeros_like(vertices)
    for k in range(3):
        n = n.index_add(1, faces[:, k], fn)
    return n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def signed_volume_torch(vertices: Tensor, faces: Tensor) -> Tensor:
    """vertices: (B, V, 3); faces: (F, 3) int64 -> (B,) enclosed volumes, as :func:`signed_volume`."""
    t = vertices - vertices.mean(dim=1, keepdim=True)
    v0, v1, v2 = (t[:, faces[:, k]] for k in range(3))
    return (v0 * torch.cross(v1, v2, dim=-1)).sum(dim=(-1, -2)) / 6.0
