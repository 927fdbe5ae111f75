"""A two-epoch CVAE training smoke run on a tiny dataset written by the test, plus resume and weights."""

import json

import numpy as np
import pytest
import torch

from model.cvae.metrics import per_class_scores
from model.cvae.network import CVAEConfig
from model.cvae.train import CVAETrainConfig, train_cvae
from model.cvae.weights import load_weights
from model.errors import InputError

SMALL = CVAEConfig(
    point_dims=(16, 32), global_dims=(32,), emb_dim=4, encoder_dims=(32, 32), latent=8, decoder_dims=(32, 16)
)


def _config(data, out, **kw) -> CVAETrainConfig:
    """A run small enough for a test (one epoch of batches of 4, the small network, one thread),
    with ``kw`` changing any of it."""
    base = dict(epochs=1, batch_size=4, threads=1, network=SMALL, val_fraction=0.3)
    return CVAETrainConfig(data_dir=str(data), out_dir=str(out), **{**base, **kw})


def _write_grasps(d, n_objects=6, per_object=2, n=256):
    (d / "grasps").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for o in range(n_objects):
        for k in range(per_object):
            pts = rng.normal(size=(n, 3)).astype(np.float32) * 0.04
            lab = np.zeros(n, np.uint8)
            for c in range(1, 6):  # each finger gets the points furthest along its own direction
                axis = np.array([np.cos(c), np.sin(c), 0.3 * c])
                lab[np.argsort(-(pts @ axis))[:15]] = c
            np.savez(d / "grasps" / f"obj{o}_{k}.npz", points=pts, labels=lab, object_id=np.array(f"obj{o}"))


def test_two_epochs_then_resume(tmp_path):
    _write_grasps(tmp_path / "data")
    cfg = _config(tmp_path / "data", tmp_path / "run", epochs=2)
    m = train_cvae(cfg)
    assert m["epoch"] == 2 and np.isfinite(m["train_loss"])
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["epoch"] for x in lines] == [1, 2]
    assert set(json.loads(lines[-1])["prior"]) == {"none", "thumb", "index", "middle", "ring", "pinky"}
    net = load_weights(tmp_path / "run" / "cvae.pt")
    assert net.sample(torch.zeros(100, 3) + torch.randn(100, 3) * 0.04, 2).shape == (2, 100)
    # Resume: asking for 3 epochs runs only the third.
    train_cvae(CVAETrainConfig(**{**cfg.__dict__, "epochs": 3}))
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["epoch"] for x in lines] == [1, 2, 3]


def test_val_limit_scores_that_many_validation_grasps(tmp_path):
    _write_grasps(tmp_path / "data")
    full = train_cvae(_config(tmp_path / "data", tmp_path / "a"))
    assert full["grasps"] > 3  # the split leaves more than the limit below
    capped = train_cvae(_config(tmp_path / "data", tmp_path / "b", val_limit=3))
    assert capped["grasps"] == 3


def test_keep_every_writes_loadable_epoch_weights(tmp_path):
    _write_grasps(tmp_path / "data")
    train_cvae(_config(tmp_path / "data", tmp_path / "run", epochs=3, keep_every=2))
    kept = sorted(p.name for p in (tmp_path / "run").glob("epoch_*.pt"))
    assert kept == ["epoch_002.pt"]
    blob = torch.load(tmp_path / "run" / "epoch_002.pt", weights_only=True)
    assert blob["epoch"] == 2 and load_weights(tmp_path / "run" / "epoch_002.pt").cfg.latent == SMALL.latent


def test_holding_only_trains_on_the_grasps_that_hold_in_all_six(tmp_path):
    from model.cvae.train import holding_files

    _write_grasps(tmp_path / "data")
    files = sorted((tmp_path / "data" / "grasps").glob("*.npz"))
    for i, f in enumerate(files):  # label every other file: 1 holds, 0 does not; the rest stay unknown
        if i % 2 == 0:
            with np.load(f) as z:
                arrays = dict(z)
            np.savez(f, **arrays, strict_success=np.int8(1 if i % 4 == 0 else 0))
    kept = holding_files(files, tmp_path / "data")
    assert kept == [f for i, f in enumerate(files) if i % 4 == 0]
    m = train_cvae(_config(tmp_path / "data", tmp_path / "run", batch_size=2, holding_only=True))
    assert 0 < m["grasps"] < len(kept)
    for f in files:
        with np.load(f) as z:
            arrays = {k: v for k, v in z.items() if k != "strict_success"}
        np.savez(f, **arrays)
    with pytest.raises(InputError, match="no grasp in these runs is known to hold"):
        holding_files(files, tmp_path / "data")


def test_proposal_target_learns_the_answers_input_maps(tmp_path):
    from model.cvae.dataset import ContactMapDataset
    from model.cvae.train import answer_files

    _write_grasps(tmp_path / "data")
    files = sorted((tmp_path / "data" / "grasps").glob("*.npz"))
    for i, f in enumerate(files):  # every other file is an attempt's answer (rank 0); its proposal differs
        with np.load(f) as z:
            arrays = dict(z)
        proposal = np.roll(arrays["labels"], 7)
        np.savez(f, **arrays, rank=np.int64(i % 2), proposal=proposal)
    answers = answer_files(files)
    assert answers == files[::2]
    ds = ContactMapDataset(answers, key="proposal")
    with np.load(answers[0]) as z:
        assert torch.equal(ds[0][1], torch.from_numpy(z["proposal"].astype(np.int64)))
        assert not torch.equal(ds[0][1], torch.from_numpy(z["labels"].astype(np.int64)))
    every = train_cvae(_config(tmp_path / "data", tmp_path / "a", batch_size=2))
    prop = train_cvae(_config(tmp_path / "data", tmp_path / "b", batch_size=2, target="proposal"))
    assert 0 < prop["grasps"] < every["grasps"]  # validation counts answers only
    with pytest.raises(InputError, match="target must be one of"):
        train_cvae(_config(tmp_path / "data", tmp_path / "c", batch_size=2, target="grasp"))
    for f in answers:
        with np.load(f) as z:
            arrays = dict(z)
        np.savez(f, **{**arrays, "rank": np.int64(1)})
    with pytest.raises(InputError, match="rank 0"):
        answer_files(files)


def test_weights_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_weights(tmp_path / "none.pt")
    (tmp_path / "trunc.pt").write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(InputError, match="not a readable"):
        load_weights(tmp_path / "trunc.pt")
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(InputError, match="not a GrainGrasp CVAE"):
        load_weights(tmp_path / "other.pt")
    from model.cvae.network import ContactCVAE
    from model.cvae.weights import save_weights

    net = ContactCVAE(SMALL)
    save_weights(tmp_path / "ok.pt", net)
    blob = torch.load(tmp_path / "ok.pt", weights_only=True)
    blob["state_dict"].pop(next(iter(blob["state_dict"])))
    torch.save(blob, tmp_path / "arch.pt")
    with pytest.raises(InputError, match="does not match"):
        load_weights(tmp_path / "arch.pt")


def test_per_class_scores():
    s = per_class_scores(np.array([0, 1, 1, 2]), np.array([0, 1, 2, 2]))
    assert s["none"] == {"dice": 1.0, "iou": 1.0}
    assert s["thumb"]["dice"] == pytest.approx(2 / 3) and s["thumb"]["iou"] == pytest.approx(0.5)
    assert np.isnan(s["pinky"]["dice"])


def test_two_epochs_on_a_tiny_engine_generated_dataset(tmp_path):
    """The real chain: data engine grasps on training objects, then two epochs, then sampling."""
    from model.data.engine import EngineConfig, make_data
    from model.data.splits import is_validation_object
    from model.dcog.config import DCoGConfig
    from model.objects import object_ids

    boxes = [i for i in object_ids("train") if i.startswith("prim/box")]
    # DCoG's outcome on a box turns on float rounding that differs between CPUs: with 60
    # iterations one machine kept a grasp on none of two training boxes, so the run is given
    # enough attempts to keep some on any of them.
    train_objs = [i for i in boxes if not is_validation_object(i, 0.5)][:3]
    val_objs = [i for i in boxes if is_validation_object(i, 0.5)][:1]
    cfg = EngineConfig(attempts_per_object=1, points=600, dcog=DCoGConfig(iterations=150, directions=3), threads=2)
    card = make_data(train_objs + val_objs, cfg, tmp_path / "data")
    assert card["kept"] >= 2
    run = tmp_path / "run"
    train_cvae(_config(tmp_path / "data", run, epochs=2, threads=2, val_fraction=0.5, train_points=200, val_samples=2))
    lines = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert [m["epoch"] for m in lines] == [1, 2] and all(np.isfinite(m["train_loss"]) for m in lines)
    model = load_weights(run / "cvae.pt")
    z = np.load(sorted((tmp_path / "data" / "grasps").glob("*.npz"))[0])
    maps = model.sample(torch.from_numpy(z["points"] - z["points"].mean(0)), 3, torch.Generator().manual_seed(0))
    assert maps.shape == (3, 600) and maps.max() <= 5
