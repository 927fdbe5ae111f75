"""Seeded surface samples and random rigid poses and scales, for data augmentation.

All pure functions of their arguments: the same seed (an int or a numpy Generator) gives the
same result, so the data engine can reproduce every training example from its seed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from model.errors import InputError

#: Default range of :func:`random_scale`: +-20 % keeps a 10 cm object between 8 and 12 cm; the
#: caller keeps scaled objects inside ``model.objects.size.GRASPABLE``.
SCALE_RANGE = (0.8, 1.2)
#: Default largest translation per axis of :func:`random_pose`, in metres.
MAX_TRANSLATION = 0.02


class SurfaceSample(NamedTuple):
    """points: (n, 3) float32, on the surface, in the mesh's units (metres); normals: (n, 3)
    float32 unit outward normals of the faces the points lie on."""

    points: np.ndarray
    normals: np.ndarray


class Pose(NamedTuple):
    """A rigid motion x -> rotation @ x + translation; rotation (3, 3) float64 proper
    (det +1), translation (3,) float64 in metres."""

    rotation: np.ndarray
    translation: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points moved by the pose, same dtype as given."""
        p = np.asarray(points)
        return (p @ self.rotation.T + self.translation).astype(p.dtype, copy=False)


def _rng(seed: int | np.random.Generator) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return np.random.default_rng(int(seed))
    raise InputError(f"seed must be an int or a numpy Generator, got {type(seed).__name__}", "seed")


def sample_surface(mesh, n: int = 3000, seed: int | np.random.Generator = 0) -> SurfaceSample:
    """n points uniformly by area on a trimesh.Trimesh, with their face normals; deterministic in seed."""
    import trimesh

    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InputError(f"n must be a positive int, got {n!r}", "n")
    if len(mesh.faces) == 0 or mesh.area <= 0:
        raise InputError("the mesh has no area to sample", "mesh")
    points, face = trimesh.sample.sample_surface(mesh, int(n), seed=_rng(seed))
    return SurfaceSample(points.astype(np.float32), mesh.face_normals[face].astype(np.float32))


def random_rotation(seed: int | np.random.Generator = 0) -> np.ndarray:
    """(3, 3) float64 rotation uniform on SO(3) (a normalised Gaussian quaternion)."""
    q = _rng(seed).normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_pose(seed: int | np.random.Generator = 0, max_translation: float = MAX_TRANSLATION) -> Pose:
    """A uniform random rotation and a translation uniform in [-max_translation, max_translation]^3 metres."""
    if not max_translation >= 0:
        raise InputError(f"max_translation must be >= 0 metres, got {max_translation!r}", "max_translation")
    rng = _rng(seed)
    rotation = random_rotation(rng)
    return Pose(rotation, rng.uniform(-max_translation, max_translation, size=3))


def random_scale(
    seed: int | np.random.Generator = 0, low: float = SCALE_RANGE[0], high: float = SCALE_RANGE[1]
) -> float:
    """A scale factor in [low, high] (default 0.8-1.2), log-uniform: shrinking by x and growing by x
    are equally likely."""
    if not 0 < low <= high:
        raise InputError(f"need 0 < low <= high, got low={low!r}, high={high!r}", "scale")
    return float(np.exp(_rng(seed).uniform(np.log(low), np.log(high))))
