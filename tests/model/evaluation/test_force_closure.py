"""Force closure (GraspIt's Ferrari–Canny ε, μ = 0.5) against cases whose answer is known."""

import numpy as np
import pytest
import trimesh

from model.evaluation.force_closure import (
    Contacts,
    contact_wrenches,
    epsilon_quality,
    force_closure,
    grasp_contacts,
)
from model.evaluation.penetration import inside_mask

HALF = 0.0212


def pad(x: float, y: float = 0.0, size: float = 0.03, thickness: float = 0.004) -> trimesh.Trimesh:
    """A finely meshed square pad whose inner face lies on the plane x (facing the origin)."""
    p = trimesh.creation.box((thickness, size, size)).subdivide_to_size(0.003)
    p.apply_translation((x + np.sign(x) * thickness / 2, y, 0))
    return p


def closure(*pads: trimesh.Trimesh, friction: float = 0.5):
    cube = trimesh.creation.box((2 * HALF,) * 3)
    hand = trimesh.util.concatenate(list(pads))
    inside = inside_mask(hand.vertices, cube.vertices, cube.faces)
    return force_closure(hand.vertices, cube.vertices, cube.faces, inside, friction)


def test_two_opposing_pads_close_a_box():
    fc = closure(pad(HALF), pad(-HALF))
    assert fc.force_closure and fc.epsilon > 0.05 and fc.contacts >= 8 and fc.friction == 0.5


def test_one_pad_does_not():
    fc = closure(pad(HALF))
    assert not fc.force_closure and fc.epsilon == 0 and fc.contacts > 0


def test_two_pads_on_the_same_face_do_not():
    fc = closure(pad(HALF, 0.012, size=0.015), pad(HALF, -0.012, size=0.015))
    assert not fc.force_closure and fc.epsilon == 0


def test_without_friction_two_opposing_pads_do_not():
    assert not closure(pad(HALF), pad(-HALF), friction=0.0).force_closure


def test_epsilon_grows_with_friction():
    lo, hi = closure(pad(HALF), pad(-HALF), friction=0.3), closure(pad(HALF), pad(-HALF), friction=0.8)
    assert 0 < lo.epsilon < hi.epsilon


def test_pads_3mm_off_count_and_4mm_off_do_not():
    near = closure(pad(HALF + 0.0029), pad(-HALF - 0.0029))
    far = closure(pad(HALF + 0.0041), pad(-HALF - 0.0041))
    assert near.contacts > 0 and far.contacts == 0 and not far.force_closure


def test_contacts_are_merged_per_8mm_cell_with_inward_normals():
    cube = trimesh.creation.box((2 * HALF,) * 3)
    p = pad(HALF)
    c = grasp_contacts(p.vertices, cube.vertices, cube.faces, np.zeros(len(p.vertices), bool))
    np.testing.assert_allclose(c.points[:, 0], HALF, atol=1e-9)  # on the +x face
    np.testing.assert_allclose(c.normals, np.tile([-1.0, 0, 0], (len(c.normals), 1)), atol=1e-9)
    cells = np.floor(c.points / 0.008).astype(int)
    assert len(np.unique(cells, axis=0)) == len(c.points)  # one contact per cell
    assert 4 <= len(c.points) <= 25  # a 3 x 3 cm patch over 8 mm cells


def test_epsilon_of_a_known_wrench_set():
    """The 12 wrenches ±e_i (i = 1..6) span a cross-polytope whose facets are 1/sqrt(6) from the origin."""
    W = np.concatenate([np.eye(6), -np.eye(6)])
    assert epsilon_quality(W) == pytest.approx(1 / np.sqrt(6))
    shifted = W + [0.2, 0, 0, 0, 0, 0]  # nearer one side
    assert epsilon_quality(shifted) == pytest.approx((1 - 0.2) / np.sqrt(6))
    assert epsilon_quality(np.eye(6)) == 0.0  # origin outside
    assert epsilon_quality(np.zeros((0, 6))) == 0.0


def test_wrench_torques_are_divided_by_the_radius():
    c = Contacts(np.array([[0.02, 0.0, 0.0]]), np.array([[-1.0, 0.0, 0.0]]))
    w1 = contact_wrenches(c, np.zeros(3), 0.02)
    w2 = contact_wrenches(c, np.zeros(3), 0.04)
    assert w1.shape == (8, 6)
    np.testing.assert_allclose(w1[:, :3], w2[:, :3])
    np.testing.assert_allclose(w1[:, 3:], 2 * w2[:, 3:])
    # Every edge has unit normal force and tangential part mu.
    np.testing.assert_allclose(w1[:, 0], -1.0)
    np.testing.assert_allclose(np.linalg.norm(w1[:, 1:3], axis=1), 0.5)
