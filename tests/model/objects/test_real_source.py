"""The real-object table: a fixed split by family, ids in the catalogue, a clear error without the meshes."""

import json

import numpy as np
import pytest
import trimesh

from model.errors import InputError
from model.objects import get_spec, load_object, object_ids
from model.objects.real_source import ROOT_ENV, TABLE_PATH, assign_split, real_objects


def test_the_committed_split_is_what_the_rule_gives():
    table = json.loads(TABLE_PATH.read_text())
    entries = table["objects"]
    assert assign_split(entries) == {e["object_id"]: e["split"] for e in entries}
    assert len(entries) == 75 and len(object_ids("test", "real")) == 24 and len(object_ids("train", "real")) == 51


def test_families_never_straddle_the_split():
    sides = {}
    for r in real_objects().values():
        sides.setdefault(r.family, set()).add(r.split)
    assert all(len(s) == 1 for s in sides.values())
    assert real_objects()["real/ocrtoc/round_plate_1"].family == real_objects()["real/ocrtoc/round_plate_4"].family


def test_every_kind_holds_out_some_and_trains_on_some():
    kinds = {}
    for r in real_objects().values():
        kinds.setdefault(r.kind, []).append(r.split)
    for kind, splits in kinds.items():
        assert "test" in splits, kind
    assert sum("train" in s for s in kinds.values()) >= len(kinds) - 1


def test_groups_keep_builtin_listings_unchanged():
    builtin = object_ids("all")
    assert not any(i.startswith("real/") for i in builtin)
    assert object_ids("all", "everything") == builtin + object_ids("all", "real")
    assert get_spec("real/contactdb/mug").source == "real" and get_spec("real/contactdb/mug").scale == 1.0
    with pytest.raises(InputError, match="group must be one of") as e:
        object_ids("test", "shapenet")
    assert e.value.field == "group"


def test_a_missing_folder_names_the_path_and_the_variable(tmp_path, monkeypatch):
    monkeypatch.setenv(ROOT_ENV, str(tmp_path / "nowhere"))
    from model.objects.load import _build

    _build.cache_clear()
    with pytest.raises(InputError, match=ROOT_ENV) as e:
        load_object("real/ocrtoc/soap")
    assert "nowhere" in str(e.value) and e.value.field == "object_id"


def test_a_real_object_loads_from_the_folder_at_real_size(tmp_path, monkeypatch):
    # A stand-in mesh written where the table says the soap is: loading reads that file, at scale 1.
    soap = real_objects()["real/ocrtoc/soap"]
    path = tmp_path / soap.file
    path.parent.mkdir(parents=True)
    trimesh.creation.box((0.0865, 0.0487, 0.0347)).export(path)
    monkeypatch.setenv(ROOT_ENV, str(tmp_path))
    from model.objects.load import _build

    _build.cache_clear()
    mesh = load_object("real/ocrtoc/soap")
    _build.cache_clear()
    assert np.allclose(sorted(mesh.extents), sorted(soap.extents_m), atol=1e-4)
    assert np.allclose((mesh.bounds[0] + mesh.bounds[1]) / 2, 0, atol=1e-9)
