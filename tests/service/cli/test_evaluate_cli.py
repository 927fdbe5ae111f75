"""``graingrasp evaluate`` through its own parser (main.py wires it in separately)."""

import argparse
import json

import numpy as np
import pytest
import torch
import trimesh

from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from service.cli import evaluate
from tests.model.evaluation.conftest import HAND_OFFSET_M


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="graingrasp")
    sub = ap.add_subparsers(dest="command", required=True)
    evaluate.register(sub)
    return ap


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The rest hand 3 cm above a box (.ply) and pushed 1 cm into another (.obj), in m and mm."""
    d = tmp_path_factory.mktemp("meshes")
    asset = load_hand_asset("builtin")
    # Moved off the voxel-centre lattice (see tests/model/evaluation/conftest.py, HAND_OFFSET_M).
    pose = {"hand_pose": torch.zeros(1, 45), "transl": torch.tensor([HAND_OFFSET_M])}
    hv = HandLayer(asset, dtype=torch.float64)(**pose).vertices[0].numpy()
    zmin = hv[:, 2].min()
    out = {}
    for scale, unit in ((1.0, "m"), (1000.0, "mm")):
        trimesh.Trimesh(hv * scale, asset.faces, process=False).export(d / f"hand_{unit}.ply")
        for name, gap in (("away", 0.03), ("pushed", -0.01)):
            box = trimesh.creation.box((0.08, 0.08, 0.04))
            box.apply_translation((0.06, 0.0, zmin - gap - 0.02))
            box.apply_scale(scale)
            box.export(d / f"box_{name}_{unit}.obj")
    out["dir"] = d
    return out


def _run(capsys, *argv):
    args = _parser().parse_args(["evaluate", *argv])
    assert args.func(args) == 0
    return capsys.readouterr().out


def test_json_report(files, tmp_path, capsys):
    d = files["dir"]
    out = _run(
        capsys,
        "--object",
        str(d / "box_away_m.obj"),
        "--hand",
        str(d / "hand_m.ply"),
        "--json",
        "--cache-dir",
        str(tmp_path),
    )
    r = json.loads(out)
    assert r["success"] is False and r["volume_cm3"] == 0 and r["depth_cm"] == 0
    assert r["displacement_cm"] == pytest.approx(10.684157, abs=1e-5)
    assert r["protocol"]["vhacd"]["resolution"] == 1000 and r["protocol"]["success_volume_cm3"] == 5.0
    assert r["details"]["vhacd_cache_hit"] is False and "success" not in r["details"]
    assert r["epsilon"] == 0 and r["force_closure"] is False and "hold_test" not in r
    assert len(list(tmp_path.glob("*.obj"))) == 1


def test_units_and_text_output_with_spread(files, tmp_path, capsys):
    d = files["dir"]
    common = ["--json", "--cache-dir", str(tmp_path)]
    m = json.loads(_run(capsys, "--object", str(d / "box_pushed_m.obj"), "--hand", str(d / "hand_m.ply"), *common))
    mm = json.loads(
        _run(
            capsys,
            "--object",
            str(d / "box_pushed_mm.obj"),
            "--hand",
            str(d / "hand_mm.ply"),
            "--units",
            "mm",
            *common,
        )
    )
    assert m["volume_cm3"] > 5 and m["success"] is False
    for k in ("volume_cm3", "depth_cm"):
        assert mm[k] == pytest.approx(m[k], abs=1e-6)
    text = _run(
        capsys,
        "--object",
        str(d / "box_pushed_m.obj"),
        "--hand",
        str(d / "hand_m.ply"),
        "--spread",
        "2",
        "--cache-dir",
        str(tmp_path),
    )
    lines = dict(line.strip().split(": ", 1) for line in text.strip().splitlines())
    assert set(lines) == {"volume_cm3", "depth_cm", "displacement_cm", "spread", "success", "epsilon"}
    assert float(lines["volume_cm3"]) == pytest.approx(m["volume_cm3"], abs=1e-3)
    assert lines["success"] == "False" and "over 2 runs" in lines["spread"]


def test_missing_and_unreadable_files(files, tmp_path):
    d = files["dir"]
    args = _parser().parse_args(["evaluate", "--object", str(tmp_path / "nope.obj"), "--hand", str(d / "hand_m.ply")])
    with pytest.raises(InputError, match="not found") as exc:
        args.func(args)
    assert exc.value.field == "object"
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat garbage\n")
    args = _parser().parse_args(["evaluate", "--object", str(d / "box_away_m.obj"), "--hand", str(bad)])
    with pytest.raises(InputError) as exc:
        args.func(args)
    assert exc.value.field == "hand"


def test_loaded_mesh_keeps_the_vertices(files):
    v, f = evaluate.load_mesh(str(files["dir"] / "hand_mm.ply"), "mm", "hand")
    asset = load_hand_asset("builtin")
    assert f.shape == asset.faces.shape and v.shape == (asset.num_vertices, 3)
    assert np.ptp(v, axis=0).max() < 0.25  # metres after --units mm


def test_hold_test_flag(files, tmp_path, capsys):
    """The hand pushed 1 cm into a box under it: gravity +z presses the box into the palm (holds),
    -z pulls it off (falls); the report gives all six and the strict verdict."""
    d = files["dir"]
    argv = ["--object", str(d / "box_pushed_m.obj"), "--hand", str(d / "hand_m.ply"), "--cache-dir", str(tmp_path)]
    r = json.loads(_run(capsys, *argv, "--json", "--hold-test"))
    h = r["hold_test"]
    assert list(h["displacements_cm"]) == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert h["displacements_cm"]["+y"] == r["displacement_cm"]
    assert h["displacements_cm"]["+z"] < 2 and h["displacements_cm"]["-z"] > 2
    assert h["hold_directions"] == sum(v < 2 for v in h["displacements_cm"].values()) < 6
    assert h["strict_success"] is False and r["protocol"]["hold_test"] is True
    text = _run(capsys, *argv, "--hold-test")
    assert "hold test: " in text and "/6 hold" in text and "strict success False" in text


@pytest.fixture(scope="module")
def wrap_files(tmp_path_factory):
    """The natural cylinder wrap of the naturalness tests: its MANO parameters (JSON), the cylinder
    (.obj) and the same hand posed as a mesh (.ply)."""
    from tests.model.evaluation.test_naturalness import ex_wrap

    d = tmp_path_factory.mktemp("wrap")
    asset = load_hand_asset("builtin")
    ex = ex_wrap(asset)
    mano = {"global_orient": [0.0] * 3, "hand_pose": ex.pose.tolist(), "betas": [0.0] * 10, "transl": [0.0] * 3}
    (d / "mano.json").write_text(json.dumps(mano))
    ex.mesh.export(d / "cylinder.obj")
    hv = HandLayer(asset, dtype=torch.float64)(hand_pose=torch.as_tensor(ex.pose)[None]).vertices[0].numpy()
    trimesh.Trimesh(hv, asset.faces, process=False).export(d / "hand.ply")
    return d, mano


def test_mano_input_reports_naturalness_beside_the_protocol(wrap_files, tmp_path, capsys):
    d, _ = wrap_files
    common = ["--object", str(d / "cylinder.obj"), "--cache-dir", str(tmp_path)]
    r = json.loads(_run(capsys, *common, "--mano", str(d / "mano.json"), "--hand-model", "builtin", "--json"))
    n = r["naturalness"]
    assert n["natural"] is True and n["thumb_opposed"] is True and n["touching_fingers"] == 5
    assert n["reasons"] == [] and n["config"]["self_penetration_max_mm"] == 3.0
    # The same hand given as a mesh (PLY keeps float32, 1e-8 m off): the same volume and depth, and
    # no naturalness (no joint angles). The displacement is chaotic in such changes, so not compared.
    m = json.loads(_run(capsys, *common, "--hand", str(d / "hand.ply"), "--json"))
    assert "naturalness" not in m and "displacement_cm" in r
    for k in ("volume_cm3", "depth_cm"):
        assert r[k] == pytest.approx(m[k], abs=1e-4)
    text = _run(capsys, *common, "--mano", str(d / "mano.json"))
    lines = dict(line.strip().split(": ", 1) for line in text.strip().splitlines())
    assert lines["natural"] == "True" and "thumb touching" in lines["fingers"]
    assert lines["self_contact"].startswith("0.0 mm")


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda m: m.pop("hand_pose"), "hand_pose"),
        (lambda m: m.update(betas=[0.0] * 9), "betas"),
        (lambda m: m.update(transl=[0.0, "a", 0.0]), "transl"),
        (lambda m: m.update(global_orient=[0.0, float("nan"), 0.0]), "global_orient"),
    ],
)
def test_bad_mano_file_names_the_field(wrap_files, tmp_path, change, field):
    d, mano = wrap_files
    bad = dict(mano)
    change(bad)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    args = _parser().parse_args(["evaluate", "--object", str(d / "cylinder.obj"), "--mano", str(f)])
    with pytest.raises(InputError) as exc:
        args.func(args)
    assert exc.value.field == field and field in str(exc.value)


def test_unreadable_mano_file_and_exclusive_hand_inputs(wrap_files, tmp_path):
    d, _ = wrap_files
    for content in (None, "not json", "[1, 2]"):
        f = tmp_path / "m.json"
        if content is not None:
            f.write_text(content)
        args = _parser().parse_args(["evaluate", "--object", str(d / "cylinder.obj"), "--mano", str(f)])
        with pytest.raises(InputError) as exc:
            args.func(args)
        assert exc.value.field == "mano"
    for argv in ([], ["--hand", str(d / "hand.ply"), "--mano", str(d / "mano.json")]):
        with pytest.raises(SystemExit):
            _parser().parse_args(["evaluate", "--object", str(d / "cylinder.obj"), *argv])
