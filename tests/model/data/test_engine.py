"""The data engine on a tiny budget: attempts logged, kept grasps saved and annotated, resume, card."""

import json

import numpy as np

from model.data.engine import LOG_NAME, EngineConfig, attempt_seed, done_keys, make_data
from model.dcog.config import DCoGConfig
from model.objects import object_ids


def test_attempt_seed_stable_and_distinct():
    assert attempt_seed(0, "prim/box", 0) == attempt_seed(0, "prim/box", 0)
    assert len({attempt_seed(0, "prim/box", k) for k in range(50)}) == 50
    assert attempt_seed(1, "prim/box", 0) != attempt_seed(0, "prim/box", 0)


def test_make_data_resumes_and_writes_card(tmp_path):
    train = object_ids("train")
    ids = [i for i in train if i.startswith("prim/box")][:1]
    cfg = EngineConfig(attempts_per_object=2, points=1000, dcog=DCoGConfig(iterations=40, directions=2), threads=1)
    card = make_data(ids, cfg, tmp_path)
    recs = [json.loads(line) for line in (tmp_path / LOG_NAME).read_text().splitlines()]
    assert [r["attempt"] for r in recs] == [0, 1]
    # Each attempt's proposal has its own style, drawn from its seed and logged.
    from model.contact.proposer import GraspStyle, propose_contacts
    from model.data.engine import attempt_style, posed_object

    assert all(GraspStyle(**r["style"]) == attempt_style(r["seed"], "varied") for r in recs)
    assert recs[0]["style"] != recs[1]["style"]
    _, pts, _, _ = posed_object(ids[0], recs[0]["seed"], 1000)
    z0 = np.load(tmp_path / recs[0]["candidates"][0]["file"])
    np.testing.assert_array_equal(
        z0["proposal"], propose_contacts(pts - pts.mean(0), recs[0]["seed"], style=GraspStyle(**recs[0]["style"]))
    )
    assert EngineConfig(styles="plain").styles == "plain" and attempt_style(3, "plain") is None
    cands = [c for r in recs for c in r["candidates"]]
    assert [c["rank"] for c in recs[0]["candidates"]] == [0, 1]  # every DCoG candidate is judged
    assert card["attempts"] == 2 and card["objects"] == 1 and card["grasps_judged"] == 4
    assert card["kept"] == sum(c["success"] for c in cands)
    assert abs(sum(card["class_balance"].values()) - 1) < 1e-9 or card["kept"] == 0
    for c in cands:
        z = np.load(tmp_path / c["file"])
        assert bool(z["success"]) == c["success"] and (c["file"].startswith("grasps/") == c["success"])
        assert z["points"].shape == (1000, 3) and z["labels"].shape == (1000,) and z["labels"].max() <= 5
        assert np.bincount(z["labels"], minlength=6).tolist() == c["label_counts"]
        assert z["hand_pose"].shape == (45,) and str(z["object_id"]) == ids[0] and int(z["rank"]) == c["rank"]
        np.testing.assert_allclose(z["hand_pose"], c["mano"]["hand_pose"], atol=1e-6)
        # Each file carries its six-direction strict success, as the log has it.
        assert c["strict_success"] is not None and int(z["strict_success"]) == int(c["strict_success"])
        if c["success"]:
            assert len(c["hold_displacements_cm"]) == 6 and c["hold_directions"] == sum(
                d < 2.0 for d in c["hold_displacements_cm"]
            )
        else:  # the protocol failed it: it cannot hold, and was not dropped five more times
            assert c["strict_success"] is False and c["hold_displacements_cm"] is None
        if c["success"]:
            assert (z["labels"] > 0).any()
    # A second run finds everything done and runs nothing.
    before = (tmp_path / LOG_NAME).read_text()
    make_data(ids, cfg, tmp_path)
    assert (tmp_path / LOG_NAME).read_text() == before
    assert done_keys(tmp_path) == {f"{ids[0]}#0", f"{ids[0]}#1"}
    # A line cut short by a killed run is ignored, so that attempt runs again.
    (tmp_path / LOG_NAME).write_text(before.splitlines()[0] + "\n" + '{"key": "prim/bo')
    assert done_keys(tmp_path) == {f"{ids[0]}#0"}


def test_compact_log_regenerates_the_grasp_files(tmp_path):
    from model.data.compact import expand_log, pack_run, read_compact

    ids = [i for i in object_ids("train") if i.startswith("prim/cyl")][:1]
    cfg = EngineConfig(attempts_per_object=1, points=800, dcog=DCoGConfig(iterations=30, directions=2), threads=1)
    run = tmp_path / "run"
    make_data(ids, cfg, run)
    packed = pack_run(run, tmp_path / "packed")
    recs = read_compact(packed)
    assert len(recs) == 1 and (tmp_path / "packed" / "data_card.json").is_file()
    assert expand_log(recs, tmp_path / "again", points=800) == 2
    for c in recs[0]["candidates"]:
        a, b = np.load(run / c["file"]), np.load(tmp_path / "again" / c["file"])
        np.testing.assert_array_equal(a["points"], b["points"])
        # The hand replays from 6-decimal MANO parameters: labels may differ at a tie, not more.
        assert np.mean(a["labels"] != b["labels"]) < 0.01
        assert bool(a["success"]) == bool(b["success"]) and str(a["object_id"]) == str(b["object_id"])
        assert int(a["strict_success"]) == int(b["strict_success"]) == int(c["strict_success"])
    assert expand_log(recs, tmp_path / "again", points=800) == 0  # present files are kept


def test_self_training_attempts_use_cvae_maps_and_regenerate_from_the_log(tmp_path):
    """With the cvae proposer each attempt's map is a draw of the given weights (every finger), the
    log keeps its points, and the log alone regenerates the files, proposal included."""
    import pytest
    import torch

    from model.cvae.network import ContactCVAE, CVAEConfig
    from model.cvae.weights import save_weights
    from model.data.compact import expand_log, pack_run, read_compact
    from model.data.engine import map_from_record
    from model.errors import InputError

    torch.manual_seed(0)
    weights = tmp_path / "cvae.pt"
    save_weights(weights, ContactCVAE(CVAEConfig(encoder_dims=(32,), decoder_dims=(32,), latent=8, emb_dim=8)))
    ids = [i for i in object_ids("train") if i.startswith("prim/box")][:1]
    dcog = DCoGConfig(iterations=30, directions=2)
    cfg = EngineConfig(
        attempts_per_object=1, points=800, dcog=dcog, threads=1, proposer="cvae", cvae_weights=str(weights)
    )
    run = tmp_path / "run"
    make_data(ids, cfg, run)
    (rec,) = [json.loads(line) for line in (run / LOG_NAME).read_text().splitlines()]
    assert rec["style"] is None and rec["map"]["source"] == "cvae" and len(rec["map"]["weights"]) == 16
    proposal = map_from_record(rec["map"]["points"], 800)
    assert set(np.unique(proposal)) >= {1, 2, 3, 4, 5}  # every finger got points
    for c in rec["candidates"]:
        np.testing.assert_array_equal(np.load(run / c["file"])["proposal"], proposal)
    pack_run(run, tmp_path / "packed")
    assert expand_log(read_compact(tmp_path / "packed" / "attempts.jsonl.gz"), tmp_path / "again", points=800) == 2
    for c in rec["candidates"]:
        np.testing.assert_array_equal(np.load(tmp_path / "again" / c["file"])["proposal"], proposal)
    with pytest.raises(InputError, match="needs cvae_weights"):
        EngineConfig(proposer="cvae")
    with pytest.raises(InputError, match="not found"):
        EngineConfig(proposer="cvae", cvae_weights=str(tmp_path / "missing.pt"))


def test_camera_view_attempts_grasp_what_one_camera_saw_and_regenerate_from_the_log(tmp_path):
    """With view "camera" an attempt grasps one random camera's view of the posed object with its
    guessed back, as the service grasps a cloud that comes with a camera; each file holds that
    cloud and the camera, its labels are judged on the whole mesh, and the log regenerates it."""
    import pytest
    import torch

    from model.classifier.dataset import build_examples, group_views
    from model.cvae.network import ContactCVAE, CVAEConfig
    from model.cvae.weights import save_weights
    from model.data.compact import expand_log, pack_run, read_compact
    from model.data.engine import attempt_view, completed_view, map_from_record, posed_object
    from model.errors import InputError
    from model.hand.asset import load_hand_asset
    from model.hand.layer import HandLayer

    torch.manual_seed(0)
    weights = tmp_path / "cvae.pt"
    save_weights(weights, ContactCVAE(CVAEConfig(encoder_dims=(32,), decoder_dims=(32,), latent=8, emb_dim=8)))
    ids = [i for i in object_ids("train") if i.startswith("prim/box")][:1]
    cfg = EngineConfig(
        attempts_per_object=1,
        points=800,
        dcog=DCoGConfig(iterations=30, directions=2),
        threads=1,
        proposer="cvae",
        cvae_weights=str(weights),
        view="camera",
    )
    run = tmp_path / "run"
    make_data(ids, cfg, run)
    (rec,) = [json.loads(line) for line in (run / LOG_NAME).read_text().splitlines()]
    mesh, whole, _, _ = posed_object(ids[0], rec["seed"], 800)
    v, noisy = attempt_view(mesh, rec["seed"], 800)
    assert rec["view"]["noisy"] == noisy and np.allclose(rec["view"]["camera"], v.camera, atol=1e-6)
    cloud = completed_view(v.points, v.camera)
    # The seen points (less any outliers) then as many guessed behind them, further from the camera.
    n = len(cloud) // 2
    assert len(cloud) == rec["view"]["points"] and len(cloud) == 2 * n and n <= 800
    near, far = (np.linalg.norm(cloud[s] - v.camera, axis=1) for s in (slice(0, n), slice(n, None)))
    assert np.all(far > near)
    assert near.mean() < np.linalg.norm(whole - v.camera, axis=1).mean()  # the camera's side, not all round
    proposal = map_from_record(rec["map"]["points"], len(cloud))
    for c in rec["candidates"]:
        z = np.load(run / c["file"])
        np.testing.assert_array_equal(z["points"], cloud.astype(np.float32))
        np.testing.assert_array_equal(z["proposal"], proposal)
        np.testing.assert_allclose(z["camera"], v.camera)
        assert z["labels"].shape == (len(cloud),) and c["volume_cm3"] >= 0
    pack_run(run, tmp_path / "packed")
    again = tmp_path / "again"
    assert expand_log(read_compact(tmp_path / "packed" / "attempts.jsonl.gz"), again, points=800) == 2
    for c in rec["candidates"]:
        a, b = np.load(run / c["file"]), np.load(again / c["file"])
        np.testing.assert_array_equal(a["points"], b["points"])
        np.testing.assert_array_equal(a["proposal"], b["proposal"])
        np.testing.assert_array_equal(a["camera"], b["camera"])
    # The classifier shows these grasps as they were made: their attempt gets no view of its own.
    asset = load_hand_asset("builtin")
    files = sorted(run.glob("*/*.npz"))
    ex = build_examples(files, HandLayer(asset), np.arange(0, 778, 7), perturbed_per_positive=0)
    assert all(e.camera for e in ex)
    assert group_views(ex, np.zeros(len(ex), dtype=np.int64), 1, 0) == {}
    with pytest.raises(InputError, match="with the CVAE"):
        EngineConfig(view="camera")
    with pytest.raises(InputError, match="view must be"):
        EngineConfig(view="side")
