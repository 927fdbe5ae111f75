"""Checks of the random blobs that need their built surfaces (minutes for all 1000, so run by hand:
``graingrasp data audit-blobs``).

``scan_random_urdfs`` (in pybullet_source) finds what the files alone show: broken vertices and
sizes out of range. What only the merged surface shows is found here: blobs whose hulls form
several separate bodies. Hulls floating free as specks are dropped at load time; a blob whose
largest body holds less than ``MIN_BODY_FRACTION`` of the surface area is two objects, not one,
and is listed in ``EXCLUDED_RANDOM``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from .clean import bodies
from .load import convex_union_mesh
from .pybullet_source import RANDOM_COUNT, random_paths, raw_vertices, urdf_mesh
from .size import GRASPABLE

MIN_BODY_FRACTION = 0.9


def audit_random_blob(number: str, root: Path | None = None) -> str | None:
    """Why blob NNN is not one graspable object, or None when it is."""
    urdf, obj = random_paths(number, root)
    if not np.isfinite(raw_vertices(obj)).all():
        return "its OBJ has NaN vertex coordinates"
    mesh = convex_union_mesh(obj, urdf_mesh(urdf)[1])
    parts = bodies(mesh)
    area = np.array([mesh.area_faces[p].sum() for p in parts])
    if area[0] < MIN_BODY_FRACTION * area.sum():
        return f"{len(parts)} separate bodies, the largest holds {100 * area[0] / area.sum():.0f} % of the area"
    body = mesh.submesh([parts[0]], append=True, repair=False)
    if not GRASPABLE.contains(body.extents):
        return "extents %.1f x %.1f x %.1f mm out of range" % tuple(1000 * np.sort(body.extents))
    return None


def audit_random_blobs(
    numbers: list[str] | None = None, root: Path | None = None, progress: bool = False
) -> dict[str, str]:
    """{number: reason} for every blob (or those given) that is not one graspable object."""
    numbers = numbers if numbers is not None else [f"{i:03d}" for i in range(RANDOM_COUNT)]
    out = {}
    for n in tqdm(numbers, desc="blobs", unit="blob", disable=not progress):
        reason = audit_random_blob(n, root)
        if reason is not None:
            out[n] = reason
    return out
