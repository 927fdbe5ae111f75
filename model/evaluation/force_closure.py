"""Force closure: GraspIt's Ferrari–Canny ε quality with realistic friction.

The drop tests use friction 3 and a static hand mesh that may sit inside the object, so a slightly
penetrating flat hand can "hold". ε asks whether the contacts could resist every external wrench
with Coulomb friction μ = 0.5, regardless of penetration:

* contacts: for every hand vertex within 3 mm of the object's surface or inside the object, the
  nearest point of the object's surface; contacts are merged per 8 mm cell of a grid in the
  object's frame (their positions and normals averaged), so a dense patch of vertices counts as
  one contact and the figure does not grow with the hand's resolution;
* each contact pushes along its inward surface normal n, with a friction cone of 8 edges
  f_k = n + μ (cos φ_k t₁ + sin φ_k t₂) (unit normal force, GraspIt's L1 convention);
* each edge gives a wrench (f, (p − c) × f / r), c the object's centroid and r its radius about
  it (the largest distance of a vertex from c), so forces and torques are comparable;
* ε is the distance from the origin to the boundary of the convex hull of those wrenches, and 0
  when the origin is not strictly inside (no force closure).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.mesh import face_normals

CONTACT_DISTANCE_M = 0.003
MERGE_CELL_M = 0.008
FRICTION = 0.5
CONE_EDGES = 8
#: Facet offsets closer to zero than this count as the origin on the boundary (ε = 0).
_EPS = 1e-9


@dataclass(frozen=True)
class Contacts:
    """points: (K, 3) contact positions on the object's surface, metres, object frame; normals:
    (K, 3) unit inward surface normals (the direction the hand pushes)."""

    points: np.ndarray
    normals: np.ndarray


@dataclass(frozen=True)
class ForceClosure:
    """epsilon: Ferrari–Canny ε (force units of one unit normal force, torques over the radius);
    force_closure: ε > 0; contacts: merged contacts used; friction: μ."""

    epsilon: float
    force_closure: bool
    contacts: int
    friction: float


def grasp_contacts(
    hand_vertices: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    inside: np.ndarray,
    distance_m: float = CONTACT_DISTANCE_M,
    cell_m: float = MERGE_CELL_M,
) -> Contacts:
    """The contacts a hand makes on an object.

    hand_vertices: (V, 3) metres; obj_vertices / obj_faces: the cleaned, outward object mesh (V', 3)
    metres and (F, 3); inside: (V,) bool, hand vertices inside the object (winding number).
    """
    import trimesh

    hv = np.asarray(hand_vertices, dtype=np.float64)
    mesh = trimesh.Trimesh(obj_vertices, obj_faces, process=False)
    # Only vertices within the object's box (grown by distance_m) can touch it.
    lo, hi = mesh.bounds
    cand = np.flatnonzero(np.all((hv >= lo - distance_m) & (hv <= hi + distance_m), axis=1) | inside)
    if len(cand) == 0:
        return Contacts(np.zeros((0, 3)), np.zeros((0, 3)))
    cp, dist, face = trimesh.proximity.closest_point(mesh, hv[cand])  # exact, over an R-tree of the faces
    keep = (dist <= distance_m) | inside[cand]
    cp, face = np.asarray(cp)[keep], np.asarray(face)[keep]
    if len(cp) == 0:
        return Contacts(np.zeros((0, 3)), np.zeros((0, 3)))
    inward = -face_normals(mesh.vertices, np.asarray(mesh.faces)[face])
    cells = np.floor(cp / cell_m).astype(np.int64)
    _, group = np.unique(cells, axis=0, return_inverse=True)
    group = group.reshape(-1)
    K = int(group.max()) + 1
    count = np.bincount(group, minlength=K)[:, None]
    pts = np.stack([np.bincount(group, cp[:, k], K) for k in range(3)], 1) / count
    nrm = np.stack([np.bincount(group, inward[:, k], K) for k in range(3)], 1)
    length = np.linalg.norm(nrm, axis=1)
    ok = length > 1e-9  # normals that cancel (a cell over a thin edge) give no direction to push
    return Contacts(pts[ok], nrm[ok] / length[ok, None])


def contact_wrenches(
    contacts: Contacts, centre: np.ndarray, radius: float, friction: float = FRICTION, edges: int = CONE_EDGES
) -> np.ndarray:
    """(K * edges, 6) the friction-cone edge wrenches (force, torque / radius) of every contact.

    centre: (3,) metres, the torque origin; radius: metres.
    """
    n = contacts.normals
    if len(n) == 0:
        return np.zeros((0, 6))
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    phi = 2 * np.pi * np.arange(edges) / edges
    f = n[:, None] + friction * (np.cos(phi)[None, :, None] * t1[:, None] + np.sin(phi)[None, :, None] * t2[:, None])
    arm = (contacts.points - centre)[:, None].repeat(edges, 1)
    tau = np.cross(arm, f) / radius
    return np.concatenate([f, tau], axis=-1).reshape(-1, 6)


def epsilon_quality(wrenches: np.ndarray) -> float:
    """Ferrari–Canny ε: distance from the origin to the hull of wrenches (M, 6); 0 when the origin is
    not strictly inside it (including hulls of lower dimension)."""
    from scipy.spatial import ConvexHull, QhullError

    W = np.asarray(wrenches, dtype=np.float64)
    if len(W) < 7 or np.linalg.matrix_rank(W - W.mean(0), tol=1e-9) < 6:
        return 0.0
    try:
        hull = ConvexHull(W)
    except QhullError:
        return 0.0
    offsets = hull.equations[:, -1]  # unit outward normals: n·x + offset <= 0 inside
    if np.any(offsets >= -_EPS):
        return 0.0
    return float(-offsets.max())


def object_centre_and_radius(obj_vertices: np.ndarray, obj_faces: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius): the solid's centroid (the surface's when it bounds no volume) and the
    largest distance of a vertex from it, metres."""
    import trimesh

    mesh = trimesh.Trimesh(obj_vertices, obj_faces, process=False)
    centre = np.asarray(mesh.center_mass if mesh.volume > 1e-12 else mesh.centroid, dtype=np.float64)
    return centre, float(np.linalg.norm(np.asarray(obj_vertices) - centre, axis=1).max())


def force_closure(
    hand_vertices: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    inside: np.ndarray,
    friction: float = FRICTION,
) -> ForceClosure:
    """ε and force closure of a posed hand on an object (shapes as in :func:`grasp_contacts`)."""
    contacts = grasp_contacts(hand_vertices, obj_vertices, obj_faces, inside)
    centre, radius = object_centre_and_radius(obj_vertices, obj_faces)
    eps = epsilon_quality(contact_wrenches(contacts, centre, radius, friction))
    return ForceClosure(eps, eps > 0, len(contacts.points), friction)
