"""Outer surface of unions of convex pieces, against naive references (inclusion-exclusion volumes,
half-space occupancy, Monte-Carlo boundary area)."""

import numpy as np
import pytest
import trimesh

from model.errors import InputError
from model.geometry.winding import winding_numbers
from model.objects.convex_union import Hull, grown, union_surface


def _box(extents, centre):
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    return b.vertices, b.faces


@pytest.mark.parametrize(
    "offset",
    [
        (0.5, 0.3, 0.2),  # overlapping
        (0.3, 0.2, 1.0),  # touching on a face
        (0.3, 0.2, 1.0 + 5e-6),  # a 5 um gap, which the growth closes
        (0.3, 0.2, 1.0 - 5e-6),  # a 5 um overlap
        (1.0, 0.0, 0.0),  # side by side, flush faces
        (1.0 + 3e-6, 0.3, 0.0),  # side by side, shifted, a 3 um gap
    ],
)
def test_two_boxes(offset):
    grow = 1e-5
    v, f = union_surface([_box([1, 1, 1], [0, 0, 0]), _box([1, 1, 1], offset)], grow=grow)
    mesh = trimesh.Trimesh(v, f, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    # Inclusion-exclusion on the grown boxes.
    half = 0.5 + grow
    inter = np.prod([max(0.0, min(half, o + half) - max(-half, o - half)) for o in offset])
    assert mesh.volume == pytest.approx(2 * (2 * half) ** 3 - inter, rel=1e-9)


def test_spheres_and_three_boxes_are_watertight():
    s = trimesh.creation.icosphere(2)
    t = s.copy()
    t.apply_translation([0.8, 0.3, 0.1])
    for pieces in (
        [(s.vertices, s.faces), (t.vertices, t.faces)],
        [_box([1, 1, 1], [0, 0, 0]), _box([1, 1, 1], [1, 0, 0]), _box([1, 1, 1], [0.5, 0.2, 1])],
    ):
        v, f = union_surface(pieces)
        assert trimesh.Trimesh(v, f, process=False).is_watertight


def test_non_convex_piece_is_refused():
    torus = trimesh.creation.torus(1.0, 0.3)
    with pytest.raises(InputError, match="not a closed convex polyhedron"):
        union_surface([(torus.vertices, torus.faces)])


def test_grown_hull_moves_every_plane_out():
    v, f = _box([1, 2, 3], [0, 0, 0])
    g = grown(Hull(v), 0.01)
    np.testing.assert_allclose(np.ptp(g.vertices, axis=0), [1.02, 2.02, 3.02], atol=1e-9)


def test_random_blob_surface_is_the_union_boundary(pybullet_root):
    # Reference: the blob's convex hulls, grown as union_surface grows them, as half-spaces.
    blob = trimesh.load(pybullet_root / "random_urdfs" / "007" / "007.obj", force="mesh", process=False)
    blob = trimesh.Trimesh(blob.vertices * 0.015, blob.faces)
    pieces = [p for p in blob.split(only_watertight=False) if len(p.faces) >= 4]
    assert len(pieces) >= 3
    v, f = union_surface([(p.vertices, p.faces) for p in pieces])
    mesh = trimesh.Trimesh(v, f, process=False)
    hulls = [grown(Hull(p.vertices), 1e-5) for p in pieces]

    def occupancy(x):  # < 0 inside the union, > 0 outside, 0 on its boundary
        return np.min([h.signed(x) for h in hulls], axis=0)

    pts, _ = trimesh.sample.sample_surface(mesh, 2000, seed=0)
    assert np.abs(occupancy(pts)).max() < 1e-8  # on the boundary, never on an internal face

    # All of the boundary is there: its area by Monte Carlo over the hulls' surfaces.
    area = 0.0
    for k, h in enumerate(hulls):
        hm = trimesh.Trimesh(h.vertices, h.faces, process=False)
        s, _ = trimesh.sample.sample_surface(hm, 4000, seed=k)
        others = [g for j, g in enumerate(hulls) if j != k]
        area += hm.area * (np.min([g.signed(s) for g in others], axis=0) > 0).mean()
    assert mesh.area == pytest.approx(area, rel=0.03)

    rng = np.random.default_rng(1)
    q = rng.uniform(mesh.bounds[0] - 0.005, mesh.bounds[1] + 0.005, size=(400, 3))
    occ = occupancy(q)
    far = np.abs(occ) > 2e-4
    w = winding_numbers(q[far], v, f)
    np.testing.assert_allclose(w, (occ[far] < 0).astype(float), atol=1e-3)
