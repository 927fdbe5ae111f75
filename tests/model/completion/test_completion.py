import json

import numpy as np
import pytest
import torch
import trimesh

from model.completion.dataset import CARD_NAME, ViewDataConfig, load_views, make_views, view_example
from model.completion.features import depths_from_thickness, radial_bands, view_features
from model.completion.network import BackDepthNet, CompletionConfig
from model.completion.train import CompletionTrainConfig, _turn, train_completion
from model.completion.weights import LearnedCompletion, save_weights
from model.dcog.occlusion import MIN_THICKNESS_M, back_depths, camera_frame, ray_completion
from model.errors import InputError
from model.objects.views import camera_view
from model.weights.completion_card import publish_completion

SMALL = ViewDataConfig(points=600, keep=128, views_per_object=2)


def _view(mesh, camera, n=1500, seed=1):
    v = camera_view(mesh, n, seed=seed, camera=np.array(camera))
    return v, camera_frame(v.points, v.camera)[1]


def test_radial_bands_split_a_view_into_thirds_from_its_outline_inwards():
    v = camera_view(trimesh.creation.icosphere(3, 0.04), 3000, seed=0, camera=np.array([0.0, 0.0, 0.3]))
    _, q = camera_frame(v.points, v.camera)
    band = radial_bands(q)
    np.testing.assert_allclose(np.bincount(band, minlength=3) / len(q), 1 / 3, atol=0.02)
    # Seen square on, a sphere's centre is the middle of the image: the bands are rings about it.
    r = np.linalg.norm(q[:, :2] / q[:, 2:], axis=1)
    assert np.median(r[band == 0]) > np.median(r[band == 1]) > np.median(r[band == 2])
    assert np.percentile(r[band == 0], 5) > np.percentile(r[band == 2], 95)


def test_features_read_a_view_the_same_at_any_size_and_in_any_unit():
    v, q = _view(trimesh.creation.cylinder(0.03, 0.1), [0.3, 0.1, 0.05])
    a, b, mm = view_features(q), view_features(2 * q), view_features(1000 * q, 0.001)
    np.testing.assert_allclose(a.features, mm.features, atol=1e-5)
    # twice the size reads the same, but for the guess's 5 mm floor, which is in metres
    np.testing.assert_allclose(a.features[:, :6], b.features[:, :6], atol=1e-5)
    free = a.features[:, -1] * a.scale > 2 * MIN_THICKNESS_M
    assert free.mean() > 0.5
    np.testing.assert_allclose(a.features[free, -1], b.features[free, -1], atol=1e-5)
    assert b.scale == pytest.approx(2 * a.scale)
    # the last feature is the rim sphere's thickness; turned back into depths it is that guess
    np.testing.assert_allclose(depths_from_thickness(a.features[:, -1], a), back_depths(q), atol=1e-6)


def test_a_thickness_turns_into_a_depth_at_least_the_minimum_behind_the_point():
    v, q = _view(trimesh.creation.icosphere(3, 0.04), [0.0, 0.2, 0.1])
    vf = view_features(q)
    d = depths_from_thickness(np.zeros(len(q)), vf)
    np.testing.assert_allclose(d, vf.dist + MIN_THICKNESS_M)


def test_a_sphere_views_truth_is_its_chord_along_each_ray():
    ex = view_example("prim/sphere_d060mm", 7, ViewDataConfig(points=800, keep=200))
    known = np.isfinite(ex["thickness"])
    assert known.mean() > 0.9  # strays and misses aside, every ray has its truth
    thickness_m = ex["thickness"][known] * float(ex["scale"])
    # a random scale is drawn, but no chord of a sphere is longer than its diameter (scaled at most 2x)
    assert (thickness_m >= -1e-6).all() and thickness_m.max() < 0.13
    # on a sphere the rim-sphere guess is right wherever the camera saw the rim
    guess = ex["features"][known, -1]
    assert np.median(np.abs(guess - ex["thickness"][known])) < 0.15


def test_views_are_written_once_and_a_run_resumes(tmp_path):
    ids = ["prim/box_050x050x050mm", "prim/sphere_d040mm"]
    card = make_views(ids, SMALL, tmp_path)
    assert card["views"] == 4
    first = {f.name: f.stat().st_mtime_ns for f in (tmp_path / "views").iterdir()}
    make_views(ids, SMALL, tmp_path)  # nothing left to do
    assert {f.name: f.stat().st_mtime_ns for f in (tmp_path / "views").iterdir()} == first
    views = load_views(tmp_path)
    assert {v["object_id"] for v in views} == set(ids)
    assert all(v["features"].shape == (128, 7) for v in views)
    # the same seed makes the same view
    assert json.loads((tmp_path / CARD_NAME).read_text())["views"] == 4
    np.testing.assert_array_equal(
        view_example(ids[0], 5, SMALL)["features"], view_example(ids[0], 5, SMALL)["features"]
    )
    with pytest.raises(InputError, match="made with"):
        make_views(ids, ViewDataConfig(points=600, keep=64), tmp_path)
    with pytest.raises(InputError, match="no views"):
        load_views(tmp_path / "empty")


def test_turning_a_view_about_the_camera_axis_keeps_depths_and_guesses():
    x = torch.randn(3, 50, 7)
    y = _turn(x, torch.Generator().manual_seed(0))
    np.testing.assert_allclose(y[..., 2], x[..., 2])
    np.testing.assert_allclose(y[..., 5:], x[..., 5:])
    np.testing.assert_allclose(y[..., 0:3].norm(dim=-1), x[..., 0:3].norm(dim=-1), rtol=1e-5)
    np.testing.assert_allclose(y[..., 3:6].norm(dim=-1), x[..., 3:6].norm(dim=-1), rtol=1e-5)


def test_training_keeps_its_best_epoch_and_the_weights_guess_a_back(tmp_path):
    # prim/sphere_d040mm is a validation object under the shared split; the boxes train
    ids = ["prim/box_050x050x050mm", "prim/box_060x060x060mm", "prim/sphere_d040mm"]
    from model.data.splits import is_validation_object

    assert [is_validation_object(i, 0.5) for i in ids].count(True) in (1, 2)
    make_views(ids, SMALL, tmp_path / "views")
    s = train_completion(
        [tmp_path / "views"], tmp_path / "run", CompletionTrainConfig(epochs=2, batch_size=2, val_fraction=0.5)
    )
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2]
    assert s["best"]["val_error"] == min(r["val_error"] for r in log)
    guess = LearnedCompletion.load(tmp_path / "run" / "best.pt")
    v, q = _view(trimesh.creation.box((0.05, 0.04, 0.03)), [0.2, 0.15, 0.1], n=800)
    d = guess.back_depths(q)
    dist = np.linalg.norm(q, axis=1)
    assert d.shape == (len(q),) and (d >= dist + MIN_THICKNESS_M - 1e-9).all()
    np.testing.assert_allclose(guess.back_depths(q), d)  # the same answer every time
    np.testing.assert_allclose(guess.back_depths(q * 1000, 0.001), d * 1000, rtol=1e-4)
    back = ray_completion(v.points, v.camera, guess=guess)
    np.testing.assert_allclose(np.linalg.norm(back - v.camera, axis=1), d, rtol=1e-6)
    # published with a card that names how it was made and what it measured
    card = publish_completion([tmp_path / "views"], tmp_path / "run", tmp_path / "dest", ["a note"]).read_text()
    assert LearnedCompletion.load(tmp_path / "dest" / "completion.pt").model.cfg == guess.model.cfg
    assert "graingrasp train completion-views --out VIEWS --views-per-object 2 --seed 0" in card
    assert "graingrasp train completion --data VIEWS --out runs/completion --epochs 2 --batch-size 2" in card
    assert f"epoch {s['best']['epoch']} of 2" in card and f"{s['best']['val_error']:.3f}" in card and "- a note" in card
    with pytest.raises(InputError, match="best.pt"):
        publish_completion([tmp_path / "views"], tmp_path / "nothing", tmp_path / "dest")


def test_neighbourhoods_leave_the_point_itself_out():
    from model.completion.network import neighbours

    ref = torch.tensor([[[0.0, 0, 0], [1, 0, 0], [3, 0, 0], [0, 2, 0]]])
    idx = neighbours(ref, ref, 2)[0]
    assert [set(r.tolist()) for r in idx] == [{1, 3}, {0, 2}, {1, 0}, {0, 1}]
    # a query off the shape's points reads its own nearest ones
    assert set(neighbours(torch.tensor([[[2.9, 0.0, 0]]]), ref, 2)[0, 0].tolist()) == {2, 1}


def test_a_local_network_answers_a_shape_point_the_same_as_any_other(tmp_path):
    torch.manual_seed(0)
    model = BackDepthNet(CompletionConfig(local_k=8)).eval()
    x = torch.randn(1, 300, 7)
    with torch.no_grad():
        alone = model(x[:, :100])
        within = model(x, x[:, :100])[:, :100]
        moved = model(x[:, :100] + torch.tensor([0, 0, 0, 0, 0, 0, 0.5]))  # a thicker guess
    np.testing.assert_allclose(within, alone, atol=1e-6)
    assert not torch.allclose(moved, alone)
    save_weights(tmp_path / "local.pt", model)
    loaded = LearnedCompletion.load(tmp_path / "local.pt").model
    assert loaded.cfg.local_k == 8
    with torch.no_grad():
        np.testing.assert_allclose(loaded(x[:, :100]), alone, atol=1e-6)


def test_turned_reads_of_a_view_are_averaged():
    from model.completion.features import turned

    torch.manual_seed(0)
    model = BackDepthNet(CompletionConfig(local_k=8)).eval()
    v, q = _view(trimesh.creation.box((0.05, 0.04, 0.03)), [0.2, 0.15, 0.1], n=400)
    vf = view_features(q)
    x = torch.as_tensor(vf.features)[None]
    with torch.no_grad():
        reads = [model(turned(x, torch.tensor([a]), torch.tensor([m])))[0] for a, m in ((0.0, False), (np.pi, True))]
    two = LearnedCompletion(model, turns=2).back_depths(q)
    np.testing.assert_allclose(two, depths_from_thickness(torch.stack(reads).mean(0).numpy(), vf), rtol=1e-5)
    one = LearnedCompletion(model).back_depths(q)
    np.testing.assert_allclose(one, depths_from_thickness(reads[0].numpy(), vf), rtol=1e-5)
    with pytest.raises(InputError, match="turns"):
        LearnedCompletion(model, turns=0)


def test_a_local_network_trains_and_its_card_names_the_neighbours(tmp_path):
    ids = ["prim/box_050x050x050mm", "prim/box_060x060x060mm", "prim/sphere_d040mm"]
    make_views(ids, SMALL, tmp_path / "views")
    s = train_completion(
        [tmp_path / "views"],
        tmp_path / "run",
        CompletionTrainConfig(epochs=1, batch_size=2, val_fraction=0.5, quantile=0.7),
        CompletionConfig(local_k=6, local_dims=(16, 16)),
    )
    assert s["network"]["local_k"] == 6 and np.isfinite(s["best"]["val_error"])
    card = publish_completion([tmp_path / "views"], tmp_path / "run", tmp_path / "dest", turns=4).read_text()
    assert "--epochs 1 --batch-size 2 --lr 0.001 --seed 0 --quantile 0.7 --local-k 6" in card
    assert "an edge layer over each point's 6 nearest points" in card and "each view 4 times" in card
    assert "pinball loss at quantile 0.7 (a too-shallow back costs 2.33x a too-deep one)" in card
    assert "publish-completion --views VIEWS --run runs/completion --turns 4" in card
    # the shipped file reads four turns unless told otherwise
    assert LearnedCompletion.load(tmp_path / "dest" / "completion.pt").turns == 4
    assert LearnedCompletion.load(tmp_path / "dest" / "completion.pt", turns=1).turns == 1
    assert LearnedCompletion.load(tmp_path / "run" / "best.pt").turns == 1
    with pytest.raises(InputError, match="turns"):
        publish_completion([tmp_path / "views"], tmp_path / "run", tmp_path / "dest", turns=0)


def test_the_quantile_loss_costs_a_shallow_back_more_than_a_deep_one():
    from model.completion.train import pinball

    truth, pred = torch.tensor([1.0, 0.0, 0.3]), torch.tensor([0.0, 1.0, 0.3])
    np.testing.assert_allclose(pinball(pred, truth, 0.5), (pred - truth).abs())
    np.testing.assert_allclose(pinball(pred, truth, 0.7), [1.4, 0.6, 0.0], rtol=1e-6)
    # the constant that minimises it is the quantile of the truths
    t = torch.linspace(0, 1, 101)
    c = torch.linspace(0, 1, 201)
    costs = torch.stack([pinball(ci.expand_as(t), t, 0.7).mean() for ci in c])
    assert float(c[costs.argmin()]) == pytest.approx(0.7, abs=0.01)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(InputError, match="quantile"):
            CompletionTrainConfig(quantile=bad)


def test_a_foreign_or_broken_weights_file_is_refused(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError):
        LearnedCompletion.load(bad)
    path = tmp_path / "ok.pt"
    save_weights(path, BackDepthNet(CompletionConfig(point_dims=(8, 16), global_dims=(16,), head_dims=(16,))))
    assert LearnedCompletion.load(path).model.cfg.point_dims == (8, 16)


def test_the_shipped_network_guesses_unseen_backs_better_than_the_rim_sphere():
    from model.objects.views import exit_distances
    from model.weights import shipped_weights

    guess = LearnedCompletion.load(shipped_weights("completion"))
    ell = trimesh.util.concatenate(
        [
            trimesh.creation.box((0.12, 0.03, 0.03)),
            trimesh.creation.box((0.03, 0.03, 0.09), [[1, 0, 0, 0.045], [0, 1, 0, 0], [0, 0, 1, 0.045], [0, 0, 0, 1]]),
        ]
    )
    tilt = trimesh.transformations.rotation_matrix(0.5, [0.2, 1, 0.4])
    shapes = [
        (ell, [0.3, 0.2, 0.1]),
        (ell, [-0.1, 0.35, -0.2]),
        (trimesh.creation.box((0.14, 0.06, 0.02)).apply_transform(tilt), [0.1, 0.3, 0.25]),
        (trimesh.creation.annulus(0.02, 0.04, 0.05), [0.25, 0.05, 0.2]),  # a ring: a hole the rim cannot see
        (trimesh.creation.capsule(0.1, 0.025).apply_transform(tilt), [-0.3, 0.1, 0.15]),
    ]
    rim_err, learned_err = [], []
    for k, (mesh, camera) in enumerate(shapes):
        view = camera_view(mesh, 3000, seed=k, camera=np.array(camera))
        far = exit_distances(mesh, view.camera, view.points[::5])
        for out, g in ((rim_err, None), (learned_err, guess)):
            back = ray_completion(view.points, view.camera, guess=g)[::5]
            out.append(np.nanmedian(np.abs(np.linalg.norm(back - view.camera, axis=1) - far)))
    rim_err, learned_err = np.array(rim_err), np.array(learned_err)
    assert np.median(learned_err) < 0.75 * np.median(rim_err), (rim_err, learned_err)
    assert (learned_err < rim_err + 0.002).all(), (rim_err, learned_err)
