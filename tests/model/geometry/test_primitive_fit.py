import numpy as np
import pytest
import trimesh

from model.dcog.occlusion import camera_frame
from model.geometry.primitive_fit import Box, Cylinder, Revolution, Sphere, fit_primitive, local_planes
from model.objects.views import camera_view, exit_distances


def _seen(mesh, camera, noise=(0.0, 0.0), seed=3):
    """A view of the mesh: (points in the camera frame, the camera, the rotation into it)."""
    v = camera_view(mesh, 2000, seed, camera=np.asarray(camera, dtype=float), noise_m=noise)
    rot, q = camera_frame(v.points, v.camera)
    return q, v, rot


def _exit_error_mm(shape, mesh, v, q, rot):
    """Median |shape's exit - the mesh's| along 200 of the view's rays, mm."""
    pick = np.random.default_rng(0).choice(len(q), 200, replace=False)
    truth = exit_distances(mesh, v.camera, v.points[pick])
    d = q[pick] / np.linalg.norm(q[pick], axis=1, keepdims=True)
    ok = np.isfinite(truth) & np.isfinite(shape.exit(d))
    assert ok.mean() > 0.8
    return float(np.median(np.abs(shape.exit(d) - truth)[ok])) * 1000


def test_rays_leave_each_shape_where_the_geometry_says():
    d = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])
    s = Sphere(np.array([0.0, 0.0, 0.5]), 0.1)
    np.testing.assert_allclose(s.exit(d[:1]), [0.6])
    assert np.isnan(s.exit(d[2:])).all()  # a ray that misses has no exit
    # a can lying across the view: a central ray goes through its full diameter
    c = Cylinder(np.array([0.0, 0.0, 0.5]), np.array([0.0, 1.0, 0.0]), 0.03, 0.05)
    np.testing.assert_allclose(c.exit(d[:1]), [0.53])
    # a can standing along the view: the ray leaves through the far lid
    c = Cylinder(np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]), 0.03, 0.05)
    np.testing.assert_allclose(c.exit(d[:1]), [0.55])
    # the same can as a solid of revolution
    r = Revolution(np.array([0.0, 0.0, 0.5]), np.array([0.0, 1.0, 0.0]), np.array([-0.05, 0.05]), np.full(2, 0.03))
    np.testing.assert_allclose(r.exit(d[:1]), [0.53], atol=1e-6)
    assert np.isnan(r.exit(d[2:])).all()
    # an hourglass along the view: the ray leaves it at its waist's end, though it enters again after
    glass = Revolution(
        np.array([0.0, 0.0, 0.5]),
        np.array([0.0, 0.0, 1.0]),
        np.array([-0.05, -0.01, 0.01, 0.05]),
        np.array([0.03, 0.001, 0.001, 0.03]),
    )
    ray = np.array([[0.0, 0.004, 1.0]]) / np.hypot(0.004, 1.0)
    # at depth z the ray is 0.004 z off the axis, the waist 0.03 - 0.725 (z - 0.45) wide
    z = (0.03 + 0.725 * 0.45) / (0.725 + 0.004)
    assert glass.exit(ray)[0] == pytest.approx(z * np.hypot(0.004, 1.0), abs=1e-6)
    b = Box(np.array([0.0, 0.0, 0.5]), np.eye(3), np.array([0.5, 0.5, 0.02]))
    np.testing.assert_allclose(b.exit(d[:2]), [0.52, 0.52 / 0.8])
    # points on each surface are at distance 0; the centre is as far as the nearest face
    np.testing.assert_allclose(b.distance(np.array([[0.0, 0.0, 0.48], [0.0, 0.0, 0.5]])), [0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(c.distance(np.array([[0.03, 0.0, 0.5], [0.0, 0.0, 0.55]])), [0.0, 0.0], atol=1e-12)


def test_local_planes_read_the_noise_along_the_rays():
    # a flat face seen square on, with 1.5 mm of depth noise: the roughness is about that noise,
    # not the fraction of it a tilted plane would leave
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.04, 0.04, size=(3000, 2))
    q = np.c_[xy, np.full(3000, 0.3) + rng.normal(0, 0.0015, 3000)]
    normals, rough = local_planes(q)
    assert 0.0008 < np.median(rough) < 0.0012  # 0.67 sigma, less a little for the fit
    assert np.median(np.abs(normals[:, 2])) > 0.98


@pytest.mark.parametrize(
    "mesh, kind",
    [
        (trimesh.creation.icosphere(4, 0.04), "sphere"),
        (trimesh.creation.cylinder(0.033, 0.12, sections=96), "cylinder"),
        (trimesh.creation.box([0.09, 0.06, 0.03]), "box"),
    ],
)
@pytest.mark.parametrize("noise", [(0.0, 0.0), (0.0015, 0.0015)])
def test_a_view_of_a_primitive_is_fitted_and_its_back_found(mesh, kind, noise):
    q, v, rot = _seen(mesh, [0.25, 0.12, 0.16], noise)
    fit = fit_primitive(q)
    assert fit.shape is not None and fit.shape.kind == kind, fit.tried
    assert fit.residual_m <= fit.allowance_m
    assert _exit_error_mm(fit.shape, mesh, v, q, rot) < (1.5 if noise[0] == 0 else 2.5)


def test_a_cylinders_radius_and_axis_come_out_of_one_side():
    mesh = trimesh.creation.cylinder(0.026, 0.15, sections=128)
    q, v, rot = _seen(mesh, [0.3, 0.0, 0.05])
    c = fit_primitive(q).shape
    assert c.kind == "cylinder"
    assert c.radius == pytest.approx(0.026, abs=0.0005)
    assert abs((rot.T @ c.axis)[2]) > 0.999  # the mesh's axis is its z
    assert 2 * c.half_length == pytest.approx(0.15, abs=0.003)


def _bottle():
    """A wine bottle, 70 mm across and 220 mm tall: body, shoulder, neck."""
    profile = np.array([[0.0, 0.0], [0.035, 0.0], [0.035, 0.14], [0.012, 0.19], [0.012, 0.22], [0.0, 0.22]])
    return trimesh.creation.revolve(profile, sections=64)


@pytest.mark.parametrize(
    "mesh, noisy_kinds",
    [
        (trimesh.creation.cone(0.03, 0.09, sections=64), ("revolution",)),
        (_bottle(), ("revolution",)),
        # a capsule's long side is a cylinder's, and with noise the cylinder may stand in for it
        (trimesh.creation.capsule(0.06, 0.02), ("revolution", "cylinder")),
    ],
    ids=["cone", "bottle", "capsule"],
)
@pytest.mark.parametrize("noise", [(0.0, 0.0), (0.0015, 0.0015)])
def test_a_round_object_that_is_no_can_or_ball_fits_a_solid_of_revolution(mesh, noisy_kinds, noise):
    q, v, rot = _seen(mesh, [0.25, 0.15, 0.18], noise)
    fit = fit_primitive(q, revolution=True)
    kinds = noisy_kinds if noise[0] else ("revolution",)
    assert fit.shape is not None and fit.shape.kind in kinds, fit.tried
    assert _exit_error_mm(fit.shape, mesh, v, q, rot) < (0.5 if noise[0] == 0 else 1.5)


def test_a_bottles_profile_comes_out_of_one_side():
    mesh = _bottle()
    q, v, rot = _seen(mesh, [0.3, 0.0, 0.12])
    assert fit_primitive(q).shape is None  # no sphere, cylinder or box is a bottle
    b = fit_primitive(q, revolution=True).shape
    assert b.kind == "revolution"
    b = b.placed(rot, v.camera)  # back in the mesh's frame, whose z is the bottle's axis
    assert abs(b.axis[2]) > 0.995

    def radius(z):
        return np.interp((np.array([0.0, 0.0, z]) - b.centre) @ b.axis, b.heights, b.radii)

    assert radius(0.07) == pytest.approx(0.035, abs=0.001)  # the body
    assert radius(0.21) == pytest.approx(0.012, abs=0.002)  # the neck
    # its length, where the points end along the axis (less the 0.5 % at each end kept off as strays)
    assert b.heights[-1] - b.heights[0] == pytest.approx(0.22, abs=0.008)


def test_a_ball_seen_along_a_profiles_axis_is_no_solid_of_revolution_ending_at_its_rim():
    # round the axis towards the camera a ball's seen half is a perfect profile, but one that runs
    # out at the silhouette, where the ball goes on: that end is not seen, so that fit is refused
    from model.geometry.primitive_fit import fit_revolution

    q, v, rot = _seen(trimesh.creation.icosphere(4, 0.04), [0.25, 0.12, 0.16])
    normals, rough = local_planes(q)
    along = fit_revolution(q, normals, q.mean(0) / np.linalg.norm(q.mean(0)), max(float(np.median(rough)), 1e-4))
    assert along is None
    assert fit_primitive(q, revolution=True).shape.kind == "sphere"


@pytest.mark.parametrize(
    "mesh",
    [
        trimesh.creation.torus(0.05, 0.018),
        trimesh.creation.capsule(0.02, 0.05) + trimesh.creation.box([0.05, 0.05, 0.05]),
    ],
)
@pytest.mark.parametrize("revolution", [False, True])
def test_shapes_that_are_no_primitive_are_not_fitted(mesh, revolution):
    q, v, rot = _seen(mesh, [0.25, 0.15, 0.18])
    fit = fit_primitive(q, revolution)
    assert fit.shape is None, (fit.shape, fit.tried, fit.allowance_m)


def test_a_cone_is_no_cylinder():
    q, v, rot = _seen(trimesh.creation.cone(0.03, 0.09, sections=64), [0.25, 0.15, 0.18])
    assert fit_primitive(q).shape is None


def test_one_flat_face_says_nothing_of_its_depth():
    # a box seen square on: one face, so no box; a plane fits no sphere or bar small enough to be it
    q, v, rot = _seen(trimesh.creation.box([0.08, 0.08, 0.03]), [0.0, 0.0, 0.3])
    assert fit_primitive(q).shape is None


@pytest.mark.parametrize(
    "shape",
    [
        Sphere(np.array([0.0, 0.1, 0.4]), 0.04),
        Cylinder(np.array([0.0, 0.0, 0.4]), np.array([0.0, 0.6, 0.8]), 0.03, 0.06),
        Box(
            np.array([0.01, 0.0, 0.4]),
            np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0],
            np.array([0.05, 0.02, 0.01]),
        ),
        Revolution(  # a closed cone's tip, a bulge, a flat base: convex, so pushed out is away
            np.array([0.0, 0.02, 0.4]),
            np.array([0.0, 0.6, 0.8]),
            np.array([-0.05, -0.02, 0.03, 0.06]),
            np.array([0.02, 0.035, 0.03, 0.0]),
        ),
    ],
    ids=lambda s: s.kind,
)
def test_surface_samples_lie_on_the_shape_with_outward_normals(shape):
    x, n = shape.sample_surface(3000, np.random.default_rng(0))
    np.testing.assert_allclose(shape.distance(x), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(shape.distance(x + 0.001 * n), 0.001, atol=1e-9)  # outward, not in
    if isinstance(shape, Box):  # uniform over the area: faces get their share
        on_big = np.abs(n @ shape.rotation[2]) > 0.5
        assert on_big.mean() == pytest.approx(0.05 * 0.02 / (0.05 * 0.02 + 0.05 * 0.01 + 0.02 * 0.01), abs=0.03)


def test_the_bar_jacobian_is_the_residuals_derivative():
    from model.geometry.primitive_fit import _bar_jacobian, _bar_residuals

    rng = np.random.default_rng(6)
    s = rng.normal(size=(50, 3)) * 0.05
    x = np.r_[0.01, -0.02, 0.03, 0.3, 1.2, -0.4, 0.04]
    step = 1e-7
    numeric = np.stack(
        [(_bar_residuals(x + step * e, s) - _bar_residuals(x - step * e, s)) / (2 * step) for e in np.eye(7)], axis=1
    )
    np.testing.assert_allclose(_bar_jacobian(x, s), numeric, atol=1e-6)


def test_a_round_side_must_be_seen_round_to_its_silhouette():
    from model.geometry.primitive_fit import _arc_seen

    # a can 80 mm across standing 0.4 m in front of the camera, its axis along y
    point, axis, radius = np.array([0.0, 0.0, 0.4]), np.array([0.0, 1.0, 0.0]), 0.04
    rng = np.random.default_rng(0)

    def side(lo_deg, hi_deg):
        a = np.radians(rng.uniform(lo_deg, hi_deg, 2000))  # 0: the point nearest the camera
        return point + np.c_[radius * np.sin(a), rng.uniform(-0.05, 0.05, 2000), -radius * np.cos(a)]

    assert _arc_seen(side(-80, 80), point, axis, radius)  # as a camera sees it, less the grazing rim
    assert not _arc_seen(side(-45, 25), point, axis, radius)  # a gently curved face, off to one side
    assert not _arc_seen(side(-20, 20), point, axis, radius)
