"""Loaded meshes: metres, graspable, clean, centred; closed ones classify points by winding number."""

import numpy as np
import pytest

from model.geometry.winding import winding_numbers
from model.objects import GRASPABLE, get_spec, load_object, object_ids, sample_surface

TEST = object_ids("test")
# Every test object that is not a random blob, and every tenth test blob (a blob takes 0.1-3 s to
# build; the whole split's sizes are checked cheaply in test_catalogue).
HEAVY_SUBSET = [i for i in TEST if not i.startswith("pb/random_")] + [i for i in TEST if i.startswith("pb/random_")][
    ::10
]


def _check_clean(mesh):
    assert mesh.vertices.dtype == np.float64
    assert len(np.unique(mesh.vertices, axis=0)) == len(mesh.vertices)  # duplicates merged
    assert mesh.nondegenerate_faces().all()
    assert len(np.unique(np.sort(mesh.faces, axis=1), axis=0)) == len(mesh.faces)
    np.testing.assert_allclose(mesh.bounds.mean(0), 0, atol=1e-12)  # bounding-box centre at the origin


def _check_winding(mesh, seed=0, offset=1e-4):
    """Points 0.1 mm outside the surface have winding ~0, inside ~1 (closed surfaces)."""
    pts, nrm = sample_surface(mesh, 100, seed=seed)
    # Small chunks: the blobs have up to 50k faces, and a chunk holds (chunk, F, 3, 3) floats.
    outside = winding_numbers(pts + offset * nrm, mesh.vertices, mesh.faces, chunk=8)
    inside = winding_numbers(pts - offset * nrm, mesh.vertices, mesh.faces, chunk=8)
    # A sample within a fraction of a millimetre of a sharp edge can step out through the next face.
    assert (outside < 0.5).mean() > 0.97 and (inside > 0.5).mean() > 0.97


@pytest.mark.parametrize("oid", HEAVY_SUBSET)
def test_test_split_object_loads_clean_and_graspable(oid, pybullet_root):
    spec = get_spec(oid)
    mesh = load_object(oid)
    assert len(mesh.faces) > 100
    # Metres: a graspable bounding box (the convex unions grow by 10 um).
    assert GRASPABLE.contains(mesh.extents, tol=1e-4), mesh.extents
    _check_clean(mesh)
    if spec.watertight:
        assert mesh.is_watertight and mesh.volume > 0
    if spec.closed:
        _check_winding(mesh)


@pytest.mark.parametrize(
    "oid, largest_mm",
    [
        ("pb/bunny", 120),
        ("pb/duck", 83),
        ("pb/teddy", 93),
        ("pb/mug", 122),
        ("pb/lego", 64),
        ("pb/soccerball", 120),
        ("pb/toy_cylinder", 116),
        ("pb/toy_prism", 118),
        ("pb/traffic_cone", 170),
    ],
)
def test_named_objects(oid, largest_mm, pybullet_root):
    spec = get_spec(oid)
    mesh = load_object(oid)
    assert mesh.extents.max() * 1000 == pytest.approx(largest_mm, abs=1)
    assert GRASPABLE.contains(mesh.extents, tol=1e-4)
    _check_clean(mesh)
    if spec.watertight:
        assert mesh.is_watertight and mesh.volume > 0
    if spec.closed:
        _check_winding(mesh)


def test_the_mug_keeps_its_handle(pybullet_root):
    mesh = load_object("pb/mug")
    parts = mesh.split(only_watertight=False)
    assert len(parts) == 2
    assert sorted(p.is_watertight for p in parts) == [False, True]  # the body is closed, the handle a tube


def test_every_primitive_is_watertight_and_exact():
    for oid in object_ids("all"):
        spec = get_spec(oid)
        if spec.primitive is None:
            continue
        mesh = load_object(oid)
        assert mesh.is_watertight and mesh.volume > 0, oid
        np.testing.assert_allclose(np.sort(mesh.extents), np.sort(spec.primitive.extents), atol=1e-9, err_msg=oid)


def test_loads_are_fresh_copies():
    a = load_object("prim/sphere_d050mm")
    a.apply_translation([1, 0, 0])
    np.testing.assert_allclose(load_object("prim/sphere_d050mm").bounds.mean(0), 0, atol=1e-12)
