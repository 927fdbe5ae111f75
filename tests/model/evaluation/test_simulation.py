"""The drop test: free fall against a reference integrator, a pinch that holds, determinism."""

import numpy as np
import pytest
import trimesh

from model.evaluation.config import SimulationParams, VhacdParams
from model.evaluation.simulation import drop_displacement, prepared_object, simulation_displacement

from .conftest import FREE_FALL_CM, plates


def _reference_fall_cm(p: SimulationParams, linear_damping: float = 0.04) -> float:
    """Naive reference: semi-implicit Euler with Bullet's multibody base damping,
    a = g - damping · (1 + |v|) · v (pybullet's default damping is 0.04)."""
    g = float(np.linalg.norm(p.gravity_m_s2))
    v = x = 0.0
    for _ in range(p.steps):
        v += p.time_step_s * (g - linear_damping * (1 + abs(v)) * v)
        x += v * p.time_step_s
    return x * 100


def test_free_fall_matches_the_integrator(vhacd_cache):
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    box.apply_translation((0.1, -0.2, 0.3))
    p = SimulationParams()
    r, dec = simulation_displacement(None, None, box.vertices, box.faces, p, VhacdParams(), vhacd_cache)
    assert r.displacement_cm == pytest.approx(_reference_fall_cm(p), rel=1e-7)
    assert r.displacement_cm == pytest.approx(FREE_FALL_CM, abs=1e-5)
    # Close to 0.5 g t² = 10.42 cm; semi-implicit Euler overshoots it by ~3 %.
    assert 0.5 * 9.8 * (35 / 240) ** 2 * 100 < r.displacement_cm < 10.72
    np.testing.assert_allclose(r.start_m, box.vertices.mean(0))
    np.testing.assert_allclose(r.end_m - r.start_m, [0, r.displacement_cm / 100, 0], atol=1e-9)  # along +y


@pytest.mark.parametrize(("half_gap", "held"), [(0.0202, True), (0.0312, False)])
def test_object_pinched_between_static_plates(vhacd_cache, half_gap, held):
    """A 4.24 cm cube between two static plates that overlap it by 1 mm is held by friction (it is
    squeezed a few mm sideways, far under the 2 cm threshold); the same plates 1 cm away from it let
    it fall freely."""
    cube = trimesh.creation.box((0.0424, 0.0424, 0.0424))
    hand = plates(half_gap)
    r, _ = simulation_displacement(
        hand.vertices, hand.faces, cube.vertices, cube.faces, SimulationParams(), VhacdParams(), vhacd_cache
    )
    if held:
        assert r.displacement_cm < 1.0  # 0.30 cm with pybullet 3.2.7
    else:
        assert r.displacement_cm == pytest.approx(FREE_FALL_CM, abs=1e-5)


def test_without_friction_the_pinch_slips(vhacd_cache):
    """Proves the friction setting reaches the bodies: at friction 0 the pinched cube falls."""
    cube = trimesh.creation.box((0.0424, 0.0424, 0.0424))
    hand = plates(0.0202)
    r, _ = simulation_displacement(
        hand.vertices,
        hand.faces,
        cube.vertices,
        cube.faces,
        SimulationParams(lateral_friction=0.0),
        VhacdParams(),
        vhacd_cache,
    )
    assert r.displacement_cm > 5


def test_repeated_drops_are_identical(vhacd_cache, hand):
    hv, hf = hand
    box = trimesh.creation.box((0.08, 0.08, 0.04))
    box.apply_translation((0.06, 0.0, hv[:, 2].min() - 0.02 + 0.003))
    with prepared_object(box.vertices, box.faces, VhacdParams(), vhacd_cache) as obj:
        a = drop_displacement(hv, hf, obj, SimulationParams())
        b = drop_displacement(hv, hf, obj, SimulationParams())
    assert a.displacement_cm == b.displacement_cm
    np.testing.assert_array_equal(a.end_m, b.end_m)


def test_no_cache_leaves_nothing(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    r, dec = simulation_displacement(None, None, box.vertices, box.faces, SimulationParams(), VhacdParams(), None)
    assert not dec.cache_hit and not dec.path.exists()
    assert r.displacement_cm == pytest.approx(FREE_FALL_CM, abs=1e-5)
    assert list(tmp_path.iterdir()) == []
