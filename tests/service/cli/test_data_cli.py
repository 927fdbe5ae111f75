"""``graingrasp data obman`` as a user with ObMan runs it, on the fake ObMan the loader test writes."""

import json

import numpy as np

from tests.conftest import run_cli
from tests.model.data.test_obman import write_fake_obman
from tests.model.hand.mano_fixtures import synthetic_mano_arrays, write_plain_pickle


def test_data_obman_writes_examples_and_refuses_a_non_mano_hand(tmp_path):
    fake = write_fake_obman(tmp_path / "src")
    mano = write_plain_pickle(tmp_path / "MANO_RIGHT.pkl", synthetic_mano_arrays())
    out = tmp_path / "out"
    obman = ["data", "obman", "--obman", str(fake.obman), "--shapenet", str(fake.shapenet), "--out", str(out)]
    r = run_cli(*obman, "--model", str(mano), "--points", "500")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout[r.stdout.index("{") :])
    assert report["total"] == 3 and report["written"] == 3
    files = sorted((out / "grasps").glob("*.npz"))
    assert len(files) == 3
    z = np.load(files[0])
    assert z["points"].shape == (500, 3) and z["labels"].shape == (500,) and str(z["object_id"]).startswith("obman/")
    bad = run_cli(*obman, "--model", "builtin")
    assert bad.returncode != 0 and "778 vertices" in bad.stderr and "Traceback" not in bad.stderr


def test_data_make_only_runs_the_objects_of_that_prefix(tmp_path):
    out = tmp_path / "run"
    r = run_cli(
        "data",
        "make",
        "--out",
        str(out),
        "--only",
        "prim/torus",
        "--objects",
        "1",
        "--attempts-per-object",
        "1",
        "--iterations",
        "20",
        "--directions",
        "1",
        "--points",
        "400",
        "--workers",
        "1",
        "--threads",
        "1",
    )
    assert r.returncode == 0, r.stderr
    recs = [json.loads(x) for x in (out / "attempts.jsonl").read_text().splitlines()]
    assert len(recs) == 1 and recs[0]["object_id"].startswith("prim/torus")
    bad = run_cli("data", "make", "--out", str(tmp_path / "none"), "--only", "mug/")
    assert bad.returncode != 0 and "starts with 'mug/'" in bad.stderr and "Traceback" not in bad.stderr


def test_data_audit_blobs_agrees_with_the_exclusion_list():
    # 232 is excluded as two bodies, 072 carries free specks that loading drops, 000 is one body.
    r = run_cli("data", "audit-blobs", "232", "072", "000", timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.splitlines()[0].startswith("232: 2 separate bodies")
    assert "3 blobs audited; the separate-bodies exclusions agree" in r.stdout


def test_data_make_on_real_objects_names_the_missing_folder(tmp_path):
    env = {"GRAINGRASP_REAL_OBJECTS": str(tmp_path / "nowhere")}
    out = tmp_path / "run"
    r = run_cli("data", "make", "--out", str(out), "--sources", "real", "--objects", "1", "--iterations", "5", env=env)
    assert r.returncode != 0 and "GRAINGRASP_REAL_OBJECTS" in r.stderr and "nowhere" in r.stderr
