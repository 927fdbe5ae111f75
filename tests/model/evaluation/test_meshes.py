"""Object cleaning (double-sided, duplicated, degenerate, mis-wound meshes) and hand closing."""

import numpy as np
import pytest
import trimesh

from model.errors import InputError
from model.evaluation.meshes import clean_object_mesh, orient_outward, prepare_hand_mesh
from model.geometry.winding import winding_numbers

from .conftest import double_sided


def _face_set(faces):
    """Faces as a set of oriented triangles (rotation-invariant)."""
    out = set()
    for a, b, c in faces.tolist():
        k = min((a, b, c), (b, c, a), (c, a, b))
        out.add(k)
    return out


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=2, radius=0.03)


def test_double_sided_mesh_becomes_the_single_sided_one(sphere):
    v, f = double_sided(sphere)
    # The trap: a double-sided mesh has winding number 0 at its centre.
    assert winding_numbers(np.zeros((1, 3)), v, f)[0] == pytest.approx(0.0, abs=1e-9)
    c = clean_object_mesh(v, f)
    np.testing.assert_array_equal(c.vertices, sphere.vertices)
    np.testing.assert_array_equal(c.faces, sphere.faces)
    r = c.report
    assert (r.merged_vertices, r.opposite_faces, r.duplicate_faces, r.flipped_faces) == (len(v) // 2, len(f) // 2, 0, 0)
    assert r.was_double_sided


def test_shuffled_double_sided_mesh_is_reoriented_outward(sphere):
    """When the back faces come first for some triangles, the kept set is mixed; it is re-wound."""
    rng = np.random.default_rng(0)
    v, f = double_sided(sphere)
    f = f[rng.permutation(len(f))]
    c = clean_object_mesh(v, f)
    assert c.report.opposite_faces == len(sphere.faces) and c.report.flipped_faces > 0
    assert _face_set(c.faces) == _face_set(sphere.faces)
    assert winding_numbers(np.zeros((1, 3)), c.vertices, c.faces)[0] == pytest.approx(1.0)


def test_orient_outward_fixes_random_and_global_inversion():
    rng = np.random.default_rng(1)
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    two = trimesh.util.concatenate([box, box.copy().apply_translation((0.3, 0, 0))])
    f = two.faces.copy()
    flip = rng.random(len(f)) < 0.5
    f[flip] = f[flip][:, ::-1]
    f[len(box.faces) :] = f[len(box.faces) :, ::-1]  # and the whole second box inside out
    out, n = orient_outward(two.vertices, f)
    assert _face_set(out) == _face_set(two.faces)
    w = winding_numbers(np.array([[0.0, 0, 0], [0.3, 0, 0], [0.15, 0, 0]]), two.vertices, out)
    np.testing.assert_allclose(w, [1, 1, 0], atol=1e-9)
    assert n == int((f != two.faces).any(1).sum())


def test_duplicates_degenerates_and_unused_vertices_are_dropped():
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    v = np.concatenate([box.vertices, [[1.0, 1.0, 1.0]]])  # an unused vertex
    f = np.concatenate([box.faces, box.faces[:3], [[0, 0, 1], [0, 1, 1]]])
    # A zero-area face on three distinct but collinear vertices.
    v = np.concatenate([v, [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0]]])
    f = np.concatenate([f, [[9, 10, 11]]])
    c = clean_object_mesh(v, f)
    r = c.report
    assert (r.duplicate_faces, r.opposite_faces, r.degenerate_faces, r.unused_vertices) == (3, 0, 3, 4)
    assert len(c.faces) == 12 and len(c.vertices) == 8
    assert trimesh.Trimesh(c.vertices, c.faces, process=False).is_watertight


def test_nothing_left_is_an_input_error():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(InputError, match="obj_faces"):
        clean_object_mesh(v, np.array([[0, 1, 2]]))


def test_prepare_hand_closes_an_open_wrist(hand):
    hv, hf = hand
    closed = prepare_hand_mesh(hv, hf)
    assert closed.capped_loops == 0 and len(closed.faces) == len(hf)  # the built-in hand is closed
    # Open it like MANO's wrist: drop the faces nearest the wrist plane x = min.
    centres = hv[hf].mean(1)
    open_f = hf[centres[:, 0] > hv[:, 0].min() + 0.004]
    assert not trimesh.Trimesh(hv, open_f, process=False).is_watertight
    c = prepare_hand_mesh(hv, open_f)
    assert c.capped_loops == 1
    m = trimesh.Trimesh(c.vertices, c.faces, process=False)
    assert m.is_watertight and m.volume > 0
    ref = trimesh.Trimesh(hv, hf, process=False).volume
    assert m.volume == pytest.approx(ref, rel=0.03)


def test_prepare_hand_merges_triangle_soup_and_fixes_inversion(hand):
    hv, hf = hand
    soup_v = hv[hf].reshape(-1, 3)  # every triangle with its own three corners
    soup_f = np.arange(len(soup_v)).reshape(-1, 3)[:, ::-1]  # and wound inwards
    c = prepare_hand_mesh(soup_v, soup_f)
    assert c.capped_loops == 0 and c.merged_vertices == len(soup_v) - len(hv)
    assert trimesh.Trimesh(c.vertices, c.faces, process=False).volume > 0


def test_orient_outward_on_a_large_mesh_of_many_pieces():
    """Over 46,341 faces the walk's int32 node ids overflowed a key (regression); 600 small spheres,
    a third of every sphere's faces flipped."""
    parts = [trimesh.creation.icosphere(1, 0.002).apply_translation((0.01 * i, 0, 0)) for i in range(600)]
    many = trimesh.util.concatenate(parts)
    f = many.faces.copy()
    f[::3] = f[::3, ::-1]
    out, n = orient_outward(many.vertices, f)
    assert len(f) > 46_341 and n == (len(f) + 2) // 3
    np.testing.assert_array_equal(out, many.faces)
