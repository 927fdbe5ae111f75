"""Building an object's mesh from its spec: one cleaned trimesh.Trimesh in metres, centred."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from .catalogue import ObjectSpec, get_spec
from .clean import centre_bbox, largest_body, orient_outwards, refine, weld
from .convex_union import union_surface
from .pybullet_source import data_root, obj_objects, urdf_mesh
from .real_source import object_path


def load_object(object_id: str):
    """The object's mesh: a trimesh.Trimesh in metres, bounding-box centre at the origin.

    Merged duplicate vertices, no degenerate or repeated faces, at least ``clean.MIN_FACES``
    faces; convex decompositions are merged into their outer surface and lose any hull floating
    free of the rest (the largest body is kept). ``spec.watertight`` and ``spec.closed`` say which
    inside tests it supports. Each call returns a fresh copy (built
    meshes are cached, a random blob takes 0.1-3 s the first time). Raises InputError for an
    unknown id or a real object whose folder is missing (:mod:`.real_source`), ImportError when a
    pybullet object is asked for and pybullet is not installed.
    """
    get_spec(object_id)  # the InputError for an unknown id, before the cache sees it
    return _build(object_id).copy()


def file_scale(spec: ObjectSpec) -> np.ndarray:
    """(3,) file units -> metres of a pybullet object: the spec's or its URDF's, times its factor."""
    if spec.scale is not None:
        scale = np.full(3, float(spec.scale))
    elif spec.urdf_path is not None:
        scale = urdf_mesh(data_root() / spec.urdf_path)[1]
    else:
        scale = np.ones(3)
    return scale * spec.factor


def raw_mesh(spec: ObjectSpec):
    """The source mesh scaled to metres and welded, before assembly, refinement and centring."""
    import trimesh

    if spec.primitive is not None:
        mesh = spec.primitive.mesh()
        return weld(mesh.vertices, mesh.faces)
    if spec.source == "real":
        loaded = trimesh.load(object_path(spec.object_id), force="mesh", process=False)
        return weld(np.asarray(loaded.vertices), np.asarray(loaded.faces))
    loaded = trimesh.load(data_root() / spec.mesh_path, force="mesh", process=False)
    return weld(np.asarray(loaded.vertices) * file_scale(spec), np.asarray(loaded.faces))


def convex_union_mesh(obj: Path, scale: np.ndarray):
    """The outer surface of a convex decomposition (one hull per OBJ object), scaled by (3,) scale, welded."""
    # One hull per OBJ object; welding the whole file first would fuse neighbours at shared corners.
    pieces = [weld(v * scale, f) for v, f in obj_objects(obj)]
    # Welded like any other mesh: the seams' sub-10-nm slivers go (cracks far below any use).
    return weld(*union_surface([(p.vertices, p.faces) for p in pieces]))


@lru_cache(maxsize=128)
def _build(object_id: str):
    spec = get_spec(object_id)
    if spec.assembly == "convex_union":
        mesh = convex_union_mesh(data_root() / spec.mesh_path, file_scale(spec))
        # A few blobs have hulls floating free of the rest (specks under 10 % of the area, see
        # audit.py; blobs of two real bodies are excluded): the object is the largest body.
        mesh = largest_body(mesh)
    else:
        mesh = raw_mesh(spec)
        if spec.assembly == "single":
            orient_outwards(mesh)
    if spec.target_extent is not None:
        mesh.apply_scale(spec.target_extent / float(mesh.extents.max()))
    mesh = refine(mesh)
    centre_bbox(mesh)
    return mesh
