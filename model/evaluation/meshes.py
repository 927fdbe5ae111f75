"""Making meshes fit for inside tests: clean the object, close the hand.

ShapeNet/ObMan object meshes are often double-sided (every triangle stored twice, with opposite
winding, often on duplicated vertices). Their winding number is 0 everywhere, so nothing would ever
be "inside" them. :func:`clean_object_mesh` merges coincident vertices, drops repeated triangles
(either winding), degenerate triangles and unused vertices, then orients every connected piece
consistently and outward. :func:`prepare_hand_mesh` closes open boundaries (MANO's wrist) so the
hand has an inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from ..errors import InputError
from ..geometry.closure import boundary_loops, close_boundaries
from ..geometry.mesh import face_areas, signed_volume

#: Vertices closer than about this (metres) are one vertex: exact copies in double-sided files,
#: and still far below any real feature.
MERGE_DECIMALS = 8
#: A triangle whose doubled area is below this fraction of its longest edge squared has no area.
DEGENERATE_REL_AREA = 1e-12


@dataclass(frozen=True)
class CleaningReport:
    """What :func:`clean_object_mesh` changed (counts)."""

    merged_vertices: int
    duplicate_faces: int
    opposite_faces: int
    degenerate_faces: int
    unused_vertices: int
    flipped_faces: int

    @property
    def was_double_sided(self) -> bool:
        return self.opposite_faces > 0


@dataclass(frozen=True)
class CleanedMesh:
    """vertices: (V, 3) float64, input units; faces: (F, 3) int64, consistently outward-oriented."""

    vertices: np.ndarray
    faces: np.ndarray
    report: CleaningReport


@dataclass(frozen=True)
class ClosedHand:
    """vertices: (V + L, 3) float64; faces: (F', 3) int64; the first V vertices are the merged input
    vertices; capped_loops: open boundaries closed (1 for MANO's wrist, 0 for a closed hand)."""

    vertices: np.ndarray
    faces: np.ndarray
    capped_loops: int
    merged_vertices: int


def merge_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge coincident vertices. Returns (V', 3) (first occurrences), remapped (F, 3), merged count."""
    key = np.round(vertices, MERGE_DECIMALS) + 0.0  # + 0.0 folds -0.0 into 0.0
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep the input's vertex order among survivors
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return vertices[first[order]], rank[inverse.reshape(-1)][faces], len(vertices) - len(first)


def _degenerate(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) bool: repeated indices or no area."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    cross = 2 * face_areas(vertices, faces)
    longest = np.max([((b - a) ** 2).sum(1), ((c - b) ** 2).sum(1), ((a - c) ** 2).sum(1)], axis=0)
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    return repeated | (cross <= DEGENERATE_REL_AREA * longest)


def _is_even(faces: np.ndarray) -> np.ndarray:
    """(F,) bool: the face is a rotation of its sorted indices (so two faces with the same vertices
    have the same winding exactly when this agrees)."""
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    return ((a < b).astype(int) + (b < c) + (c < a)) == 2


def orient_outward(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, int]:
    """Make the winding consistent across each edge-connected piece, then outward per piece.

    vertices: (V, 3); faces: (F, 3). Pieces are joined through manifold edges (shared by exactly two
    faces). A piece is flipped when its signed volume about its own centroid is negative.
    Returns ((F, 3) int64 faces, number of faces flipped).
    """
    F = len(faces)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])  # half-edges; face of k is k % F
    _, inv, counts = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    idx = np.nonzero(counts[inv] == 2)[0]
    idx = idx[np.argsort(inv[idx], kind="stable")]
    i, j = idx[0::2], idx[1::2]  # the two half-edges of each manifold edge
    fi, fj = i % F, j % F
    # Consistently wound neighbours walk their shared edge in opposite directions.
    same_dir = e[i, 0] == e[j, 0]
    graph = coo_matrix((np.ones(len(fi)), (fi, fj)), shape=(F, F)).tocsr()
    ncomp, labels = connected_components(graph, directed=False)
    flip = np.zeros(F, dtype=bool)
    if same_dir.any():
        flip = _propagate_flips(F, fi, fj, same_dir, ncomp, labels)
    out = np.where(flip[:, None], faces[:, ::-1], faces)
    # Signed volume of each piece about its own centroid, so the sign does not depend on the origin.
    tri = vertices[out]
    size = np.bincount(labels, minlength=ncomp)
    centroid = np.stack([np.bincount(labels, tri[:, :, k].mean(1), ncomp) for k in range(3)], 1) / size[:, None]
    t = tri - centroid[labels][:, None]
    vol = np.bincount(labels, np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])), ncomp)
    inverted = ((vol < 0) & (size >= 4))[labels]  # fewer than 4 faces enclose nothing
    out[inverted] = out[inverted][:, ::-1]
    flip ^= inverted
    return np.ascontiguousarray(out), int(flip.sum())


def _propagate_flips(
    F: int, fi: np.ndarray, fj: np.ndarray, same_dir: np.ndarray, ncomp: int, labels: np.ndarray
) -> np.ndarray:
    """(F,) bool flips making neighbours agree, by one breadth-first walk over the face graph.

    fi, fj: (E,) the two faces of each manifold edge; same_dir: (E,) whether they walk it the same
    way (then exactly one of them must flip); labels: (F,) piece of each face, ncomp pieces.

    A virtual node F links to one face per piece, so a single walk covers every piece.
    """
    roots = np.unique(labels, return_index=True)[1]
    ext = coo_matrix(
        (np.ones(len(fi) + ncomp), (np.r_[fi, np.full(ncomp, F)], np.r_[fj, roots])), shape=(F + 1, F + 1)
    ).tocsr()
    order, pred = breadth_first_order(ext, F, directed=False, return_predecessors=True)
    order, pred = order.astype(np.int64), pred.astype(np.int64)  # int32 from scipy: node * (F + 1) overflows
    # Parity of each walked edge (node, pred[node]), looked up in the sorted manifold-edge keys.
    keys = np.r_[fi * (F + 1) + fj, fj * (F + 1) + fi]
    vals = np.r_[same_dir, same_dir]
    srt = np.argsort(keys)
    keys, vals = keys[srt], vals[srt]
    nodes = order[1:]
    tree_keys = nodes * (F + 1) + pred[nodes]
    pos = np.clip(np.searchsorted(keys, tree_keys), 0, len(keys) - 1)
    edge_flip = np.where(keys[pos] == tree_keys, vals[pos], False)  # root links carry no flip
    flip = [False] * (F + 1)
    pred_l = pred.tolist()
    for node, ef in zip(nodes.tolist(), edge_flip.tolist(), strict=True):
        flip[node] = flip[pred_l[node]] ^ ef
    return np.asarray(flip[:F], dtype=bool)


def clean_object_mesh(vertices: np.ndarray, faces: np.ndarray) -> CleanedMesh:
    """Clean an object mesh for winding-number inside tests, voxelization and V-HACD.

    vertices: (V, 3) float, metres; faces: (F, 3) int. Raises InputError when no face with area is left.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    v, f, merged = merge_vertices(v, f)
    degenerate = _degenerate(v, f)
    f = f[~degenerate]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    keep = np.zeros(len(f), dtype=bool)
    keep[first] = True
    # Each dropped face repeats a kept one; its winding tells a plain copy from a back face.
    _, inv = np.unique(np.sort(f, axis=1), axis=0, return_inverse=True)
    kept_of = first[inv.reshape(-1)]
    dropped = ~keep
    opposite = int((_is_even(f[dropped]) != _is_even(f[kept_of[dropped]])).sum())
    f = f[keep]
    if len(f) == 0:
        raise InputError("obj_faces has no triangle with non-zero area", field="obj_faces")
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    unused = len(v) - len(used)
    v, f = v[used], remap[f]
    f, flipped = orient_outward(v, f)
    report = CleaningReport(
        merged_vertices=merged,
        duplicate_faces=int(dropped.sum()) - opposite,
        opposite_faces=opposite,
        degenerate_faces=int(degenerate.sum()),
        unused_vertices=unused,
        flipped_faces=flipped,
    )
    return CleanedMesh(np.ascontiguousarray(v), np.ascontiguousarray(f), report)


def prepare_hand_mesh(vertices: np.ndarray, faces: np.ndarray) -> ClosedHand:
    """The hand as a closed, outward mesh for inside tests.

    vertices: (V, 3) float, metres; faces: (F, 3) int, outward-oriented (MANO's convention).
    Coincident vertices are merged first (files that store each triangle's own corners would
    otherwise look like thousands of open boundaries), then every boundary loop is capped and a
    hand whose enclosed volume comes out negative is turned inside out.
    """
    v, f, merged = merge_vertices(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64))
    loops = len(boundary_loops(f))
    if loops:
        v, f = close_boundaries(v, f)
    if signed_volume(v, f) < 0:
        f = f[:, ::-1]
    return ClosedHand(np.ascontiguousarray(v), np.ascontiguousarray(f), loops, merged)
