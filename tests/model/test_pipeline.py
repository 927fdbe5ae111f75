"""The pipeline: CVAE maps (seeded, several z), the geometric fallback, which fingers a map
enables, E_net only for the hand the classifier was trained on, and grasps from predicted maps."""

import numpy as np
import pytest
import torch
import trimesh

from model.classifier.network import ClassifierConfig, GraspClassifier
from model.classifier.weights import TrainedClassifier
from model.cloud_options import CloudOptions
from model.completion.weights import LearnedCompletion
from model.cvae.network import ContactCVAE, CVAEConfig
from model.dcog.config import PAPER_NET_WEIGHT, DCoGConfig, EnergyWeights
from model.errors import InputError
from model.pipeline import GraspPipeline, fingers_present, weights_for_map

SMALL = CVAEConfig(point_dims=(8, 16), global_dims=(16,), emb_dim=4, encoder_dims=(16,), latent=4, decoder_dims=(16,))


@pytest.fixture(scope="module")
def cloud():
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.1)), 800, seed=0)
    return np.asarray(pts) + [0.3, -0.1, 0.2]


def _cvae(seed=0):
    torch.manual_seed(seed)
    net = ContactCVAE(SMALL)
    # Sharpen an untrained network (nearly one class everywhere) so that z and position matter.
    with torch.no_grad():
        net.decoder[0].weight[:, : SMALL.latent].mul_(20)
        net.head.weight.mul_(30)
    return net


def test_weights_for_map_drops_absent_fingers():
    lab = np.array([0, 1, 1, 3, 0, 5])
    assert fingers_present(lab) == (True, False, True, False, True)
    w, notes = weights_for_map(lab, (1.0, 1.0, 2.0, 1.0, 0.0))
    assert w == (1.0, 0.0, 2.0, 0.0, 0.0) and "index, ring" in notes[0]
    assert weights_for_map(lab, (1.0, 0.0, 1.0, 0.0, 1.0))[1] == []


def test_contact_maps_seeded_diverse_and_frame_free(asset, cloud):
    pipe = GraspPipeline(asset, _cvae())
    a = pipe.contact_maps(cloud, n_samples=4, seed=3)
    b = pipe.contact_maps(cloud, n_samples=4, seed=3)
    assert a.source == "cvae" and a.labels.shape == (4, 800) and a.labels.dtype == np.int64
    np.testing.assert_array_equal(a.labels, b.labels)
    assert len({row.tobytes() for row in a.labels}) > 1  # different z, different maps
    # Units and position cross the boundary: the same cloud in cm, shifted, gives the same maps.
    c = pipe.contact_maps(cloud * 100.0, units="cm", n_samples=4, seed=3)
    assert np.mean(c.labels == a.labels) > 0.99
    geo = pipe.contact_maps(cloud, n_samples=2, source="geometric")
    assert geo.source == "geometric" and geo.labels.shape == (2, 800)
    with pytest.raises(InputError, match="n_samples"):
        pipe.contact_maps(cloud, n_samples=0)
    with pytest.raises(InputError, match="map source"):
        pipe.contact_maps(cloud, source="oracle")
    # Temperature 0 draws the prior's mode every time: one map, whatever the sample.
    cold = pipe.contact_maps(cloud, n_samples=3, seed=3, temperature=0.0).labels
    assert len({row.tobytes() for row in cold}) == 1
    for bad in (-0.5, float("nan")):
        with pytest.raises(InputError, match="temperature"):
            pipe.contact_maps(cloud, temperature=bad)
    fallback = GraspPipeline(asset).contact_maps(cloud)
    assert fallback.source == "geometric" and "no CVAE" in fallback.notes[0]
    for bad in (cloud[:, :2], [["a", "b", "c"]] * 20):  # checked before the left hand's mirroring
        with pytest.raises(InputError, match="points"):
            pipe.contact_maps(bad, hand="left")


def test_classifier_only_for_its_hand(asset):
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,)))
    ok = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    assert GraspPipeline(asset, classifier=ok).classifier is ok
    other = TrainedClassifier(net, np.arange(0, 700, 7), 128, {"name": "mano", "hash": "0123456789abcdef"})
    pipe = GraspPipeline(asset, classifier=other)
    assert pipe.classifier is None and "E_net is off" in pipe.notes[0]


def test_grasp_from_a_predicted_map(asset, cloud):
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,)))
    clf = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    pipe = GraspPipeline(asset, _cvae(), clf)
    cfg = DCoGConfig(iterations=8, directions=2, seed=5, weights=EnergyWeights(net=PAPER_NET_WEIGHT))
    res = pipe.run(cloud, config=cfg, source="cvae")
    assert res.contact_source == "cvae" and res.contact_map.shape == (800,)
    np.testing.assert_array_equal(res.contact_map, pipe.contact_maps(cloud, seed=5).labels[0])
    present = fingers_present(res.contact_map)
    assert (np.abs(res.best.vertices.mean(0) - cloud.mean(0)) < 0.2).all()
    assert all(("no points to" in n) for n in res.notes) or all(present)
    assert res.best.energies["net"] > 0  # the classifier ran
    assert res.finger_weights == tuple(1.0 if p else 0.0 for p in present)
    with pytest.raises(InputError, match="finger weight is non-zero"):
        pipe.run(cloud, config=cfg, contact_map=np.zeros(800, dtype=int) + 1)  # a given map is checked
    given = pipe.run(
        cloud, config=cfg.with_(finger_weights=res.finger_weights), contact_map=res.contact_map, use_net=False
    )
    assert given.contact_source == "given" and given.best.energies["net"] == 0
    # E_net is off by default: the classifier is there for ranking, DCoG runs without it.
    plain = pipe.run(cloud, config=DCoGConfig(iterations=8, directions=2, seed=5))
    assert plain.best.energies["net"] == 0 and not any("E_net" in n for n in plain.notes)
    # Asked for without a classifier, it says it is off.
    alone = GraspPipeline(asset, _cvae()).run(cloud, config=cfg)
    assert alone.best.energies["net"] == 0 and "E_net is off: no classifier loaded" in alone.notes


def test_every_weighted_finger_gets_points_in_every_draw(asset):
    """On a small box the shipped CVAE's per-point argmax gives some draws no finger at all; the
    pipeline's maps give every finger with a non-zero weight points, and a zero-weight finger none."""
    from model.cvae.weights import load_weights
    from model.weights import shipped_weights

    pipe = GraspPipeline(asset, load_weights(shipped_weights("cvae")))
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.08)), 500, seed=0)
    pts = np.asarray(pts)
    xyz = torch.as_tensor(pts - pts.mean(0), dtype=torch.float32)
    argmax = pipe.cvae.sample_logits(xyz, 32, generator=torch.Generator().manual_seed(0)).argmax(1).numpy()
    assert sum(not all(fingers_present(m)) for m in argmax) >= 4, "the argmax no longer drops fingers"
    maps = pipe.contact_maps(pts, n_samples=32).labels
    assert all(all(fingers_present(m)) for m in maps)
    no_ring = pipe.contact_maps(pts, n_samples=8, finger_weights=(1.0, 1.0, 2.0, 0.0, 1.0)).labels
    assert [fingers_present(m) for m in no_ring] == [(True, True, True, False, True)] * 8
    geo = pipe.contact_maps(pts, n_samples=2, source="geometric", finger_weights=(1.0, 0.0, 0.0, 0.0, 1.0)).labels
    assert [fingers_present(m) for m in geo] == [(True, False, False, False, True)] * 2
    res = pipe.run(pts, config=DCoGConfig(iterations=4, directions=1, seed=3, finger_weights=(1, 1, 1, 0, 0)))
    assert fingers_present(res.contact_map) == (True, True, True, False, False)
    assert res.finger_weights == (1.0, 1.0, 1.0, 0.0, 0.0)
    with pytest.raises(InputError, match="all 0"):
        pipe.contact_maps(pts, finger_weights=(0.0,) * 5)


def test_grasp_pools_n_maps_into_one_ranked_result(asset, cloud):
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
    clf = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    pipe = GraspPipeline(asset, _cvae(), clf)
    cfg = DCoGConfig(iterations=6, directions=2, seed=3)
    steps = []
    g = pipe.grasp(cloud * 1000.0, "mm", cfg, n_samples=3, progress=lambda d, n: steps.append((d, n)))
    assert len(g.runs) == 3 and len(g.candidates) == 6
    assert [c.rank for c in g.candidates] == list(range(6))
    # Each sample's candidates stay together, the samples in the hold head's order.
    samples = [c.sample for c in g.candidates]
    assert sorted(set(samples)) == [0, 1, 2] and samples == sorted(samples, key=samples.index)
    order = list(dict.fromkeys(samples))
    answers = [g.candidates[samples.index(s)].hold_probability for s in order]
    assert answers == sorted(answers, reverse=True)
    assert all(0 < c.classifier_probability <= 1 and 0 < c.hold_probability < 1 for c in g.candidates)
    # Sample s is the single run with seed + s, and the answer is its run's first candidate.
    s1 = pipe.run(cloud * 1000.0, "mm", cfg.with_(seed=4))
    np.testing.assert_array_equal(g.runs[1].contact_map, s1.contact_map)
    np.testing.assert_allclose(g.runs[1].best.vertices, s1.best.vertices, atol=1e-3)  # mm
    assert g.best.candidate is g.run.candidates[0] and g.contact_map is g.run.contact_map
    assert g.units == "mm" and g.vertices.shape == (len(asset.v_template), 3)
    # Joints in the cloud's units: its fingertips lie on the answer's tip vertices.
    np.testing.assert_allclose(g.joints[16:], g.vertices[asset.tip_vertex_ids], atol=1e-3)
    assert steps[-1] == (18, 18) and steps == sorted(steps)
    assert g.timings["total_s"] >= g.timings["optimize_s"] > 0
    with pytest.raises(InputError, match="n_samples"):
        pipe.grasp(cloud, config=cfg, n_samples=0)


def test_one_map_with_no_natural_answer_draws_a_second(asset, cloud):
    """Three iterations leave every hand short of the box, so no answer is natural: a
    single-map request then grasps sample 1's map too, the run n_samples=2 would make second,
    and keeps the first answer when the second has no natural one either."""
    torch.manual_seed(0)
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
    clf = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    pipe = GraspPipeline(asset, None, clf)
    cfg = DCoGConfig(iterations=3, directions=2, seed=3)
    steps = []
    g = pipe.grasp(cloud, config=cfg, progress=lambda d, n: steps.append((d, n)))
    assert [r.answer_natural for r in g.runs] == [False, False]
    two = pipe.grasp(cloud, config=cfg, n_samples=2)
    np.testing.assert_array_equal(g.runs[1].contact_map, two.runs[1].contact_map)
    np.testing.assert_allclose(g.runs[1].best.vertices, two.runs[1].best.vertices, atol=1e-9)
    assert g.best.sample == 0 and [c.sample for c in g.candidates] == [0, 0, 1, 1]
    assert "second map was drawn" in g.notes[0] and "first answer stands" in g.notes[0]
    # The total counts the second map from the start, so the fraction only rises.
    assert steps[-1] == (6, 6) and (3, 6) in steps and steps == sorted(steps)
    assert g.timings["optimize_s"] == pytest.approx(sum(r.timings["optimize_s"] for r in g.runs))
    # A given map or DCoG's answer rule: one run, as asked.
    assert len(pipe.grasp(cloud, config=cfg, contact_map=g.runs[0].contact_map).runs) == 1
    steps.clear()
    dcog = pipe.grasp(cloud, config=cfg, answer="dcog", progress=lambda d, n: steps.append((d, n)))
    assert len(dcog.runs) == 1 and dcog.runs[0].answer_natural is None and steps[-1] == (3, 3)
    # One request's notes, not two samples'.
    assert not any(n.startswith("sample ") for n in g.notes)


def test_a_natural_second_map_answers_and_no_judge_means_no_second_map(asset, cloud, monkeypatch):
    import model.pipeline as pipeline_module

    torch.manual_seed(0)
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
    clf = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    cfg = DCoGConfig(iterations=3, directions=2, seed=3)
    # As if the second map's answer were natural and the first's not: the second answers.
    monkeypatch.setattr(pipeline_module, "second_map_order", lambda first, second: [1, 0])
    g = GraspPipeline(asset, None, clf).grasp(cloud, config=cfg)
    assert g.best.sample == 1 and g.run is g.runs[1] and g.notes[0].endswith("its natural grasp answers")
    # No classifier to judge the answer: one map, and its progress ends at half the total.
    steps = []
    alone = GraspPipeline(asset).grasp(cloud, config=cfg, progress=lambda d, n: steps.append((d, n)))
    assert len(alone.runs) == 1 and alone.runs[0].answer_natural is None and steps[-1] == (3, 6)


def test_from_weights_is_the_one_constructor(asset, tmp_path):
    from model.completion.shape_prior import ShapePriorCompletion

    shipped = GraspPipeline.from_weights(asset)
    assert shipped.cvae is not None and shipped.classifier is not None
    assert [w.part for w in shipped.weights] == ["cvae", "classifier", "completion", "classifier_view"]
    assert shipped.view_classifier is not None and shipped.completion is not None
    assert all(len(w.sha256) == 16 and w.parameters > 1000 and w.source == "shipped" for w in shipped.weights)
    # the learned back serves geometric maps too; each part is turned off on its own
    geometric = GraspPipeline.from_weights(asset, None, "none")
    assert geometric.cvae is None and geometric.classifier is None and geometric.completion is not None
    assert [w.part for w in geometric.weights] == ["completion"]
    bare = GraspPipeline.from_weights(asset, None, "none", completion="none", shape_prior="off")
    assert bare.completion is None and bare.weights == []
    # by default a fitted shape stands in for the back where one fits, the completion elsewhere
    assert isinstance(shipped.completion, ShapePriorCompletion)
    assert isinstance(shipped.completion.fallback, LearnedCompletion)
    rim = GraspPipeline.from_weights(asset, None, "none", completion="none")
    assert isinstance(rim.completion, ShapePriorCompletion) and rim.completion.fallback is None
    bad = tmp_path / "cvae.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError):
        GraspPipeline.from_weights(asset, bad, None)


def test_outliers_are_dropped_and_the_map_keeps_every_input_point(asset, cloud):
    pipe = GraspPipeline(asset, _cvae())
    rng = np.random.default_rng(0)
    lo, hi = cloud.min(0), cloud.max(0)
    strays = (lo + hi) / 2 + (rng.random((40, 3)) - 0.5) * 2 * (hi - lo)
    noisy = np.concatenate([cloud, strays])
    maps = pipe.contact_maps(noisy, n_samples=2)
    assert maps.labels.shape == (2, 840) and any("dropped as outliers" in n for n in maps.notes)
    res = pipe.run(noisy, config=DCoGConfig(iterations=4, directions=1))
    assert len(res.contact_map) == 840 and res.kept is not None and res.kept[:800].all()
    assert (res.contact_map[~res.kept] == 0).all() and len(res.cloud) == res.kept.sum()
    kept_all = pipe.contact_maps(noisy, n_samples=1, cloud=CloudOptions(remove_outliers=False))
    assert not any("outliers" in n for n in kept_all.notes)
    clean = pipe.run(cloud, config=DCoGConfig(iterations=4, directions=1))
    assert clean.kept is None and clean.cloud is None  # a clean cloud is grasped as given


def test_a_camera_adds_the_guessed_back_and_keeps_the_map_to_the_seen_points(asset):
    from model.dcog.scene import Scene
    from model.objects.views import camera_view

    view = camera_view(trimesh.creation.cylinder(0.03, 0.1), 600, seed=2, camera=np.array([0.3, 0.1, 0.05]))
    pipe = GraspPipeline(asset, _cvae())
    g = pipe.grasp(
        view.points, config=DCoGConfig(iterations=6, directions=2), cloud=CloudOptions(Scene.of(camera=view.camera))
    )
    run = g.run
    assert run.contact_map.shape == (600,) and run.cloud.shape == (1200, 3)
    assert any("points on a guessed far side stand in for the unseen back" in n for n in g.notes)
    assert np.allclose(run.cloud[:600], view.points)


def test_a_learned_completion_guesses_the_back_a_camera_view_is_grasped_with(asset):
    from model.completion.network import BackDepthNet, CompletionConfig
    from model.completion.weights import LearnedCompletion
    from model.dcog.occlusion import ray_completion
    from model.dcog.scene import Scene
    from model.objects.views import camera_view

    torch.manual_seed(0)
    guess = LearnedCompletion(BackDepthNet(CompletionConfig(point_dims=(8, 16), global_dims=(16,), head_dims=(16,))))
    view = camera_view(trimesh.creation.cylinder(0.03, 0.1), 600, seed=2, camera=np.array([0.3, 0.1, 0.05]))
    pipe = GraspPipeline(asset, _cvae(), completion=guess)
    cfg = DCoGConfig(iterations=6, directions=2)
    run = pipe.run(view.points, config=cfg, cloud=CloudOptions(Scene.of(camera=view.camera)))
    learned = ray_completion(view.points, view.camera, guess=guess)
    np.testing.assert_allclose(run.cloud[600:], learned, atol=1e-9)
    assert np.abs(learned - ray_completion(view.points, view.camera)).max() > 1e-3  # not the rim sphere's
    # the maps of /contact_maps read the same completed cloud
    maps = pipe.contact_maps(view.points, cloud=CloudOptions(Scene.of(camera=view.camera)))
    assert maps.labels.shape == (1, 600)


def test_a_shape_prior_guesses_the_back_of_a_can_and_says_so(asset):
    from model.completion.shape_prior import ShapePriorCompletion
    from model.dcog.occlusion import ray_completion
    from model.dcog.scene import Scene
    from model.objects.views import camera_view

    view = camera_view(
        trimesh.creation.cylinder(0.03, 0.1, sections=64), 600, seed=2, camera=np.array([0.3, 0.1, 0.05])
    )
    pipe = GraspPipeline(asset, _cvae(), completion=ShapePriorCompletion())
    g = pipe.grasp(
        view.points, config=DCoGConfig(iterations=4, directions=1), cloud=CloudOptions(Scene.of(camera=view.camera))
    )
    np.testing.assert_allclose(g.run.cloud[600:], ray_completion(view.points, view.camera, guess=pipe.completion))
    fitted = [n for n in g.notes if n.startswith("the view fits a cylinder ")]
    assert len(fitted) == 1 and abs(float(fitted[0].split()[5]) - 60.0) < 0.5, g.notes
    wrapped = GraspPipeline.from_weights(asset, None, None, shape_prior="rays")
    assert isinstance(wrapped.completion, ShapePriorCompletion)
    assert isinstance(wrapped.completion.fallback, LearnedCompletion)
    off = GraspPipeline.from_weights(asset, None, None, shape_prior="off").completion
    assert isinstance(off, LearnedCompletion)
    with pytest.raises(InputError, match="shape_prior must be one of") as e:
        GraspPipeline.from_weights(asset, None, None, shape_prior="cone")
    assert e.value.field == "shape_prior"


def test_a_camera_views_maps_are_drawn_on_the_cloud_with_its_guessed_back(asset, cloud):
    """With a camera the CVAE reads the seen points with their guessed back, in contact_maps and in
    a run alike."""
    from model.dcog.scene import Scene

    pipe = GraspPipeline(asset, _cvae(1))
    seen = cloud[cloud[:, 1] < cloud[:, 1].mean()]
    camera = seen.mean(0) + [0.0, -0.4, 0.1]
    a = pipe.contact_maps(seen, n_samples=2, seed=4, cloud=CloudOptions(Scene.of(camera=camera))).labels
    assert a.shape == (2, len(seen))
    assert not np.array_equal(a, pipe.contact_maps(seen, n_samples=2, seed=4).labels)  # the back is read too
    res = pipe.run(
        seen, config=DCoGConfig(iterations=2, directions=1, seed=4), cloud=CloudOptions(Scene.of(camera=camera))
    )
    np.testing.assert_array_equal(
        res.contact_map, pipe.contact_maps(seen, seed=4, cloud=CloudOptions(Scene.of(camera=camera))).labels[0]
    )


def test_a_view_classifier_scores_the_grasps_of_one_sided_clouds(asset, cloud):
    """With a camera, the answer and every candidate's probabilities come from the view classifier,
    read on the cloud with its guessed back (also when the caller passes the seen points back);
    whole clouds keep the whole-cloud classifier."""
    from model.dcog.scene import Scene
    from model.ranking import candidate_probabilities

    def clf(seed):
        torch.manual_seed(seed)
        net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
        return TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash})

    whole, view = clf(0), clf(1)
    pipe = GraspPipeline(asset, _cvae(), classifier=whole, view_classifier=view)
    assert pipe.judge(True) is view and pipe.judge(False) is whole
    assert GraspPipeline(asset, classifier=whole).judge(True) is whole
    seen = cloud[cloud[:, 1] < cloud[:, 1].mean()]
    camera = seen.mean(0) + [0.0, -0.4, 0.1]
    cfg = DCoGConfig(iterations=4, directions=3, seed=1)
    g = pipe.grasp(seen, config=cfg, cloud=CloudOptions(Scene.of(camera=camera)))
    run = g.runs[0]
    assert run.seen == len(seen) and len(run.cloud) == 2 * len(seen)
    p = candidate_probabilities(view, run.cloud, run, cfg.seed, "hold")
    assert np.allclose([c.hold_probability for c in g.candidates], p)
    assert not np.allclose(p, candidate_probabilities(whole, run.cloud, run, cfg.seed, "hold"))
    # The hold rule's order is the view classifier's on the completed cloud, whatever cloud is passed.
    again, _ = pipe.answer(run, "hold", seen, cfg.seed)
    alive = [c for c in run.candidates if c.pruned_at is None]
    best = max(alive, key=lambda c: p[run.candidates.index(c)])
    assert again.best.direction == best.direction
    plain = pipe.grasp(cloud, config=cfg)
    assert plain.runs[0].seen is None
    q = candidate_probabilities(whole, cloud, plain.runs[0], cfg.seed, "hold")
    assert np.allclose([c.hold_probability for c in plain.candidates if c.sample == 0], q)
