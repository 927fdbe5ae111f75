"""What surrounds the object: the support plane and the camera's occupied slab, as inputs, as
E_scene, and in a DCoG run."""

import numpy as np
import pytest
import torch
import trimesh

from model.contact.proposer import propose_contacts
from model.dcog.config import DCoGConfig
from model.dcog.generate import generate_grasp
from model.dcog.inputs import validate_cloud
from model.dcog.occlusion import SURFACE_TOLERANCE_M, OcclusionGrid, occluded_depth, ray_completion
from model.dcog.scene import PLANE_TOLERANCE_M, Scene, SupportPlane
from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions
from model.objects.views import camera_view, exit_distances

D = torch.float64


@pytest.fixture(scope="module")
def hand():
    asset = load_hand_asset("builtin")
    return HandLayer(asset, dtype=D), hand_regions(asset)


def test_bad_scenes_name_their_field():
    for normal, field in (([0, 0, 0], "support_plane.normal"), ([0, np.nan, 1], "support_plane.normal")):
        with pytest.raises(InputError) as e:
            SupportPlane.of(normal, [0, 0, 0])
        assert e.value.field == field
    with pytest.raises(InputError) as e:
        SupportPlane.of([0, 0, 1], [0, 0])
    assert e.value.field == "support_plane.point"
    with pytest.raises(InputError) as e:
        Scene.of(camera=[1.0, "a", 2.0])
    assert e.value.field == "camera"
    box = np.asarray(trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.06, 0.06)), 800, seed=0)[0])
    pts, frame = validate_cloud(box + [0, 0, 0.03], "m")
    # A plane above the object, its normal pointing up: the object is on the wrong side.
    with pytest.raises(InputError, match="below the support plane") as e:
        Scene.of(SupportPlane.of([0, 0, 1], [0, 0, 0.05])).terms(pts, frame)
    assert e.value.field == "support_plane.normal"
    # A camera inside the box sees some points behind it.
    with pytest.raises(InputError) as e:
        Scene.of(camera=[0.0, 0.0, 0.03]).terms(pts, frame)
    assert e.value.field == "camera"


def test_the_plane_term_and_clearance_in_caller_units():
    pts, frame = validate_cloud(np.random.default_rng(0).random((200, 3)) * 60 + [0, 0, 1.0], "mm")
    terms = Scene.of(SupportPlane.of([0, 0, 2.0], [5.0, 5.0, 0.0])).terms(pts, frame, D)
    z0 = -frame.centroid_m[2]  # the plane z = 0 in DCoG's frame
    v = torch.tensor([[[0.0, 0.0, z0 + 0.01], [0.0, 0.0, z0 - 0.002]], [[0.0, 0.0, z0 + 0.02], [1.0, 0, z0]]], dtype=D)
    np.testing.assert_allclose(terms.clearance(v).numpy(), [[0.01, -0.002], [0.02, 0.0]], atol=1e-12)
    e = terms.energy(v).numpy()
    assert e[1] == 0 and e[0] == pytest.approx(1e4 * 0.002**2)


def test_the_occupied_slab_behind_the_visible_side():
    box = trimesh.creation.box((0.06, 0.06, 0.06))
    view = camera_view(box, 3000, seed=0, camera=np.array([0.0, 0.0, 0.5]))  # sees the top face, z = 0.03
    grid = OcclusionGrid.build(view.points, view.camera, D)
    slab = (grid.back - grid.depth)[torch.isfinite(grid.depth)]
    assert slab.median().item() == pytest.approx(0.06, abs=0.003)  # down to the guessed bottom face
    probe = torch.tensor(
        [
            [0.0, 0.0, 0.035],  # in front of the visible face: free
            [0.0, 0.0, 0.03 - SURFACE_TOLERANCE_M / 2],  # touching it
            [0.0, 0.0, 0.0],  # 3 cm behind it: inside the unseen object
            [0.01, -0.01, 0.02],  # 1 cm behind it
            [0.0, 0.0, -0.05],  # beyond the slab, behind the object
            [0.05, 0.0, 0.0],  # beside the object, outside its silhouette
        ],
        dtype=D,
    )[None].requires_grad_(True)
    deep = occluded_depth(probe, grid)
    np.testing.assert_allclose(deep[0, [0, 1, 4, 5]].detach().numpy(), 0.0)
    assert deep[0, 2].item() == pytest.approx(0.03 - SURFACE_TOLERANCE_M, abs=2e-3)
    assert deep[0, 3].item() == pytest.approx(0.01 - SURFACE_TOLERANCE_M, abs=2e-3)
    (deep**2).sum().backward()
    # The gradient of the squared depth points into the slab, so descent moves the point out of it
    # towards the camera (+z) for the shallow one.
    assert probe.grad[0, 3, 2] < 0 and probe.grad[0, 0].abs().sum() == 0


def test_a_grasp_on_a_table_stays_above_it(hand):
    layer, regions = hand
    box = trimesh.creation.box((0.06, 0.05, 0.09))
    box.apply_translation([0.0, 0.0, 0.045])  # standing on z = 0
    dense = np.asarray(trimesh.sample.sample_surface(box, 3000, seed=2)[0])
    pts = dense[dense[:, 2] > 0.002][:1200]
    labels = propose_contacts(pts - pts.mean(0), seed=0)
    cfg = DCoGConfig(iterations=40, directions=4, seed=1)
    plane = SupportPlane.of([0, 0, 1], [0, 0, 0])
    res = generate_grasp(layer, regions, pts, labels, config=cfg, scene=Scene.of(plane))
    for c in res.candidates:
        assert c.plane_clearance >= -PLANE_TOLERANCE_M - 1e-9
        assert c.vertices[:, 2].min() == pytest.approx(c.plane_clearance, abs=1e-9)
        assert c.energies["scene"] >= 0
    bare = generate_grasp(layer, regions, pts, labels, config=cfg)
    assert all(c.plane_clearance is None and c.energies["scene"] == 0 for c in bare.candidates)


def test_the_unseen_back_of_symmetric_objects_is_guessed_along_each_ray():
    tilt = trimesh.transformations.rotation_matrix(0.7, [1, 0.3, 0])
    for mesh, camera, tolerance in (
        (trimesh.creation.icosphere(3, 0.045), [0.1, 0.12, -0.16], 0.003),  # near: the rim well in front
        (trimesh.creation.box((0.09, 0.05, 0.03)), [0.3, 0.25, 0.2], 0.01),
        (trimesh.creation.cylinder(0.025, 0.12), [0.4, 0.05, 0.1], 0.01),
        (trimesh.creation.cylinder(0.03, 0.16).apply_transform(tilt), [-0.1, 0.3, 0.2], 0.01),
    ):
        camera = np.array(camera)
        view = camera_view(mesh, 2000, seed=1, camera=camera)
        back = ray_completion(view.points, camera)
        ray = view.points - camera
        np.testing.assert_allclose(np.cross(back - camera, ray), 0, atol=1e-9)  # on the point's own ray
        assert (np.linalg.norm(back - camera, axis=1) > np.linalg.norm(ray, axis=1)).all()
        err = np.linalg.norm(back[::10] - camera, axis=1) - exit_distances(mesh, camera, view.points[::10])
        assert np.nanmedian(np.abs(err)) < tolerance
        assert abs(np.nanmedian(err)) < 0.006  # neither too shallow nor too deep on the whole
        # in mm the same points get the same back
        np.testing.assert_allclose(ray_completion(view.points * 1000, camera * 1000, 0.001), back * 1000, atol=1e-6)


def test_repeated_returns_along_one_ray_still_give_a_back():
    # A noisy sensor that sees little of an object returns some rays several times at several
    # depths: those points lie 0 apart in the image, which must not be read as its point spacing.
    mesh = trimesh.creation.cylinder(0.03, 0.1)
    camera = np.array([0.3, 0.1, 0.05])
    view = camera_view(mesh, 1000, seed=3, camera=camera)
    ray = view.points - camera
    unit = ray / np.linalg.norm(ray, axis=1, keepdims=True)
    repeated = np.concatenate([view.points + k * 0.001 * unit for k in range(4)])
    back = ray_completion(repeated, camera)
    assert np.isfinite(back).all()
    assert (np.linalg.norm(back - camera, axis=1) > np.linalg.norm(repeated - camera, axis=1)).all()
    # the back of the cloud without the repeats, but for its rim: now the deepest repeats, 3 mm
    # further, which puts each chord's middle 3 mm and its far end 6 mm further
    shift = np.linalg.norm(back[:1000] - ray_completion(view.points, camera), axis=1)
    assert np.median(shift) == pytest.approx(0.006, abs=0.0005)


def test_the_guessed_back_of_an_unsymmetric_object_stays_near_it():
    ell = trimesh.util.concatenate(
        [
            trimesh.creation.box((0.12, 0.03, 0.03)),
            trimesh.creation.box((0.03, 0.03, 0.09), [[1, 0, 0, 0.045], [0, 1, 0, 0], [0, 0, 1, 0.045], [0, 0, 0, 1]]),
        ]
    )
    for camera in ([0.3, 0.2, 0.1], [-0.1, 0.35, -0.2], [0.05, -0.1, 0.4]):
        camera = np.array(camera)
        view = camera_view(ell, 2000, seed=2, camera=camera)
        back = ray_completion(view.points, camera)
        centre = ell.bounds.mean(0)
        radius = np.linalg.norm(ell.extents) / 2
        # a guess, but a bounded one: a reflection through a badly placed centre lands 25-31 cm out
        assert np.linalg.norm(back - centre, axis=1).max() < radius + 0.04


def test_a_mirrored_scene_is_the_scene_through_x_0():
    s = Scene.of(SupportPlane.of([0.3, 0, 1], [0.1, 0.2, -0.05]), camera=[0.4, -0.3, 0.2])
    s = s.completed(np.array([[0.05, 0.0, 0.0], [0.04, 0.01, 0.0], [0.05, 0.02, 0.01], [0.06, 0.0, 0.02]] * 20))[1]
    m = s.mirrored()
    np.testing.assert_allclose(m.camera, [-0.4, -0.3, 0.2])
    np.testing.assert_allclose(m.support_plane.normal, s.support_plane.normal * [-1, 1, 1])
    np.testing.assert_allclose(m.support_plane.point, [-0.1, 0.2, -0.05])
    np.testing.assert_allclose(m.seen, s.seen * [-1, 1, 1])
    assert m.mirrored().camera.tolist() == s.camera.tolist()
