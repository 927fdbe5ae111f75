import numpy as np
import pytest
import trimesh

from model.dcog.occlusion import camera_frame
from model.geometry.primitive_fit import Box, Cylinder, Sphere, fit_primitive, local_planes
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


def test_a_bottle_is_no_sphere_cylinder_or_box():
    q, v, rot = _seen(_bottle(), [0.3, 0.0, 0.12])
    assert fit_primitive(q).shape is None


@pytest.mark.parametrize(
    "mesh",
    [
        trimesh.creation.torus(0.05, 0.018),
        trimesh.creation.capsule(0.02, 0.05) + trimesh.creation.box([0.05, 0.05, 0.05]),
    ],
)
def test_shapes_that_are_no_primitive_are_not_fitted(mesh):
    q, v, rot = _seen(mesh, [0.25, 0.15, 0.18])
    fit = fit_primitive(q)
    assert fit.shape is None, (fit.shape, fit.tried, fit.allowance_m)


def test_a_cone_is_no_cylinder():
    q, v, rot = _seen(trimesh.creation.cone(0.03, 0.09, sections=64), [0.25, 0.15, 0.18])
    assert fit_primitive(q).shape is None


def test_one_flat_face_says_nothing_of_its_depth():
    # a box seen square on: one face, so no box; a plane fits no sphere or bar small enough to be it
    q, v, rot = _seen(trimesh.creation.box([0.08, 0.08, 0.03]), [0.0, 0.0, 0.3])
    assert fit_primitive(q).shape is None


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
