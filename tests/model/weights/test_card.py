"""From a data run to shipped weights: train both parts briefly, publish, read the card, load."""

import json

import numpy as np
import pytest

from model.classifier.network import ClassifierConfig
from model.classifier.train import ClassifierTrainConfig as ClfConfig
from model.classifier.train import train_classifier
from model.classifier.weights import load_weights as load_classifier
from model.cvae.network import CVAEConfig
from model.cvae.train import CVAETrainConfig as CvaeConfig
from model.cvae.train import train_cvae
from model.cvae.weights import load_weights as load_cvae
from model.data.engine import LOG_NAME, EngineConfig, write_card
from model.errors import InputError
from model.weights import shipped_weights
from model.weights.card import publish
from service.cli.train import reproduce_commands


def _data_run(d, n_objects=10, n=200, cfg=None):
    """Grasp files and an engine log that lists them (kept ones hold labels near the 'hand')."""
    rng = np.random.default_rng(0)
    recs = []
    for o in range(n_objects):
        cands = []
        for k, ok in enumerate([True, False]):
            pts = rng.normal(size=(n, 3)) * 0.03
            lab = np.zeros(n, np.uint8)
            if ok:
                for c in range(1, 6):
                    lab[np.argsort(-(pts @ np.array([np.cos(c), np.sin(c), 0.2])))[:8]] = c
            sub = "grasps" if ok else "negatives"
            (d / sub).mkdir(parents=True, exist_ok=True)
            name = f"{sub}/o{o}_{k}.npz"
            np.savez(
                d / name,
                points=pts.astype(np.float32),
                labels=lab,
                global_orient=np.zeros(3, np.float32),
                hand_pose=np.zeros(45, np.float32),
                betas=np.zeros(10, np.float32),
                transl=np.array([0, 0, 0.03 if ok else 0.15], np.float32),
                object_id=np.array(f"obj{o}"),
                success=np.array(ok),
            )
            cands.append(
                {
                    "rank": k,
                    "success": ok,
                    "volume_cm3": 1.0,
                    "depth_cm": 0.1,
                    "displacement_cm": 0.5,
                    "label_counts": np.bincount(lab, minlength=6).tolist(),
                    "file": name,
                    "strict_success": ok and o % 2 == 0,
                }
            )
        recs.append({"key": f"obj{o}#0", "object_id": f"obj{o}", "candidates": cands, "seconds": 1.0})
    (d / LOG_NAME).write_text("".join(json.dumps(r) + "\n" for r in recs))
    write_card(d, cfg or EngineConfig(points=n))


def _cvae_run(data, out, **kw) -> CvaeConfig:
    """One epoch of the small CVAE on ``data``, with ``kw`` changing any of it."""
    net = CVAEConfig(point_dims=(8, 16), global_dims=(16,), emb_dim=4, encoder_dims=(16,), latent=4, decoder_dims=(16,))
    base = dict(epochs=1, batch_size=4, threads=1, val_fraction=0.3, train_points=100, val_samples=2, network=net)
    return CvaeConfig(data_dir=str(data), out_dir=str(out), **{**base, **kw})


def _classifier_run(data, out, hold_head: bool = False, **kw) -> ClfConfig:
    """One epoch of the small classifier on ``data`` (a folder or a list of them), with ``kw``
    adding to it."""
    return ClfConfig(
        data_dir=[str(d) for d in data] if isinstance(data, list) else str(data),
        out_dir=str(out),
        epochs=1,
        batch_size=8,
        threads=1,
        val_fraction=0.3,
        hand_points=32,
        object_points=64,
        network=ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=hold_head),
        **kw,
    )


def test_publish_writes_weights_and_a_card_of_measured_figures(tmp_path):
    data, cv, kl, dest = tmp_path / "data", tmp_path / "cvae", tmp_path / "clf", tmp_path / "weights"
    _data_run(data)
    train_cvae(_cvae_run(data, cv))
    train_classifier(_classifier_run(data, kl, hold_head=True))

    def read(p):
        return json.loads(p.read_text())

    cmds = reproduce_commands(
        [read(data / "data_card.json")],
        read(cv / "config.json"),
        read(kl / "config.json"),
        ["data/synthetic/attempts.jsonl.gz"],
    )
    card_path = publish(data, cv, kl, cmds, dest)
    card = card_path.read_text()
    val = json.loads((cv / "metrics.jsonl").read_text().splitlines()[0])
    assert f"{val['prior']['thumb']['dice']:.3f} / {val['prior']['thumb']['iou']:.3f}" in card
    assert "kept: 10 (50.0 %)" in card and "graingrasp data expand data/synthetic/attempts.jsonl.gz" in card
    assert "50.0 % of them hold in all six directions" in card  # strict for every other object
    assert "graingrasp train cvae --data DATA --out runs/cvae --epochs 1 --batch-size 4" in card
    assert "--hand-points 32 --object-points 64 --width 8" in card and "--no-hold-head" not in card
    kval = json.loads((kl / "metrics.jsonl").read_text().splitlines()[0])
    assert f"Hold head (six-direction strict success), on the {kval['val_hold_examples']} validation" in card
    assert f"ROC AUC {kval['val_hold_auc']:.3f}" in card
    assert load_cvae(dest / "cvae.pt").cfg.latent == 4
    assert len(load_classifier(dest / "classifier.pt").hand_ids) == 32
    with pytest.raises(InputError, match="config.json is missing"):
        publish(data, tmp_path / "nope", kl, cmds, dest)


def test_shipped_weights_lookup():
    with pytest.raises(InputError, match="unknown learned part"):
        shipped_weights("vae")


def test_a_pooled_self_training_card_names_each_run_and_every_round(tmp_path):
    """Two data runs, the second drawn from a CVAE (self-training): the card describes each, the
    commands remake both and train on both, and the rounds table quotes each round's benchmark row."""
    geo, selft, cv, kl = tmp_path / "geo", tmp_path / "self", tmp_path / "cvae", tmp_path / "clf"
    _data_run(geo)
    train_cvae(_cvae_run(geo, cv, holding_only=True, val_limit=2, keep_every=1))
    _data_run(selft, cfg=EngineConfig(points=200, proposer="cvae", cvae_weights=str(cv / "cvae.pt"), seed=1))
    train_classifier(_classifier_run([geo, selft], kl))
    row = {
        "cases": 40,
        "success_rate": 0.925,
        "success_ci95": [0.80, 0.97],
        "strict_success_rate": 0.9,
        "strict_success_ci95": [0.77, 0.96],
        "force_closure_rate": 0.725,
        "force_closure_ci95": [0.57, 0.84],
        "mean_epsilon": 0.0712,
    }
    results = tmp_path / "results.json"
    results.write_text(json.dumps({"table": {"complete": row}}))
    rounds = [{"round": "0", "data": "geo", "results": str(results), "row": "complete"}]

    def read(p):
        return json.loads(p.read_text())

    cards = [read(geo / "data_card.json"), read(selft / "data_card.json")]
    cmds = reproduce_commands(cards, read(cv / "config.json"), read(kl / "config.json"), ["logs/geo.gz", None])
    made = "--seed 1 --iterations 300 --directions 6 --styles varied --cvae"
    assert f"{made} {cv / 'cvae.pt'} --workers 2" in "\n".join(cmds)
    assert "graingrasp data expand logs/geo.gz --out DATA_1 --points 200" in cmds
    card = publish([geo, selft], cv, kl, cmds, tmp_path / "weights", rounds=rounds).read_text()
    assert "**geo** (maps from the geometric proposer, each attempt in its own grasp style; seed 0)" in card
    assert f"self-training: maps drawn from the CVAE `{cards[1]['config']['cvae_weights_hash']}`" in card
    assert "Pooled: 20 kept of 40 judged grasps" in card
    assert "--data DATA_1 DATA_2 --out runs/classifier" in card
    assert "hold in all six directions only (`--holding-only`" in card and "--holding-only --val-limit" not in card
    assert "--val-limit 2 --keep-every 1 --holding-only" in card and "at most 2, evenly spaced" in card
    assert "| 0 | geo | 40 | 92.5 (80-97) | 90.0 (77-96) | 72.5 (57-84) | 0.071 |" in card
    with pytest.raises(InputError, match="has no row 'w/o E_net'"):
        publish([geo], cv, kl, cmds, tmp_path / "w2", rounds=[{**rounds[0], "row": "w/o E_net"}])
    # Told the runs' folders, the commands and the card say which data each network saw; an epoch
    # chosen by grasping is shipped (and named) instead of the best by Dice.
    cmds = reproduce_commands(
        cards, read(cv / "config.json"), read(kl / "config.json"), ["logs/geo.gz", None], [geo, selft], cvae_epoch=1
    )
    joined = "\n".join(cmds)
    assert "train cvae --data DATA_1 --out runs/cvae" in joined and "--keep-every 1" in joined
    assert "train classifier --data DATA_1 DATA_2 --out" in joined and cmds[-1].endswith("--cvae-epoch 1")
    card = publish([geo, selft], cv, kl, cmds, tmp_path / "w3", cvae_epoch=1).read_text()
    cvae_part = card.split("## CVAE")[1].split("## Classifier")[0]
    assert "Trained on `geo` only." in cvae_part and "Trained on" not in card.split("## Classifier")[1]
    assert "Kept: epoch 1, chosen among the run's kept epochs by grasping" in cvae_part
    assert (tmp_path / "w3" / "cvae.pt").read_bytes() == (cv / "epoch_001.pt").read_bytes()
    with pytest.raises(InputError, match="kept.*epoch_001.pt"):
        publish([geo, selft], cv, kl, cmds, tmp_path / "w4", cvae_epoch=7)


def test_publish_ships_a_classifier_for_camera_views_and_names_it(tmp_path):
    """A classifier run trained with partial views ships as classifier_view.pt, with its own card
    section (whole and view validation figures) and its command; publishing without it removes a
    view classifier shipped before."""
    data, cv, kl, kv, dest = (tmp_path / n for n in ("data", "cvae", "clf", "clf_view", "weights"))
    _data_run(data)
    train_cvae(_cvae_run(data, cv))
    train_classifier(_classifier_run(data, kl, hold_head=True))
    train_classifier(_classifier_run(data, kv, hold_head=True, partial_views=0.5))

    def read(p):
        return json.loads(p.read_text())

    cmds = reproduce_commands(
        [read(data / "data_card.json")], read(cv / "config.json"), read(kl / "config.json"), [None],
        vcfg=read(kv / "config.json"),
    )  # fmt: skip
    assert any("--out runs/classifier_view" in c and c.endswith("--partial-views 0.5") for c in cmds)
    assert "--view-classifier-run runs/classifier_view" in cmds[-1]
    card = publish(data, cv, kl, cmds, dest, view_classifier_run=kv).read_text()
    m = [json.loads(x) for x in (kv / "metrics.jsonl").read_text().splitlines()][-1]
    assert "## Classifier for camera views" in card and "`classifier_view.pt`" in card
    assert f"ROC AUC {m['val_auc']:.3f} / {m['view_val_auc']:.3f}" in card
    assert len(load_classifier(dest / "classifier_view.pt").hand_ids) == 32
    cards = [read(data / "data_card.json")]
    plain = reproduce_commands(cards, read(cv / "config.json"), read(kl / "config.json"), [None])
    card = publish(data, cv, kl, plain, dest).read_text()
    assert not (dest / "classifier_view.pt").exists() and "camera views" not in card and "classifier_view" not in card
