"""The outer surface of a union of convex pieces (a V-HACD style convex decomposition).

pybullet's ``random_urdfs`` blobs, its teddy bear and its LEGO brick are stored as several closed
convex hulls that touch along shared cut planes. Kept as they are, a fifth to a third of their area
lies inside the object, so surface samples and closest-point queries would land there.
:func:`union_surface` clips every piece's triangles against every other piece, keeps the parts on
the boundary of the union and stitches the seams.

The surface is exact (to the small growth below) but, being built in floating point, its seams
can keep sub-micrometre defects (a crack, a non-manifold edge) that make ``is_watertight`` false;
winding numbers (``model.geometry.winding``) classify points correctly away from them.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, cKDTree

from model.errors import InputError
from model.geometry.mesh import face_areas, face_normals, signed_volume

#: Two face planes whose unit normals' dot product exceeds this count as parallel.
PARALLEL = 0.9999
#: A face whose smallest altitude is below this fraction of the stitching tolerance is a sliver.
SLIVER = 0.1


class Hull:
    """A closed convex piece: vertices (V, 3), outward triangles (F, 3) and its face planes.

    normals: (K, 3) outward unit normals and offsets: (K,) of the distinct facet planes, from qhull
    (robust where a triangle is a sliver); x is inside when ``normals @ x - offsets <= 0``.
    """

    def __init__(self, points: np.ndarray):
        points = np.asarray(points, dtype=np.float64)
        qh = ConvexHull(points, qhull_options="Qt")
        used = np.unique(qh.simplices)
        remap = np.full(len(points), -1)
        remap[used] = np.arange(len(used))
        self.vertices = points[used]
        faces = remap[qh.simplices]
        cross = face_normals(self.vertices, faces, unit=False)
        flip = np.einsum("fk,fk->f", cross, qh.equations[:, :3]) < 0  # qhull does not orient simplices
        faces[flip] = faces[flip][:, ::-1]
        self.faces = faces
        planes = np.unique(qh.equations, axis=0)
        self.normals = planes[:, :3]
        self.offsets = -planes[:, 3]
        self.volume = float(qh.volume)

    def signed(self, points: np.ndarray) -> np.ndarray:
        """(N,) largest plane distance of points (N, 3): <= 0 inside, the distance outside a face."""
        return (np.asarray(points) @ self.normals.T - self.offsets).max(1)


def grown(hull: Hull, distance: float) -> Hull:
    """The hull grown outwards by about distance (in its units), keeping its facets.

    Each vertex moves by the least-squares solution m of n_k . m = distance over the normals of
    its faces (area-weighted, so slivers barely count; ridge-regularised, so that where the faces
    are nearly coplanar it moves along their common normal); the hull of the moved vertices is
    exactly convex again. Offsetting the planes instead would split every corner where more than
    three nearly coplanar faces meet into a spray of slivers.
    """
    n = face_normals(hull.vertices, hull.faces, unit=False)  # length = 2 * area: the weight
    area = np.linalg.norm(n, axis=1, keepdims=True)
    unit = n / np.maximum(area, 1e-300)
    gram = np.zeros((len(hull.vertices), 3, 3))
    rhs = np.zeros((len(hull.vertices), 3))
    for k in range(3):
        np.add.at(gram, hull.faces[:, k], area[:, :, None] * unit[:, :, None] * unit[:, None, :])
        np.add.at(rhs, hull.faces[:, k], n)
    trace = np.trace(gram, axis1=1, axis2=2)[:, None, None]
    move = np.linalg.solve(gram + 1e-9 * trace * np.eye(3), rhs[:, :, None])[:, :, 0]
    return Hull(hull.vertices + distance * move)


def _split(poly: np.ndarray, d: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Split a convex polygon (m, 3) by the sign of d (m,): (the part with d > 0, the part with d <= 0)."""
    pos, neg = [], []
    m = len(poly)
    for a in range(m):
        b = (a + 1) % m
        pa, da, db = poly[a], d[a], d[b]
        (pos if da > 0 else neg).append(pa)
        if (da > 0) != (db > 0):
            x = pa + (poly[b] - pa) * (da / (da - db))
            pos.append(x)
            neg.append(x)
    return (np.array(pos) if len(pos) >= 3 else None), (np.array(neg) if len(neg) >= 3 else None)


def _subtract(poly: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    """The parts of a convex polygon (m, 3) strictly outside a convex piece, as convex polygons."""
    d = poly @ normals.T - offsets  # (m, P)
    if (d.min(0) > 0).any():
        return [poly]
    out = []
    rest: np.ndarray | None = poly
    # Only planes the polygon crosses can cut it: every later part lies inside the polygon, so a
    # plane it lies wholly inside of never cuts a part either.
    for k in np.flatnonzero(d.max(0) > 0):
        dk = rest @ normals[k] - offsets[k]
        if dk.max() <= 0:
            continue
        if dk.min() > 0:
            out.append(rest)
            return out
        outside, rest = _split(rest, dk)
        if outside is not None:
            out.append(outside)
        if rest is None:
            return out
    return out  # what is left lies inside the piece: dropped


def _clusters(points: np.ndarray, radius: float) -> np.ndarray:
    """(N,) cluster label of each point (N, 3), linking points closer than radius transitively."""
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    return connected_components(graph, directed=False)[1]


def _weld(
    vertices: np.ndarray, faces: np.ndarray, tol: float, only: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than tol (``only``: indices allowed to merge); drop collapsed faces."""
    cand = np.arange(len(vertices)) if only is None else np.asarray(only)
    labels = np.arange(len(vertices))
    if len(cand) > 1:
        sub = _clusters(vertices[cand], tol)
        first = np.full(sub.max() + 1, len(vertices))
        np.minimum.at(first, sub, cand)  # the lowest index in each cluster represents it
        labels[cand] = first[sub]
    uniq, inverse = np.unique(labels, return_inverse=True)
    f = inverse.ravel()[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    return vertices[uniq], f


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """(N,) int64 key of each row (N, k) of non-negative ints, equal exactly for equal rows."""
    rows = np.asarray(rows, dtype=np.int64)
    base = int(rows.max()) + 1 if rows.size else 1
    if base ** rows.shape[1] >= 2**62:  # would overflow: fall back to a structured view
        return np.unique(rows, axis=0, return_inverse=True)[1].ravel()
    key = np.zeros(len(rows), dtype=np.int64)
    for k in range(rows.shape[1]):
        key = key * base + rows[:, k]
    return key


def _edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directed edges (3F, 2), row k * F + f being face f's edge from corner k, and a mask of open ones."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, inv, counts = np.unique(_row_keys(np.sort(edges, axis=1)), return_inverse=True, return_counts=True)
    return edges, counts[inv] == 1


def _split_open_edges(vertices: np.ndarray, faces: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Split open edges at the open-edge vertices lying within tol of them (T-junctions).

    Two pieces clipped along one seam put their new vertices at different points of it, so each
    side's seam edge carries the other side's vertices in its interior. A face with such points
    becomes a convex polygon, fanned around a new vertex at its centroid so that no triangle is
    degenerate.
    """
    edges, open_edge = _edges(faces)
    if not open_edge.any():
        return vertices, faces
    open_vertices = np.unique(edges[open_edge])
    tree = cKDTree(vertices[open_vertices])
    inserts: dict[int, list[tuple[float, int]]] = {}  # edge row -> [(distance from its start, vertex)]
    for row in np.flatnonzero(open_edge):
        a, b = edges[row]
        pa, pb = vertices[a], vertices[b]
        length = float(np.linalg.norm(pb - pa))
        if length <= tol:
            continue
        cand = open_vertices[tree.query_ball_point((pa + pb) / 2, length / 2 + tol)]
        cand = cand[(cand != a) & (cand != b)]
        if len(cand) == 0:
            continue
        u = (pb - pa) / length
        rel = vertices[cand] - pa
        t = rel @ u
        off = np.linalg.norm(rel - t[:, None] * u, axis=1)
        hit = (off <= tol) & (t > tol) & (t < length - tol)
        if hit.any():
            inserts[int(row)] = sorted(zip(t[hit].tolist(), cand[hit].tolist(), strict=True))
    if not inserts:
        return vertices, faces
    num_faces = len(faces)
    touched = sorted({row % num_faces for row in inserts})
    centres, new_faces = [], []
    for fi in touched:
        ring: list[int] = []
        for k in range(3):
            ring.append(int(faces[fi, k]))
            ring.extend(v for _, v in inserts.get(k * num_faces + fi, []))
        c = len(vertices) + len(centres)
        centres.append(vertices[ring].mean(0))
        new_faces.extend((c, ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring)))
    keep = np.ones(num_faces, bool)
    keep[touched] = False
    return np.concatenate([vertices, np.array(centres)]), np.concatenate([faces[keep], np.array(new_faces)])


def _drop_slivers(vertices: np.ndarray, faces: np.ndarray, tol: float) -> np.ndarray:
    """Faces (F', 3) without those whose smallest altitude is below tol (needles and flat caps)."""
    tri = vertices[faces]
    area2 = 2 * face_areas(vertices, faces)
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(1)
    return faces[area2 > tol * longest]


def _drop_fins(faces: np.ndarray) -> np.ndarray:
    """Faces (F', 3) without repeats: opposite copies (a zero-volume fin) cancel, equal copies keep one."""
    key = np.sort(faces, axis=1)
    _, inv, counts = np.unique(_row_keys(key), return_inverse=True, return_counts=True)
    # A face is an even permutation of its sorted triple when it starts at the smallest index
    # followed by the middle one, or is a rotation of that.
    even = np.zeros(len(faces), bool)
    for r in range(3):
        even |= (np.roll(faces, -r, axis=1) == key).all(1)
    net = np.zeros(len(counts), int)
    np.add.at(net, inv, np.where(even, 1, -1))
    keep = counts[inv] == 1
    for g in np.flatnonzero((counts > 1) & (net != 0)):
        members = np.flatnonzero(inv == g)
        keep[members[even[members] == (net[g] > 0)][0]] = True
    return faces[keep]


def _stitch(vertices: np.ndarray, faces: np.ndarray, tol: float, rounds: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Close seams: weld, drop slivers and fins, split open edges at the vertices lying on them.

    Dropping a sliver opens its long edge on the neighbour's side with the sliver's apex lying on
    it, which the split then closes again without the sliver. Returns compacted (V, 3), (F, 3).
    """
    vertices, faces = _weld(vertices, faces, tol)
    for _ in range(rounds):
        faces = _drop_fins(_drop_slivers(vertices, faces, SLIVER * tol))
        edges, open_edge = _edges(faces)
        if not open_edge.any():
            break
        vertices, faces = _weld(vertices, faces, tol, only=np.unique(edges[open_edge]))
        vertices, faces = _split_open_edges(vertices, faces, tol)
    used = np.unique(faces)
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


def union_surface(
    pieces: list[tuple[np.ndarray, np.ndarray]], grow: float = 1e-5, tol: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """Boundary of the union of closed convex pieces, as one triangle mesh.

    pieces: [(vertices (V_i, 3) float, faces (F_i, 3) int)], each a closed convex polyhedron
    (its faces are only used to check that it is one: its volume must be its hull's).
    grow: every piece is first grown outwards by about this much, so that two hulls of one cut
    that miss each other by a hair overlap instead (exact clipping closes an overlap, a gap would
    leave a crack along the seam); tol: welding and stitching tolerance. Both in the vertices'
    units; the defaults suit metres (10 um, 1 nm). Where two pieces share a face plane with the
    same orientation the lower-index piece keeps its copy.

    Returns (V, 3) float64 and (F, 3) int64, outward-oriented. Raises InputError when a piece is
    not convex.
    """
    hulls = []
    for i, (v, f) in enumerate(pieces):
        v, f = np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)
        hull = Hull(v)
        volume = signed_volume(v, f)
        if abs(volume - hull.volume) > 1e-4 * hull.volume:
            raise InputError(
                f"piece {i} of {len(pieces)} is not a closed convex polyhedron "
                f"(volume {volume:.6g}, its convex hull's {hull.volume:.6g})",
                "pieces",
            )
        hulls.append(grown(hull, grow) if grow > 0 else hull)
    boxes = [(h.vertices.min(0), h.vertices.max(0)) for h in hulls]
    polygons: list[np.ndarray] = []
    for i, hi_ in enumerate(hulls):
        tri = hi_.vertices[hi_.faces]
        tn = face_normals(hi_.vertices, hi_.faces)
        parts: list[list[np.ndarray]] = [[t] for t in tri]
        alive = np.ones(len(tri), bool)
        tlo, thi = tri.min(1), tri.max(1)
        for j, hj in enumerate(hulls):
            if j == i:
                continue
            lo, hi = boxes[j]
            idx = np.flatnonzero(alive & (tlo <= hi + tol).all(1) & (thi >= lo - tol).all(1))
            if len(idx) == 0:
                continue
            n, o = hj.normals, hj.offsets
            d = np.einsum("tvk,pk->tvp", tri[idx], n) - o  # (T, 3, P) signed distances to j's planes
            # A face lying in a face plane of j with the same orientation is kept by the lower
            # index only; clipped exactly, both copies would stay (or, grazing, both go).
            same = (tn[idx] @ n.T > PARALLEL) & (np.abs(d) <= tol).all(1)  # (T, P)
            shift = tol * same
            if i < j:
                outside = same.any(1) | (d.min(1) > 0).any(1)
            else:
                outside = ((d.min(1) - shift) > 0).any(1)
            inside = ~outside & ((d - shift[:, None, :]).max(1) <= 0).all(1)
            alive[idx[inside]] = False
            for k in np.flatnonzero(~outside & ~inside):
                t = idx[k]
                new = []
                for poly in parts[t]:
                    new.extend(_subtract(poly, n, o + shift[k]))
                parts[t] = new
                alive[t] = bool(new)
        for t in np.flatnonzero(alive):
            polygons.extend(parts[t])
    if not polygons:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    # Fan each convex polygon from its first vertex; coincident points are welded when stitching.
    soup = np.array([p[[0, k, k + 1]] for p in polygons for k in range(1, len(p) - 1)])
    vertices = soup.reshape(-1, 3)
    faces = np.arange(len(vertices)).reshape(-1, 3)
    return _stitch(vertices, faces, tol)
