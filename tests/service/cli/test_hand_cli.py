"""``graingrasp hand info`` / ``hand render`` as a user runs them, on the built-in hand and a MANO-format file."""

import json

import numpy as np
from PIL import Image

from model.hand.asset import load_hand_asset
from model.hand.topology import FINGERS
from tests.conftest import run_cli
from tests.model.hand.mano_fixtures import synthetic_mano_arrays, write_chumpy_pickle


def test_info_json_builtin():
    r = run_cli("hand", "info", "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    asset = load_hand_asset("builtin")
    assert info["name"] == "builtin" and info["hash"] == asset.hash
    assert info["vertices"] == asset.num_vertices and info["faces"] == len(asset.faces)
    assert info["watertight"] is True
    assert 17 <= info["length_cm"] <= 19 and 7.5 <= info["breadth_cm"] <= 8.5 and info["volume_cm3"] > 250
    assert set(info["regions"]) == set(FINGERS)
    assert all(c["tip"] > 0 and c["finger"] > c["tip"] for c in info["regions"].values())


def test_info_from_env_var_and_flag(tmp_path):
    p = write_chumpy_pickle(tmp_path / "MANO_RIGHT.pkl", synthetic_mano_arrays(3))
    expected = load_hand_asset(p).hash
    r = run_cli("hand", "info", "--json", env={"GRAINGRASP_MANO_MODEL": str(p)})
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["name"] == "mano" and info["hash"] == expected and info["vertices"] == 778
    # Random arrays are not watertight; the flag overrides the environment.
    assert info["watertight"] is False
    r2 = run_cli("hand", "info", "--json", "--model", "builtin", env={"GRAINGRASP_MANO_MODEL": str(p)})
    assert json.loads(r2.stdout)["name"] == "builtin"


def test_info_bad_model_is_one_line_error(tmp_path):
    r = run_cli("hand", "info", "--model", str(tmp_path / "MANO_RIGHT.pkl"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "not found" in lines[0] and "MANO_RIGHT.pkl" in lines[0]
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(b"cos\nsystem\n(S'touch " + str(tmp_path / "pwned").encode() + b"'\ntR.")
    r = run_cli("hand", "info", "--model", str(evil))
    assert r.returncode == 2 and "refusing to load global os.system" in r.stderr
    assert not (tmp_path / "pwned").exists()


def test_render_writes_pictures(tmp_path):
    r = run_cli("hand", "render", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    pngs = sorted(tmp_path.glob("*.png"))
    assert [p.name for p in pngs] == ["hand_builtin_fist.png", "hand_builtin_pregrasp.png", "hand_builtin_rest.png"]
    for p in pngs:
        img = np.asarray(Image.open(p).convert("RGB")).astype(int)
        assert img.shape[1] > 1000
        # Not blank: skin and the finger colours are drawn (red thumb tip, green index tip).
        assert (np.abs(img - 255).sum(-1) > 60).mean() > 0.02
        red = (img[..., 0] > 150) & (img[..., 1] < 90) & (img[..., 2] < 90)
        green = (img[..., 1] > 120) & (img[..., 0] < 100) & (img[..., 2] < 100)
        assert red.sum() > 20 and green.sum() > (200 if "rest" in p.name else 5)
