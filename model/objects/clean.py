"""Turning a raw triangle soup into the single, tidy, centred mesh every consumer can rely on."""

from __future__ import annotations

import numpy as np

from model.errors import InputError

#: Meshes with fewer faces are subdivided (1 -> 4, shape unchanged) until they have at least this
#: many: a 12-triangle box has no vertices where a finger touches its faces, and per-vertex
#: quantities (contact maps, penetration) need some.
MIN_FACES = 500


def weld(vertices: np.ndarray, faces: np.ndarray):
    """A trimesh.Trimesh from (V, 3) and (F, 3), with the defects of exported meshes removed.

    Faces touching a non-finite vertex go; vertices at the same position merge (OBJ exports split
    them at every UV or normal seam, which leaves a closed surface in open pieces); degenerate and
    repeated faces and unreferenced vertices go. Positions are not moved.
    """
    import trimesh

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"expected vertices (V, 3) and faces (F, 3), got {v.shape} and {f.shape}", "mesh")
    finite = np.isfinite(v).all(1)
    f = f[finite[f].all(1)]
    mesh = trimesh.Trimesh(v, f, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise InputError("the mesh has no faces left after removing degenerate ones", "mesh")
    return mesh


def orient_outwards(mesh) -> None:
    """Flip a closed mesh whose faces point inwards (negative volume), in place."""
    if mesh.is_watertight and mesh.is_winding_consistent and mesh.volume < 0:
        mesh.invert()


def bodies(mesh, gap: float = 1e-6) -> list[np.ndarray]:
    """Face indices of each separate body, largest surface area first.

    Faces belong to one body when they share an edge or have vertices closer than gap (metres):
    the stitched seams of a convex union may keep sub-micrometre cracks that must not split it.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    f = np.asarray(mesh.faces)
    near = cKDTree(mesh.vertices).query_pairs(gap, output_type="ndarray")
    links = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], near.reshape(-1, 2)])
    n = len(mesh.vertices)
    graph = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    label = connected_components(graph, directed=False)[1][f[:, 0]]
    groups = [np.flatnonzero(label == k) for k in np.unique(label)]
    area = np.asarray(mesh.area_faces)
    return sorted(groups, key=lambda g: -area[g].sum())


def largest_body(mesh, gap: float = 1e-6):
    """The body (see :func:`bodies`) with the largest surface area, as its own mesh."""
    parts = bodies(mesh, gap)
    if len(parts) == 1:
        return mesh
    return mesh.submesh([parts[0]], append=True, repair=False)


def refine(mesh, min_faces: int = MIN_FACES):
    """Subdivide every face into four, repeatedly, until the mesh has at least min_faces faces.

    Midpoint subdivision keeps the surface (and its watertightness) exactly.
    """
    while len(mesh.faces) < min_faces:
        mesh = mesh.subdivide()
    return mesh


def centre_bbox(mesh) -> np.ndarray:
    """Translate the mesh, in place, so that its bounding-box centre is the origin; returns the shift (3,).

    The bounding-box centre, not the vertex mean: the mean moves when a face is subdivided or a
    seam clipped, the box does not.
    """
    shift = -(mesh.bounds[0] + mesh.bounds[1]) / 2
    mesh.apply_translation(shift)
    return shift
