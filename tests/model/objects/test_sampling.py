"""Seeded surface samples (on the surface, against the exact point-to-mesh distance) and poses."""

import numpy as np
import pytest

from model.errors import InputError
from model.geometry.distance import point_mesh_distance
from model.objects import load_object, random_pose, random_rotation, random_scale, sample_surface


@pytest.fixture(scope="module")
def torus():
    return load_object("prim/torus_d090_t030mm")


def test_sampling_is_deterministic_in_the_seed(torus):
    a = sample_surface(torus, 500, seed=3)
    b = sample_surface(torus, 500, seed=3)
    c = sample_surface(torus, 500, seed=4)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.normals, b.normals)
    assert not np.array_equal(a.points, c.points)
    g1, g2 = np.random.default_rng(9), np.random.default_rng(9)
    np.testing.assert_array_equal(sample_surface(torus, 50, g1).points, sample_surface(torus, 50, g2).points)


def test_samples_lie_on_the_surface_with_unit_normals(torus):
    s = sample_surface(torus, 3000, seed=0)
    assert s.points.shape == s.normals.shape == (3000, 3)
    assert s.points.dtype == s.normals.dtype == np.float32
    d = point_mesh_distance(s.points[:400], torus.vertices, torus.faces)
    assert d.max() < 1e-7  # metres: float32 rounding of ~5 cm coordinates
    np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1, atol=1e-6)
    # Outward: the torus is centred, so a normal points away from the tube's core circle.
    p, n = s.points.astype(float), s.normals.astype(float)
    core = np.column_stack([p[:, :2], np.zeros(len(p))])
    core *= (0.03 / np.maximum(np.linalg.norm(core, axis=1), 1e-12))[:, None]  # major radius 30 mm
    assert ((p - core) * n).sum(1).min() > 0


def test_samples_of_a_blob_lie_on_it(pybullet_root):
    blob = load_object("pb/random_007")
    s = sample_surface(blob, 300, seed=1)
    assert point_mesh_distance(s.points, blob.vertices, blob.faces).max() < 1e-7


@pytest.mark.parametrize("n", [0, -3, 2.5, True])
def test_bad_count(torus, n):
    with pytest.raises(InputError, match="n must be a positive int"):
        sample_surface(torus, n)


def test_bad_seed(torus):
    with pytest.raises(InputError, match="seed must be an int or a numpy Generator"):
        sample_surface(torus, 10, seed="x")


def test_random_pose():
    p = random_pose(5, max_translation=0.03)
    q = random_pose(5, max_translation=0.03)
    np.testing.assert_array_equal(p.rotation, q.rotation)
    np.testing.assert_array_equal(p.translation, q.translation)
    np.testing.assert_allclose(p.rotation @ p.rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(p.rotation) == pytest.approx(1.0)
    assert np.abs(p.translation).max() <= 0.03
    x = np.array([[0.01, 0.02, 0.03]], dtype=np.float32)
    np.testing.assert_allclose(p.apply(x), x @ p.rotation.T + p.translation, rtol=1e-6)
    assert p.apply(x).dtype == np.float32
    with pytest.raises(InputError):
        random_pose(0, max_translation=-1)


def test_random_rotation_is_uniform():
    # Uniform on SO(3): E[R] = 0 and the rotation angle has density (1 - cos t) / pi, mean pi/2 + 2/pi.
    rng = np.random.default_rng(0)
    rs = np.array([random_rotation(rng) for _ in range(4000)])
    np.testing.assert_allclose(rs.mean(0), 0, atol=0.05)
    angle = np.arccos(np.clip((np.trace(rs, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert angle.mean() == pytest.approx(np.pi / 2 + 2 / np.pi, abs=0.03)


def test_random_scale():
    s = [random_scale(i) for i in range(500)]
    assert min(s) >= 0.8 and max(s) <= 1.2
    assert random_scale(7) == random_scale(7)
    assert np.mean(np.log(s)) == pytest.approx(0.0, abs=0.02)  # log-uniform on a ratio-symmetric range
    assert 0.5 <= random_scale(1, 0.5, 0.5) <= 0.5
    with pytest.raises(InputError):
        random_scale(0, 1.2, 0.8)
