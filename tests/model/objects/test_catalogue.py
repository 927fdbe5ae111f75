"""Catalogue contents, sizes read cheaply for every object, the exclusions and the unknown-id error."""

import numpy as np
import pytest

from model.errors import InputError
from model.objects import GRASPABLE, get_spec, load_object, object_ids
from model.objects.audit import audit_random_blob
from model.objects.catalogue import catalogue
from model.objects.primitives import primitive_family
from model.objects.pybullet_source import EXCLUDED_RANDOM, NAMED, scan_random_urdfs, urdf_mesh


def test_counts_and_id_format():
    sources = [s.source for s in catalogue().values()]
    assert sources.count("pybullet_random") == 1000 - len(EXCLUDED_RANDOM) == 975
    assert sources.count("pybullet_named") == len(NAMED) == 9
    assert sources.count("primitive") == 90
    kinds = [p.kind for p in primitive_family()]
    assert {k: kinds.count(k) for k in set(kinds)} == {
        "box": 24,
        "cylinder": 18,
        "sphere": 12,
        "capsule": 12,
        "cone": 12,
        "torus": 12,
    }
    assert "prim/box_060x036x024mm" in catalogue() and "pb/random_000" in catalogue() and "pb/mug" in catalogue()
    assert "pb/random_168" not in catalogue()


def test_every_primitive_is_graspable():
    for p in primitive_family():
        assert GRASPABLE.contains(p.extents), p.object_id


def test_exclusions_are_what_the_scans_find(pybullet_root):
    # The file scan reads every random URDF and OBJ (about 3 s), so every random blob in the split
    # is checked to be of graspable size at its URDF scale.
    by_files = scan_random_urdfs(pybullet_root)
    bodies = {n for n, why in EXCLUDED_RANDOM.items() if "separate bodies" in why}
    assert set(by_files) == set(EXCLUDED_RANDOM) - bodies
    # The body audit needs the built surfaces (minutes for all): re-check some both ways.
    for n in ("232", "897"):
        assert "separate bodies" in audit_random_blob(n, pybullet_root)
    for n in ("072", "444", "000"):  # 072 and 444 carry free specks, which loading drops
        assert audit_random_blob(n, pybullet_root) is None


def test_random_urdfs_are_scaled_by_their_urdf(pybullet_root):
    for number in ("000", "500", "999"):
        name, scale = urdf_mesh(pybullet_root / "random_urdfs" / number / f"{number}.urdf")
        assert name == f"{number}.obj"
        np.testing.assert_array_equal(scale, [0.015] * 3)


def test_urdf_parse(tmp_path):
    good = tmp_path / "a.urdf"
    good.write_text(
        '<robot name="r"><link name="l"><visual><geometry><mesh filename="m.obj" scale="0.1 0.2 0.3"/>'
        "</geometry></visual></link></robot>"
    )
    name, scale = urdf_mesh(good)
    assert name == "m.obj" and scale.tolist() == [0.1, 0.2, 0.3]
    plain = tmp_path / "b.urdf"
    plain.write_text(
        '<robot name="r"><link name="l"><visual><geometry><mesh filename="m.obj"/></geometry></visual></link></robot>'
    )
    assert urdf_mesh(plain)[1].tolist() == [1, 1, 1]
    bad = tmp_path / "c.urdf"
    bad.write_text(
        '<robot name="r"><link name="l"><visual><geometry><box size="1 1 1"/></geometry></visual></link></robot>'
    )
    with pytest.raises(InputError, match="no <visual><geometry><mesh>"):
        urdf_mesh(bad)


@pytest.mark.parametrize("bad", ["pb/random_168", "prim/box_1x1x1mm", "mug", "", 7])
def test_unknown_id_names_it_and_how_to_list(bad):
    for call in (get_spec, load_object):
        with pytest.raises(InputError) as e:
            call(bad)
        assert repr(bad) in str(e.value) and "object_ids(" in str(e.value)
        assert e.value.field == "object_id"


def test_near_miss_is_suggested():
    with pytest.raises(InputError, match="did you mean pb/mug"):
        get_spec("pb/mugg")


def test_object_ids_keep_catalogue_order():
    every = object_ids("all")
    assert every == list(catalogue())
    assert object_ids("test") == [i for i in every if i in set(object_ids("test"))]
