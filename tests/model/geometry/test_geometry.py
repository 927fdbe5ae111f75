"""Winding numbers, point-to-mesh distances and boundary closing, against naive references."""

import numpy as np
import pytest
import trimesh

from model.geometry.closure import boundary_loops, close_boundaries
from model.geometry.distance import closest_points_on_triangles, point_mesh_distance
from model.geometry.winding import winding_numbers


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=3, radius=1.0)


def test_winding_inside_outside_surface(sphere):
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.5, 1.5, size=(400, 3))
    r = np.linalg.norm(pts, axis=1)
    keep = np.abs(r - 1) > 0.05  # away from the faceted surface
    w = winding_numbers(pts[keep], sphere.vertices, sphere.faces)
    np.testing.assert_allclose(w, (r[keep] < 1).astype(float), atol=1e-6)
    # A hair inside / outside a face it is still exact (no leaking through the face).
    c, n = sphere.triangles_center[:20], sphere.face_normals[:20]
    np.testing.assert_allclose(winding_numbers(c - 1e-7 * n, sphere.vertices, sphere.faces), 1, atol=1e-6)
    np.testing.assert_allclose(winding_numbers(c + 1e-7 * n, sphere.vertices, sphere.faces), 0, atol=1e-6)


def test_winding_of_double_covered_and_inverted(sphere):
    q = np.zeros((1, 3))
    assert winding_numbers(q, sphere.vertices, sphere.faces[:, ::-1])[0] == pytest.approx(-1.0)
    both = np.concatenate([sphere.faces, sphere.faces])
    assert winding_numbers(q, sphere.vertices, both)[0] == pytest.approx(2.0)


def _naive_closest(p, a, b, c):
    """Dense search over barycentric samples plus exact edge projections (reference)."""
    best, bd = None, np.inf
    for u in np.linspace(0, 1, 101):
        for v in np.linspace(0, 1 - u, max(2, int(101 * (1 - u)))):
            x = a + u * (b - a) + v * (c - a)
            d = np.linalg.norm(p - x)
            if d < bd:
                best, bd = x, d
    for s, e in ((a, b), (b, c), (c, a)):
        t = np.clip((p - s) @ (e - s) / ((e - s) @ (e - s)), 0, 1)
        x = s + t * (e - s)
        if np.linalg.norm(p - x) < bd:
            best, bd = x, np.linalg.norm(p - x)
    return best


def test_closest_point_matches_naive():
    rng = np.random.default_rng(1)
    for _ in range(25):
        a, b, c = rng.normal(size=(3, 3))
        p = rng.normal(size=3) * 2
        got = closest_points_on_triangles(p, a, b, c)
        ref = _naive_closest(p, a, b, c)
        assert np.linalg.norm(p - got) <= np.linalg.norm(p - ref) + 1e-9
        assert np.linalg.norm(p - got) == pytest.approx(np.linalg.norm(p - ref), abs=2e-3)


def test_point_mesh_distance_matches_trimesh(sphere):
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(200, 3))
    _, ref, _ = trimesh.proximity.closest_point(sphere, pts)
    np.testing.assert_allclose(point_mesh_distance(pts, sphere.vertices, sphere.faces), ref, atol=1e-9)


def test_close_boundaries_caps_open_cylinder():
    cyl = trimesh.creation.cylinder(radius=0.5, height=2.0, sections=24)
    # Remove the two caps: faces whose normal is along z.
    side = np.abs(cyl.face_normals[:, 2]) < 0.5
    open_faces = cyl.faces[side]
    verts, _ = cyl.vertices, None
    assert len(boundary_loops(open_faces)) == 2
    v2, f2 = close_boundaries(cyl.vertices, open_faces)
    closed = trimesh.Trimesh(v2, f2, process=False)
    assert closed.is_watertight and closed.is_winding_consistent
    assert closed.volume == pytest.approx(cyl.volume, rel=1e-9)
    np.testing.assert_array_equal(v2[: len(verts)], verts)
    # A closed mesh comes back unchanged.
    v3, f3 = close_boundaries(closed.vertices, closed.faces)
    assert len(v3) == len(v2) and len(f3) == len(f2)
