import dataclasses

import numpy as np
import pytest
import torch
import trimesh

from model.completion.shape_prior import ShapePriorCompletion
from model.dcog.inputs import validate_cloud
from model.dcog.occlusion import SURFACE_TOLERANCE_M, occluded_depth
from model.dcog.scene import Scene
from model.dcog.solid import SolidTerm
from model.geometry.primitive_fit import Box, Cylinder, Sphere
from model.objects.views import camera_view

SHAPES = [
    Sphere(np.array([0.01, -0.02, 0.03]), 0.04),
    Cylinder(np.array([0.0, 0.01, 0.0]), np.array([0.6, 0.0, 0.8]), 0.03, 0.05),
    Box(
        np.array([0.02, 0.0, -0.01]),
        np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0],
        np.array([0.05, 0.03, 0.01]),
    ),
]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_the_solids_signed_distance_is_the_shapes_distance_negative_inside(shape):
    p = np.random.default_rng(0).uniform(-0.08, 0.08, size=(4000, 3))
    sd = SolidTerm.of(shape, torch.float64).signed_distance(torch.as_tensor(p)[None])[0].numpy()
    np.testing.assert_allclose(np.abs(sd), shape.distance(p), atol=1e-12)
    inside = sd < 0
    assert 0.02 < inside.mean() < 0.5
    # inside means between the caps, within the radius, within the half extents
    if isinstance(shape, Box):
        np.testing.assert_array_equal(inside, (np.abs((p - shape.centre) @ shape.rotation.T) < shape.half).all(1))
    # the depth past the surface tolerance is what E_scene squares
    depth = SolidTerm.of(shape, torch.float64).depth(torch.as_tensor(p)[None])[0].numpy()
    np.testing.assert_allclose(depth, np.maximum(-sd - SURFACE_TOLERANCE_M, 0), atol=1e-12)


def test_a_placed_shape_is_the_same_solid_in_the_new_frame():
    rot = np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[0]
    shift = np.array([0.3, -0.1, 0.2])
    p = np.random.default_rng(3).uniform(-0.08, 0.08, size=(500, 3))
    for shape in SHAPES + [SHAPES[2].placed(np.diag([-1.0, 1.0, 1.0]), np.zeros(3))]:
        np.testing.assert_allclose(shape.placed(rot, shift).distance(p @ rot + shift), shape.distance(p), atol=1e-12)


def test_a_cans_view_keeps_the_hand_out_of_the_can_beyond_the_seen_outline():
    can = trimesh.creation.cylinder(0.03, 0.1, sections=96)
    view = camera_view(can, 1500, seed=2, camera=np.array([0.3, 0.1, 0.05]))
    cloud, scene = Scene.of(camera=view.camera).completed(view.points, guess=ShapePriorCompletion())
    assert scene.solid is not None and scene.solid.kind == "cylinder"
    assert np.median(scene.solid.distance(view.points)) < 1e-4  # the can, in the caller's frame
    # in millimetres the solid is the same, in metres
    _, mm = Scene.of(camera=view.camera * 1000).completed(view.points * 1000, 0.001, ShapePriorCompletion())
    np.testing.assert_allclose(mm.solid.centre, scene.solid.centre, atol=1e-6)
    assert mm.solid.radius == pytest.approx(scene.solid.radius, abs=1e-6)
    # the mirrored scene holds the mirrored can
    np.testing.assert_allclose(scene.mirrored().solid.centre, scene.solid.centre * [-1, 1, 1])

    internal, frame = validate_cloud(cloud)
    terms = scene.terms(internal, frame, torch.float64)
    inside = can.sample(4000, return_index=False) * 0.8  # points well inside the can
    ring = np.random.default_rng(4).uniform(-1, 1, size=(20000, 3)) * [0.03, 0.03, 0.05]
    ring = ring[np.linalg.norm(ring[:, :2], axis=1) < 0.026]  # 4 mm inside its side, any height
    v = torch.as_tensor(np.concatenate([inside, ring]) - frame.centroid_m)[None]
    slab, solid = occluded_depth(v, terms.occlusion)[0], terms.solid.depth(v)[0]
    missed = (slab == 0) & (solid > 0)
    assert missed.sum() > 100  # inside the can, but not behind anything the camera saw
    assert terms.energy(v[:, missed]).item() > 0
    assert dataclasses.replace(terms, solid=None).energy(v[:, missed]).item() == 0.0
