import numpy as np
import pytest
import trimesh

from model.completion.shape_prior import ShapePriorCompletion
from model.completion.weights import LearnedCompletion
from model.dcog.occlusion import MIN_THICKNESS_M, back_depths, camera_frame
from model.objects.views import camera_view, exit_distances
from model.weights import shipped_weights


def _view(mesh, camera=(0.25, 0.1, 0.12), n=1500, seed=5):
    v = camera_view(mesh, n, seed, camera=np.asarray(camera, dtype=float))
    return v, camera_frame(v.points, v.camera)[1]


@pytest.fixture(scope="module")
def learned():
    return LearnedCompletion.load(shipped_weights("completion"))


def test_a_cans_back_is_the_fitted_cylinders_and_beats_both_other_guesses(learned):
    can = trimesh.creation.cylinder(0.033, 0.12, sections=96)
    v, q = _view(can)
    truth = exit_distances(can, v.camera, v.points)
    ok = np.isfinite(truth)
    guess = ShapePriorCompletion(learned)

    def err(depth):
        return float(np.median(np.abs(depth - truth)[ok])) * 1000

    fitted, rim, net = err(guess.back_depths(q)), err(back_depths(q)), err(learned.back_depths(q))
    assert fitted < 1.0 and fitted < rim / 3 and fitted < net / 3, (fitted, rim, net)
    # in millimetres the same depths come out in millimetres
    np.testing.assert_allclose(guess.back_depths(1000 * q, 0.001), 1000 * guess.back_depths(q), rtol=1e-6)
    assert guess.describe(v.points, v.camera).startswith("the view fits a cylinder 66.")


def test_where_no_shape_fits_the_fallback_guesses(learned):
    v, q = _view(trimesh.creation.torus(0.05, 0.018))
    with_net, alone = ShapePriorCompletion(learned), ShapePriorCompletion()
    np.testing.assert_array_equal(with_net.back_depths(q), learned.back_depths(q))
    np.testing.assert_array_equal(alone.back_depths(q), back_depths(q))
    assert "the learned completion guesses its back" in with_net.describe(v.points, v.camera)
    assert "the rim sphere guesses its back" in alone.describe(v.points, v.camera)


def test_every_back_is_at_least_the_thinnest_behind_its_point():
    v, q = _view(trimesh.creation.icosphere(4, 0.03))
    depth = ShapePriorCompletion().back_depths(q)
    assert (depth >= np.linalg.norm(q, axis=1) + MIN_THICKNESS_M - 1e-12).all()
