"""Classifier data (kept, failed and perturbed grasps), a two-epoch training run, weights and E_net."""

import json

import numpy as np
import pytest
import torch

from model.classifier.dataset import build_examples
from model.classifier.inputs import farthest_point_ids, hand_point_ids, object_point_ids
from model.classifier.network import ClassifierConfig
from model.classifier.train import ClassifierTrainConfig, roc_auc, train_classifier
from model.classifier.weights import load_weights
from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer

SMALL = ClassifierConfig(point_dims=(16, 32), head_dims=(16,))
HOLDS = ClassifierConfig(point_dims=(16, 32), head_dims=(16,), hold_head=True)


def _config(data, out, **kw) -> ClassifierTrainConfig:
    """A run small enough for a test (one epoch, 48 hand and 64 object points, the small network,
    one thread), with ``kw`` changing any of it."""
    base = dict(epochs=1, batch_size=8, hand_points=48, object_points=64, threads=1, network=SMALL, val_fraction=0.3)
    return ClassifierTrainConfig(
        data_dir=data if isinstance(data, list) else str(data), out_dir=str(out), **{**base, **kw}
    )


@pytest.fixture(scope="module")
def hand():
    asset = load_hand_asset("builtin")
    return asset, HandLayer(asset)


def _save_grasp(path, pts, o: int, ok: bool, rng, **extra) -> None:
    """One data-engine example: a kept grasp holds the hand 2 cm off the object, a failed one 12 cm."""
    np.savez(
        path,
        points=pts.astype(np.float32),
        global_orient=np.zeros(3, np.float32),
        hand_pose=(0.1 * rng.normal(size=45)).astype(np.float32),
        betas=np.zeros(10, np.float32),
        transl=np.array([0.0, 0.0, 0.02 if ok else 0.12], np.float32),
        object_id=np.array(f"obj{o}"),
        success=np.array(ok),
        **extra,
    )


def _write(d, n_objects=6, n=300):
    """Kept grasps hold the hand 2 cm off a small sphere; failed ones 12 cm off (a real difference)."""
    rng = np.random.default_rng(0)
    for sub in ("grasps", "negatives"):
        (d / sub).mkdir(parents=True, exist_ok=True)
    for o in range(n_objects):
        for k, ok in enumerate([True, True, False]):
            pts = rng.normal(size=(n, 3))
            pts = 0.03 * pts / np.linalg.norm(pts, axis=1, keepdims=True)
            sub = "grasps" if ok else "negatives"
            _save_grasp(d / sub / f"o{o}_{k}.npz", pts, o, ok, rng)


def test_point_subsets(hand):
    asset, _ = hand
    ids = hand_point_ids(asset.v_template, 64)
    assert len(set(ids.tolist())) == 64 and np.array_equal(ids, hand_point_ids(asset.v_template, 64))
    # Farthest-point sampling spreads: its minimum spacing beats a random subset's.
    v = asset.v_template

    def spacing(i):
        p = v[i]
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(i))
        return d.min()

    assert spacing(ids) > spacing(np.random.default_rng(0).choice(len(v), 64, replace=False))
    assert np.array_equal(object_point_ids(100, 512), np.arange(100))
    o = object_point_ids(3000, 512, seed=3)
    assert len(np.unique(o)) == 512 and np.array_equal(o, object_point_ids(3000, 512, seed=3))
    with pytest.raises(InputError):
        farthest_point_ids(v, 0)


def test_roc_auc_matches_definition():
    assert roc_auc(np.array([3, 2, 1, 0]), np.array([1, 1, 0, 0])) == 1.0
    assert roc_auc(np.array([0, 1, 2, 3]), np.array([1, 1, 0, 0])) == 0.0
    assert roc_auc(np.array([1, 1, 1, 1]), np.array([1, 0, 1, 0])) == 0.5
    rng = np.random.default_rng(0)
    s, y = rng.normal(size=200), rng.integers(0, 2, 200)
    brute = np.mean([(a > b) + 0.5 * (a == b) for a in s[y == 1] for b in s[y == 0]])
    assert abs(roc_auc(s, y) - brute) < 1e-12
    assert np.isnan(roc_auc(s, np.ones(200)))


def test_examples_kinds_and_perturbations(tmp_path, hand):
    asset, layer = hand
    _write(tmp_path, n_objects=2)
    files = sorted((tmp_path / "grasps").glob("*.npz")) + sorted((tmp_path / "negatives").glob("*.npz"))
    ids = hand_point_ids(asset.v_template, 32)
    ex = build_examples(files, layer, ids, perturbed_per_positive=2, seed=0)
    kept = [e for e in ex if e.kind == "kept"]
    assert len(kept) == 4 and sum(e.kind == "failed" for e in ex) == 2 and len(ex) == 4 * 3 + 2
    assert all(e.label == (e.kind == "kept") for e in ex) and all(e.hand.shape == (32, 3) for e in ex)
    # Perturbed copies follow their kept grasp; a shift moves every point by the same 2-4 cm.
    for i, e in enumerate(ex):
        if e.kind == "shift":
            src = next(x for x in reversed(ex[:i]) if x.kind == "kept")
            d = e.hand - src.hand
            assert np.allclose(d, d[0], atol=1e-5) and 0.02 <= np.linalg.norm(d[0]) <= 0.04
        if e.kind == "open":
            src = next(x for x in reversed(ex[:i]) if x.kind == "kept")
            assert not np.allclose(e.hand, src.hand)  # the fingers moved
    # The frame is the cloud's centroid.
    assert np.allclose(ex[0].points.mean(0), 0, atol=1e-6)


def test_two_epoch_training_resume_weights_and_energy(tmp_path, hand):
    asset, _ = hand
    data, out = tmp_path / "data", tmp_path / "run"
    _write(data, n_objects=12)
    cfg = _config(data, out, epochs=2)
    m = train_classifier(cfg)
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [x["epoch"] for x in lines] == [1, 2] and m["epoch"] == 2
    assert 0 <= m["val_accuracy"] <= 1 and set(m["val_accuracy_by_kind"]) <= {"kept", "failed", "shift", "open"}
    # Resume: a third epoch continues the log instead of starting over.
    train_classifier(ClassifierTrainConfig(**{**cfg.__dict__, "epochs": 3}))
    assert [json.loads(x)["epoch"] for x in (out / "metrics.jsonl").read_text().splitlines()] == [1, 2, 3]
    t = load_weights(out / "classifier.pt")
    assert len(t.hand_ids) == 48 and t.object_points == 64 and t.hand_model["hash"] == asset.hash
    energy = t.energy(num_points=300, seed=0)
    v = torch.from_numpy(asset.v_template[None].repeat(2, 0)).float().requires_grad_(True)
    e = energy(v[:, energy.hand_ids], torch.randn(300, 3) * 0.03)
    assert e.shape == (2,) and (e > 0).all()
    e.sum().backward()
    assert v.grad[:, t.hand_ids].abs().sum() > 0


def test_weights_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_weights(tmp_path / "none.pt")
    (tmp_path / "cut.pt").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(InputError, match="not a readable weights file"):
        load_weights(tmp_path / "cut.pt")
    torch.save({"format": "graingrasp-cvae-1", "config": {}, "state_dict": {}}, tmp_path / "cvae.pt")
    with pytest.raises(InputError, match="not a GrainGrasp classifier weights file"):
        load_weights(tmp_path / "cvae.pt")


def test_one_class_data_is_refused(tmp_path):
    data = tmp_path / "d"
    _write(data, n_objects=8)
    for f in (data / "negatives").glob("*.npz"):
        f.unlink()
    cfg = _config(data, tmp_path / "r", perturbed_per_positive=0)
    with pytest.raises(InputError, match="only one class"):
        train_classifier(cfg)


def _write_holds(d, n_objects=12, n=300, in_file=True):
    """Kept grasps 2 cm off a 3 cm sphere hold (strict success 1); kept ones 2 cm off a 1.5 cm
    sphere pass the protocol but not the hold test (0); failed ones 12 cm off (0). The hold label
    goes in each file, or only in an attempt log (in_file=False: files of older runs). The log gives
    the first two of each object force closure (so only the first holds and closes) and leaves the
    last one's unknown."""
    rng = np.random.default_rng(1)
    log = []
    for sub in ("grasps", "negatives"):
        (d / sub).mkdir(parents=True, exist_ok=True)
    for o in range(n_objects):
        cands = []
        for k, (ok, hold) in enumerate([(True, 1), (True, 0), (True, 1), (True, 0), (False, 0)]):
            radius = 0.03 if hold else 0.015
            pts = rng.normal(size=(n, 3))
            pts = radius * pts / np.linalg.norm(pts, axis=1, keepdims=True)
            sub = "grasps" if ok else "negatives"
            name = f"{sub}/o{o}_{k}.npz"
            extra = {"strict_success": np.int8(hold)} if in_file else {}
            _save_grasp(d / name, pts, o, ok, rng, **extra)
            cands.append(
                {"file": name, "success": ok, "strict_success": bool(hold), "force_closure": None if k == 4 else k < 2}
            )
        log.append({"key": f"obj{o}#0", "candidates": cands})
    (d / "attempts.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log) + '{"key": "cut sho')


def test_hold_labels_come_from_the_file_or_the_log(tmp_path, hand):
    from model.data.engine import hold_labels

    asset, layer = hand
    ids = hand_point_ids(asset.v_template, 32)
    for in_file in (True, False):
        d = tmp_path / str(in_file)
        _write_holds(d, n_objects=2, in_file=in_file)
        files = sorted((d / "grasps").glob("*.npz")) + sorted((d / "negatives").glob("*.npz"))
        holds = hold_labels(d)
        key = str((d / "grasps" / "o0_0.npz").resolve())
        assert len(holds) == 10 and holds[key] == 1 and holds[key.replace("o0_0", "o0_1")] == 0
        ex = build_examples(files, layer, ids, perturbed_per_positive=1, seed=0, holds=holds)
        judged = [e for e in ex if e.kind in ("kept", "failed")]
        want = [1 if f.name.split("_")[1] in ("0.npz", "2.npz") and f.parent.name == "grasps" else 0 for f in files]
        assert [e.hold for e in judged] == want
        assert all(e.hold == 0 for e in ex if e.kind in ("shift", "open"))  # a perturbed copy cannot hold
    # A file without its label and no log to read: unknown, left out of the hold loss.
    ex = build_examples(sorted((tmp_path / "False" / "grasps").glob("*.npz")), layer, ids, 0)
    assert {e.hold for e in ex} == {-1}


def test_hold_loss_ignores_unknown_labels():
    from model.classifier.train import hold_loss

    z = torch.tensor([2.0, -1.0, 5.0], requires_grad=True)
    loss = hold_loss(z, torch.tensor([1.0, -1.0, -1.0]), torch.tensor(1.0))
    assert loss.item() == pytest.approx(float(torch.nn.functional.softplus(torch.tensor(-2.0))))
    loss.backward()
    assert z.grad[1] == 0 and z.grad[2] == 0
    assert hold_loss(z, torch.tensor([-1.0, -1.0, -1.0]), torch.tensor(1.0)).item() == 0.0


def test_the_hold_head_learns_what_the_success_head_cannot(tmp_path):
    """Every kept grasp passes the protocol, but only those on the larger sphere hold: the hold
    head must separate them, the success label says nothing about it."""
    data, out = tmp_path / "data", tmp_path / "run"
    _write_holds(data, n_objects=16)
    cfg = _config(data, out, epochs=8, network=HOLDS, perturbed_per_positive=0)
    m = train_classifier(cfg)
    assert m["val_hold_examples"] > 0 and m["val_hold_auc_judged"] > 0.9, m
    t = load_weights(out / "classifier.pt")
    assert t.model.cfg.hold_head and t.model.logits(torch.zeros(1, 48, 3), torch.zeros(64, 3)).shape == (1, 2)
    # Without hold labels the hold head cannot train: a clear error, not a silent head of noise.
    bare = tmp_path / "bare"
    _write(bare, n_objects=12)
    with pytest.raises(InputError, match="hold test"):
        bare_cfg = {**cfg.__dict__, "data_dir": str(bare), "out_dir": str(tmp_path / "r2")}
        train_classifier(ClassifierTrainConfig(**bare_cfg))


def test_weights_without_the_hold_head_still_load(tmp_path):
    """Weights saved before the hold head existed name no hold_head in their config."""
    from model.classifier.network import GraspClassifier
    from model.classifier.weights import save_weights
    from model.io.weights import read_blob, save_blob

    save_weights(tmp_path / "c.pt", GraspClassifier(SMALL), np.arange(8), 16, {"name": "builtin", "hash": "x"})
    blob = read_blob(tmp_path / "c.pt", "classifier", "cpu")
    cfg = {k: v for k, v in blob["config"].items() if k != "hold_head"}
    meta = {k: blob[k] for k in ("hand_ids", "object_points", "hand_model")}
    save_blob(tmp_path / "old.pt", blob["format"], cfg, blob["state_dict"], meta)
    t = load_weights(tmp_path / "old.pt")
    assert not t.model.cfg.hold_head and t.model(torch.zeros(2, 8, 3), torch.zeros(16, 3)).shape == (2,)


def test_training_pools_several_runs(tmp_path):
    """Two runs' grasps train one classifier; each run's hold labels come from its own log."""
    from model.data.engine import hold_labels
    from model.data.splits import grasp_files

    a, b = tmp_path / "a", tmp_path / "b"
    _write_holds(a, n_objects=6, in_file=False)
    _write(b, n_objects=6)
    assert len(grasp_files([a, b])) == len(grasp_files(a)) + len(grasp_files(b)) == 6 * 4 + 6 * 2
    assert len(hold_labels([a, b])) == 30  # b has no log: its labels are unknown, not guessed
    cfg = _config([str(a), str(b)], tmp_path / "run", network=HOLDS)
    m = train_classifier(cfg)
    assert load_weights(tmp_path / "run" / "classifier.pt").model.cfg.hold_head
    assert m["train_examples"] + m["val_examples"] == 6 * (4 * 3 + 1) + 6 * (2 * 3 + 1)  # judged + 2 copies per kept
    with pytest.raises(InputError, match="no grasps found under"):
        grasp_files([a, tmp_path / "missing"])


def test_sibling_top1_and_the_ranking_loss():
    from model.classifier.train import sibling_rank_loss, sibling_top1

    scores = np.array([0.9, 0.1, 0.5, 0.2, 0.3, 0.7, 0.0])
    labels = np.array([0, 1, 1, 0, 1, 0, -1])
    groups = np.array([0, 0, 0, 1, 1, 2, 2])  # group 2 has one known label: not counted
    top, rand, n = sibling_top1(scores, labels, groups)
    assert n == 2 and top == pytest.approx((0 + 1) / 2) and rand == pytest.approx((2 / 3 + 1 / 2) / 2)
    z = torch.tensor([2.0, 0.0, 1.0, -1.0], requires_grad=True)
    y, g = torch.tensor([1.0, 0.0, 0.0, -1.0]), torch.tensor([0, 0, 1, 0])
    loss = sibling_rank_loss(z, y, g)  # one pair: 0 (y=1) over 1 (y=0); 2 is another group, 3 unknown
    assert loss.item() == pytest.approx(float(torch.nn.functional.softplus(torch.tensor(-2.0))))
    loss.backward()
    assert z.grad[2] == 0 and z.grad[3] == 0 and z.grad[0] < 0 < z.grad[1]
    assert sibling_rank_loss(z, torch.tensor([1.0, 1.0, 0.0, 0.0]), torch.tensor([0, 0, 1, 1])).item() == 0.0


def _one_epoch(data, **kw) -> ClassifierTrainConfig:
    """One epoch of a tiny classifier with the hold head on the run in ``data`` (into data/run)."""
    return _config(data, data / "run", hand_points=16, object_points=32, network=HOLDS, **{"val_fraction": 0.1, **kw})


def test_ranking_batches_hold_whole_attempts(tmp_path, hand):
    from model.classifier.dataset import GraspDataset, GroupBatchSampler

    asset, layer = hand
    _write_holds(tmp_path, n_objects=4)
    files = sorted((tmp_path / "grasps").glob("*.npz")) + sorted((tmp_path / "negatives").glob("*.npz"))
    # Name files as the engine does (<attempt>_r<rank>), two attempts per object.
    for f in files:
        o, k = f.stem.split("_")
        f.rename(f.with_name(f"{o}_{int(k) % 2}_r{k}.npz"))
    files = sorted((tmp_path / "grasps").glob("*.npz")) + sorted((tmp_path / "negatives").glob("*.npz"))
    ex = build_examples(files, layer, hand_point_ids(asset.v_template, 16), perturbed_per_positive=1, seed=0)
    ds = GraspDataset(ex, 32)
    assert len(set(ds.groups.tolist())) == 8  # 4 objects x 2 attempts
    batches = list(GroupBatchSampler(ds.groups, 6, torch.Generator().manual_seed(0)))
    assert sorted(i for b in batches for i in b) == list(range(len(ex)))  # every example once
    for b in batches:
        in_batch = set(ds.groups[b].tolist())
        assert all(set(np.flatnonzero(ds.groups == gid).tolist()) <= set(b) for gid in in_batch)  # whole groups
    m = train_classifier(_one_epoch(tmp_path, val_fraction=0.3, rank_weight=1.0))
    assert np.isfinite(m["train_loss"]) and m["val_sibling_groups"] >= 1 and 0 <= m["val_sibling_top1"] <= 1


def test_partial_views_judge_an_attempt_on_one_completed_view(tmp_path, hand):
    """With partial views, an attempt's grasps are shown a one-sided view of their object and its
    guessed back, the same view for every grasp of the attempt in an epoch, hand and view centred
    at the view's centroid; labels do not change; training logs the view metrics and picks the
    epoch on both."""
    from model.classifier.dataset import GraspDataset, group_views

    asset, layer = hand
    _write_holds(tmp_path, n_objects=3)
    files = sorted((tmp_path / "grasps").glob("*.npz")) + sorted((tmp_path / "negatives").glob("*.npz"))
    ex = build_examples(files, layer, hand_point_ids(asset.v_template, 16), perturbed_per_positive=1, seed=0)
    whole = GraspDataset(ex, 64)
    views = group_views(ex, whole.groups, copies=2, seed=0)
    assert set(views) == set(whole.groups.tolist()) and all(len(v) == 2 for v in views.values())
    g0 = int(whole.groups[0])
    v = views[g0][0]
    # A view is the near side (fewer points than the 300 of the sphere) and as many guessed back points,
    # most on the sphere the cloud came from (a few are the view's strays).
    assert len(v) < 2 * 300 and len(v) % 2 == 0
    radius = float(np.median(np.linalg.norm(ex[0].points, axis=1)))
    assert np.median(np.abs(np.linalg.norm(v, axis=1) - radius)) < 0.004  # 1-2 mm of depth noise
    ds = GraspDataset(ex, 64, augment=False, views=views, partial=1.0)
    siblings = np.flatnonzero(ds.groups == g0)
    assert len(siblings) >= 2
    items = [ds[i] for i in siblings]
    for i, (h, _, y, hold, _) in zip(siblings, items, strict=True):
        shift = ex[i].hand - h.numpy()
        assert np.allclose(shift, shift[0], atol=1e-6)  # the hand only re-centred
        c = shift[0]
        assert any(np.allclose(c, w.mean(0), atol=1e-6) for w in views[g0])  # at the view's centroid
        assert y.item() == ex[i].label and hold.item() == ex[i].hold
    assert np.allclose(items[0][0].numpy() - ex[siblings[0]].hand, items[1][0].numpy() - ex[siblings[1]].hand)
    # partial 0 leaves the whole cloud.
    h, o, *_ = GraspDataset(ex, 64, views=views, partial=0.0)[siblings[0]]
    assert np.allclose(h.numpy(), ex[siblings[0]].hand)
    m = train_classifier(_one_epoch(tmp_path, val_fraction=0.34, partial_views=0.5))
    assert 0 <= m["view_val_accuracy"] <= 1 and "view_val_hold_auc" in m
    with pytest.raises(InputError, match="partial_views"):
        ClassifierTrainConfig(data_dir="d", out_dir="o", partial_views=1.5)
