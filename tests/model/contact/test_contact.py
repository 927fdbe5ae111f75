"""Contact-map annotation (paper III-A) and the geometric proposer."""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from model.contact.annotate import annotate_contacts, scaled_k
from model.contact.proposer import propose_contacts
from model.hand.topology import FINGERS


def test_scaled_k():
    assert scaled_k(3000) == 50 and scaled_k(6000) == 100 and scaled_k(30) == 1


def test_annotation_k_nearest_and_nearest_finger_wins():
    pts = np.stack([np.linspace(0, 0.1, 101), np.zeros(101), np.zeros(101)], 1)
    hand = np.array([[0.0, 0.001, 0.0], [0.1, 0.001, 0.0], [0.052, 0.001, 0.0], [0.5, 0, 0], [0.6, 0, 0]])
    tips = {f: np.array([i]) for i, f in enumerate(FINGERS)}
    lab = annotate_contacts(pts, hand, tips, k=10)
    # thumb tip at x=0 claims its 10 nearest points x = 0..0.009; index at x=0.1 likewise.
    assert np.all(lab[:10] == 1) and np.all(lab[-10:] == 2)
    # middle at x=0.052 claims x=0.047..0.057 (10 nearest), the rest stay 0 unless claimed
    assert np.all(lab[48:57] == 3)
    assert np.count_nonzero(lab) == 30
    # ring and pinky are far away: without a cut they still claim their nearest points (paper),
    # overlapping points go to the nearer finger: index keeps x near 0.1.
    lab2 = annotate_contacts(pts, np.vstack([hand[:4], [0.2, 0, 0]]), tips, k=10)
    assert np.all(lab2[-10:] == 2)
    # with a distance cut fingers off the object claim nothing
    lab3 = annotate_contacts(pts, hand, tips, k=10, max_distance=0.01)
    assert not np.any(lab3 == 4) and not np.any(lab3 == 5)


def _box_cloud(n=3000):
    m = trimesh.creation.box((0.07, 0.05, 0.12))
    pts, _ = trimesh.sample.sample_surface(m, n, seed=0)
    return np.asarray(pts)


def test_proposer_layout_on_a_box():
    pts = _box_cloud()
    lab = propose_contacts(pts, seed=0)
    counts = np.bincount(lab, minlength=6)
    assert np.all(counts[1:] >= 20)
    cent = np.stack([pts[lab == c].mean(0) for c in range(1, 6)])
    # thumb opposes the fingers across the narrowest axis that fits the hand (y, 5 cm)
    assert np.sign(cent[0, 1]) == -np.sign(cent[1:, 1]).mean()
    assert abs(cent[0, 1]) > 0.02 and np.all(np.abs(cent[1:, 1]) > 0.02)
    # fingers lined up along the long axis (z) at about finger spacing
    z = cent[1:, 2]
    assert np.all(np.diff(z) < 0) or np.all(np.diff(z) > 0)
    assert 0.012 < np.abs(np.diff(z)).mean() < 0.025


def test_proposer_seeded_and_rotation_equivariant():
    pts = _box_cloud() + np.array([0, 0.004, 0])
    pts = pts[np.argsort(pts[:, 0])]
    a, b = propose_contacts(pts, seed=3), propose_contacts(pts, seed=3)
    assert np.array_equal(a, b)
    assert not all(np.array_equal(a, propose_contacts(pts, seed=s)) for s in range(4, 8))
    # An asymmetric cloud rotated gets the same labels.
    m = trimesh.util.concatenate([trimesh.creation.box((0.07, 0.05, 0.12)), trimesh.creation.icosphere(radius=0.02)])
    m.vertices[m.vertices[:, 2] > 0.05] *= [1.2, 1.0, 1.0]
    p, _ = trimesh.sample.sample_surface(m, 2000, seed=2)
    p = np.asarray(p) + [0.01, 0.02, 0.03]
    Q = Rotation.from_euler("zyx", [40, 20, -60], degrees=True).as_matrix()
    l1 = propose_contacts(p - p.mean(0), seed=1)
    l2 = propose_contacts((p - p.mean(0)) @ Q.T, seed=1)
    assert (l1 == l2).mean() > 0.99


def test_proposer_small_object_keeps_every_finger():
    m = trimesh.creation.icosphere(radius=0.015)
    pts, _ = trimesh.sample.sample_surface(m, 500, seed=0)
    lab = propose_contacts(np.asarray(pts), seed=0)
    assert all(np.any(lab == c) for c in range(1, 6))


def test_proposer_bad_input():
    from model.errors import InputError

    with pytest.raises(InputError):
        propose_contacts(np.zeros((5, 3)))


def _centroids(pts, lab):
    return np.stack([pts[lab == c].mean(0) for c in range(1, 6)])


def test_styles_change_the_layout_as_they_say():
    from model.contact.proposer import GraspStyle

    pts = _box_cloud()  # 7 x 5 x 12 cm: y (5 cm) and x (7 cm) fit the hand's aperture
    across_y = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle(axis_rank=0)))
    across_x = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle(axis_rank=1)))
    assert abs(across_y[0, 1]) > 0.02 and abs(across_x[0, 0]) > 0.03  # the thumb on the opposed face
    assert np.sign(across_x[0, 0]) == -np.sign(across_x[1:, 0]).mean()
    # The thumb opposite the index instead of between index and middle: along the finger line (z).
    plain = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle()))
    by_index = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle(thumb_offset=1.5)))
    assert abs(by_index[0, 2] - by_index[1, 2]) < 0.006 < abs(plain[0, 2] - plain[1, 2])
    # Wrapped fingertips move round the object, off the face opposite the thumb.
    wrapped = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle(wrap_deg=60)))
    assert np.abs(wrapped[1:, 0] - plain[1:, 0]).mean() > 0.015
    assert np.abs(wrapped[1:, 1]).mean() < np.abs(plain[1:, 1]).mean()
    # Reach holds the object near one end of the finger line: the fingers shift by the room they
    # leave there (12 cm / 2 - 1.5 spacings, about 3 cm).
    near_end = _centroids(pts, propose_contacts(pts, seed=0, style=GraspStyle(reach=1.0)))
    assert 0.02 < abs(near_end[1:, 2].mean() - plain[1:, 2].mean()) < 0.04


def test_every_random_style_gives_every_finger_points():
    from model.contact.proposer import random_style

    clouds = [
        _box_cloud(1000),
        np.asarray(trimesh.sample.sample_surface(trimesh.creation.icosphere(3, radius=0.006), 500, seed=0)[0]),
        np.asarray(trimesh.sample.sample_surface(trimesh.creation.cylinder(0.03, 0.2), 1500, seed=0)[0]),
    ]
    rng = np.random.default_rng(0)
    for pts in clouds:
        for s in range(25):
            lab = propose_contacts(pts, seed=s, style=random_style(rng))
            assert np.all(np.bincount(lab, minlength=6)[1:] > 0)
