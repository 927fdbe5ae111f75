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


def test_the_unseen_surface_of_a_fitted_can_completes_it_as_densely_as_it_was_seen():
    from scipy.spatial import cKDTree

    from model.dcog.scene import Scene

    can = trimesh.creation.cylinder(0.033, 0.12, sections=96)
    v, q = _view(can)
    surface = ShapePriorCompletion(surface=True)
    back = surface.unseen_surface(v.points, v.camera)
    assert ShapePriorCompletion().unseen_surface(v.points, v.camera) is None  # the rays' exits instead
    # every point faces away from the camera, on the can
    assert np.median(surface.solid(v.points, v.camera).distance(back)) < 1e-4
    facing = np.einsum("ij,ij->i", can.face_normals[can.nearest.on_surface(back)[2]], v.camera - back)
    assert (facing < 0).mean() > 0.98
    # seen and unseen together cover the whole can at about the seen points' spacing
    whole = np.concatenate([v.points, back])
    dense = can.sample(5000)
    gaps = cKDTree(whole).query(dense)[0]
    spacing = np.median(cKDTree(v.points).query(v.points, k=2)[0][:, 1])
    assert np.percentile(gaps, 95) < 3 * spacing
    assert 0.5 * len(v.points) < len(back) <= 2 * len(v.points)
    cloud, scene = Scene.of(camera=v.camera).completed(v.points, guess=surface)
    np.testing.assert_array_equal(scene.back, back)
    assert scene.solid is not None and len(cloud) == len(v.points) + len(back)
    # where nothing fits, the rays' exits are the back as before
    t, tq = _view(trimesh.creation.torus(0.05, 0.018))
    assert surface.unseen_surface(t.points, t.camera) is None


def test_a_bottles_back_is_its_fitted_profiles_only_where_solids_of_revolution_are_asked_for(learned):
    from model.completion.shape_prior import with_shape_prior

    profile = np.array([[0.0, 0.0], [0.035, 0.0], [0.035, 0.14], [0.012, 0.19], [0.012, 0.22], [0.0, 0.22]])
    bottle = trimesh.creation.revolve(profile, sections=64)
    v, q = _view(bottle, camera=(0.3, 0.05, 0.15))
    truth = exit_distances(bottle, v.camera, v.points)
    ok = np.isfinite(truth)
    turned, plain = with_shape_prior(learned, "revolution"), with_shape_prior(learned, "rays")

    def err(depth):
        return float(np.median(np.abs(depth - truth)[ok])) * 1000

    assert err(turned.back_depths(q)) < 0.5 < err(learned.back_depths(q)) / 3
    np.testing.assert_array_equal(plain.back_depths(q), learned.back_depths(q))
    assert turned.describe(v.points, v.camera).startswith("the view fits a solid of revolution up to 70.")
    assert plain.describe(v.points, v.camera).startswith("no sphere, cylinder or box fits the view")
    assert turned.solid(v.points, v.camera).kind == "revolution"
