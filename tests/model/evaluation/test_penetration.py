"""Penetration volume and depth against analytic and naive references."""

import numpy as np
import pytest
import trimesh

from model.evaluation.meshes import clean_object_mesh, prepare_hand_mesh
from model.evaluation.penetration import penetration_depth, penetration_volume, surface_voxel_centres

from .conftest import double_sided, palm_box

PITCH = 0.005


def test_surface_voxels_of_a_cube_are_its_lattice_shell():
    """A 4 cm cube at the origin: its faces lie on voxel-centre planes, so the surface voxels are
    the 9×9×9 lattice minus the 7×7×7 interior (no filling)."""
    cube = trimesh.creation.box((0.04, 0.04, 0.04))
    c = surface_voxel_centres(cube.vertices, cube.faces, PITCH)
    assert len(c) == 9**3 - 7**3
    np.testing.assert_allclose(np.abs(c).max(1), 0.02, atol=1e-12)


def test_volume_matches_a_naive_count_for_a_box_hand():
    cube = trimesh.creation.box((0.04, 0.04, 0.04))
    lo, hi = np.array([0.0112, -0.0138, -0.05]), np.array([0.05, 0.0162, 0.05])
    hand = trimesh.creation.box(bounds=np.stack([lo, hi]))
    # Naive reference: every lattice point of the cube's shell, tested against the box's bounds.
    g = np.stack(np.meshgrid(*[np.arange(-4, 5)] * 3, indexing="ij"), -1).reshape(-1, 3) * PITCH
    shell = g[np.isclose(np.abs(g).max(1), 0.02)]
    expected = int(np.all((shell > lo) & (shell < hi), axis=1).sum())
    assert expected == 66
    r = penetration_volume(hand.vertices, hand.faces, cube.vertices, cube.faces, PITCH)
    assert (r.inside_voxels, r.object_voxels) == (expected, 386)
    assert r.volume_cm3 == pytest.approx(expected * 0.125)


def test_depth_is_exact_on_an_analytic_case(hand):
    """A box far wider than the hand, its top face 12 mm above the hand's lowest vertex: that vertex
    is the deepest, 1.2 cm from the surface (the sides are over 3 cm away)."""
    hv, _ = hand
    d = 0.012
    top = hv[:, 2].min() + d
    box = trimesh.creation.box(bounds=[[-0.05, -0.08, top - 0.1], [0.21, 0.11, top]])
    r = penetration_depth(hv, box.vertices, box.faces)
    assert r.depth_cm == pytest.approx(d * 100, abs=1e-9)
    assert r.inside_vertices == int((hv[:, 2] < top).sum()) > 0


def test_depth_matches_trimesh_signed_distance(hand):
    """Naive reference: trimesh's signed distance (positive inside) on a convex cylinder."""
    hv, _ = hand
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.12, sections=48)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # axis along y
    cyl.apply_translation((0.06, 0.0, hv[:, 2].min() + 0.01 - 0.03))
    ref = trimesh.proximity.signed_distance(cyl, hv)
    r = penetration_depth(hv, cyl.vertices, cyl.faces)
    assert r.depth_cm == pytest.approx(ref.max() * 100, abs=1e-7)
    assert 0.9 < r.depth_cm < 1.0  # 1 cm into a faceted cylinder, a little less at the deepest vertex
    assert r.inside_vertices == int((ref > 1e-9).sum())


def test_no_contact_gives_zero(hand):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    closed = prepare_hand_mesh(hv, hf)
    assert penetration_volume(closed.vertices, closed.faces, box.vertices, box.faces).inside_voxels == 0
    assert penetration_depth(hv, box.vertices, box.faces).depth_cm == 0.0


def test_double_sided_object_trap(hand):
    """Uncleaned, a double-sided object hides the penetration from the winding number; cleaned, the
    figures equal the single-sided object's."""
    hv, hf = hand
    box = palm_box(hv, -0.01)
    v2, f2 = double_sided(box)
    assert penetration_depth(hv, v2, f2).inside_vertices == 0  # the trap
    clean = clean_object_mesh(v2, f2)
    closed = prepare_hand_mesh(hv, hf)
    a = penetration_depth(hv, box.vertices, box.faces)
    b = penetration_depth(hv, clean.vertices, clean.faces)
    assert a == b and a.depth_cm > 0.5
    va = penetration_volume(closed.vertices, closed.faces, box.vertices, box.faces)
    vb = penetration_volume(closed.vertices, closed.faces, clean.vertices, clean.faces)
    assert va == vb and va.volume_cm3 > 5
