"""The contact sheet draws (a small one here; docs/objects_test_split.png is the real one)."""

from pathlib import Path

from model.objects.render import render_contact_sheet, sheet_ids

REPO = Path(__file__).resolve().parents[3]


def test_contact_sheet(tmp_path):
    out = render_contact_sheet(["prim/box_040x040x040mm", "prim/torus_d090_t030mm"], tmp_path / "s.png", columns=2)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sheet_shows_test_objects_of_every_source():
    from model.objects import get_spec, object_ids

    ids = sheet_ids(24)
    assert len(ids) == 24 and set(ids) <= set(object_ids("test"))
    assert {get_spec(i).source for i in ids} == {"pybullet_random", "pybullet_named", "primitive"}
    assert (REPO / "docs" / "objects_test_split.png").exists()
