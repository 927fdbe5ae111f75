"""Choosing answers: the hold head among a run's candidates; best-of-n by the classifier, DCoG's rule, fallbacks."""

import numpy as np
import pytest
import torch
import trimesh

from model.classifier.network import ClassifierConfig, GraspClassifier
from model.classifier.weights import TrainedClassifier
from model.dcog.config import DCoGConfig
from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.pipeline import GraspPipeline
from model.ranking import (
    best_of,
    candidate_probabilities,
    choose_answer,
    classifier_probabilities,
    first_natural,
    second_map_order,
    wants_second_map,
)


@pytest.fixture(scope="module")
def runs():
    asset = load_hand_asset("builtin")
    torch.manual_seed(0)
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,)))
    clf = TrainedClassifier(net, np.arange(0, 2000, 20), 128, {"name": "builtin", "hash": asset.hash, "side": "right"})
    pipe = GraspPipeline(asset, None, clf)
    pts = np.asarray(trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.1)), 800, seed=0)[0])
    pts_mm = pts * 1000 + [40.0, -10.0, 5.0]  # the caller's frame and units, not the classifier's
    results = [
        pipe.run(pts_mm, units="mm", config=DCoGConfig(iterations=6, directions=2, seed=s), source="geometric")
        for s in range(4)
    ]
    return pipe, clf, pts_mm, results


def test_the_classifier_rule_picks_its_most_likely_grasp(runs):
    pipe, clf, pts_mm, results = runs
    p = classifier_probabilities(clf, pts_mm, results)
    assert p.shape == (4,) and np.all((p > 0) & (p < 1)) and len(set(np.round(p, 9))) == 4
    order, notes = best_of(results, "classifier", clf, pts_mm)
    assert order[0] == int(np.argmax(p)) and list(order) == list(np.argsort(-p)) and notes == []
    # The same probability DCoG's E_net reads in its own (centred, metre) frame.
    frame = results[0].frame
    pts_m = pts_mm * frame.scale - frame.centroid_m
    hand = results[1].best.vertices * frame.scale - frame.centroid_m
    e = clf.energy(len(pts_m))(
        torch.as_tensor(hand[clf.hand_ids][None], dtype=torch.float32), torch.as_tensor(pts_m, dtype=torch.float32)
    )
    assert p[1] == pytest.approx(float(torch.exp(-e[0])), rel=1e-5)


def test_dcog_rule_and_the_fallback_without_a_classifier(runs):
    _, _, pts_mm, results = runs
    pen = np.array([r.best.energies["pen"] for r in results])
    order, _ = best_of(results, "dcog")
    if (pen > 0).all():
        assert order[0] == int(np.argmin(pen))
    order2, notes = best_of(results, "classifier", None, pts_mm)
    assert list(order2) == list(order) and "DCoG's rule" in notes[0]
    with pytest.raises(InputError, match="rule must be"):
        best_of(results, "vote")


def test_the_hold_rule_reads_the_hold_head_and_falls_back_without_one(runs):
    pipe, clf, pts_mm, results = runs
    order, notes = best_of(results, "hold", clf, pts_mm)  # clf has no hold head
    assert list(order) == list(best_of(results, "classifier", clf, pts_mm)[0]) and "no hold head" in notes[0]
    with pytest.raises(InputError, match="no hold head"):
        classifier_probabilities(clf, pts_mm, results, head="hold")
    torch.manual_seed(1)
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
    held = TrainedClassifier(net, clf.hand_ids, clf.object_points, clf.hand_model)
    p_hold = classifier_probabilities(held, pts_mm, results, head="hold")
    p_success = classifier_probabilities(held, pts_mm, results)
    assert p_hold.shape == (4,) and not np.allclose(p_hold, p_success)
    order, notes = best_of(results, "hold", held, pts_mm)
    assert notes == [] and list(order) == list(np.argsort(-p_hold, kind="stable"))
    # The hold probability is the sigmoid of the second logit at the same inputs as E_net's.
    frame = results[2].frame
    pts_m = pts_mm * frame.scale - frame.centroid_m
    hand = results[2].best.vertices * frame.scale - frame.centroid_m
    e = held.energy(len(pts_m))
    z = net.logits(
        torch.as_tensor(hand[held.hand_ids][None], dtype=torch.float32),
        torch.as_tensor(pts_m, dtype=torch.float32)[e.obj_idx],
    )
    assert p_hold[2] == pytest.approx(float(torch.sigmoid(z[0, 1])), rel=1e-5)


def test_candidate_probabilities_read_every_final_hand(runs):
    _, clf, pts_mm, results = runs
    r = results[0]
    p = candidate_probabilities(clf, pts_mm, r)
    assert p.shape == (len(r.candidates),) and np.all((p > 0) & (p < 1))
    # The answer's probability is the one best-of-n reads for the whole result.
    assert p[0] == pytest.approx(classifier_probabilities(clf, pts_mm, [r])[0], rel=1e-6)
    assert p[1] == pytest.approx(
        classifier_probabilities(
            clf, pts_mm, [results[0].__class__(**{**r.__dict__, "candidates": [r.candidates[1]]})]
        )[0],
        rel=1e-6,
    )
    with pytest.raises(InputError, match="no hold head"):
        candidate_probabilities(clf, pts_mm, r, head="hold")


def test_the_hold_head_chooses_among_the_survivors_and_the_path_follows_it(runs):
    pipe, clf, pts_mm, _ = runs
    torch.manual_seed(2)
    net = GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True))
    held = TrainedClassifier(net, clf.hand_ids, clf.object_points, clf.hand_model)
    cfg = DCoGConfig(iterations=6, directions=4, prune=((3, 2),), trajectory_every=2)
    moved = 0
    for seed in range(3):
        raw = pipe.run(pts_mm, units="mm", config=cfg.with_(seed=seed), source="geometric", answer="dcog")
        assert raw.answer_rule == "dcog"
        chosen, notes = choose_answer(raw, "hold", held, pts_mm, seed)
        assert notes == [] and chosen.answer_rule == "hold"
        # The two survivors first, by the hold head's probability; the pruned two after, in DCoG's order.
        p = candidate_probabilities(held, pts_mm, chosen, seed, "hold")
        assert [c.pruned_at for c in chosen.candidates] == [None, None, 3, 3]
        assert p[0] >= p[1] and [c.rank for c in chosen.candidates] == [0, 1, 2, 3]
        assert [c.direction for c in chosen.candidates[2:]] == [c.direction for c in raw.candidates[2:]]
        assert {c.direction for c in chosen.candidates[:2]} == {c.direction for c in raw.candidates[:2]}
        moved += chosen.best.direction != raw.best.direction
        # The path handed back is the chosen hand's: it ends where that hand ended.
        assert chosen.trajectory.shape == (4, len(chosen.best.vertices), 3)
        np.testing.assert_allclose(chosen.trajectory[-1], chosen.best.vertices, atol=1e-3)
        # The pipeline's default does the same.
        live_pipe = GraspPipeline(pipe.asset, None, held)
        live = live_pipe.run(pts_mm, units="mm", config=cfg.with_(seed=seed), source="geometric")
        natural_first = choose_answer(raw, "hold", held, pts_mm, seed, (pipe.asset, pipe.regions))[0]
        assert [c.direction for c in live.candidates] == [c.direction for c in natural_first.candidates]
    assert moved >= 1  # with these seeds the head overrules DCoG at least once, so the test sees a change
    same, notes = choose_answer(raw, "hold", clf, pts_mm)  # no hold head: DCoG's answer, and a note
    assert same is raw and "no hold head" in notes[0]
    assert choose_answer(raw, "dcog", held, pts_mm) == (raw, [])
    with pytest.raises(InputError, match="answer rule must be"):
        choose_answer(raw, "vote", held, pts_mm)


def test_distinct_grasps_take_the_answer_then_the_best_scored_far_enough_apart():
    from model.ranking import distinct_grasps

    base = np.zeros((5, 3))
    tips = np.stack([base, base + [0.01, 0, 0], base + [0.05, 0, 0], base + [0.03, 0, 0], base + [0.1, 0, 0]])
    scores = [0.2, 0.99, 0.5, 0.7, 0.6]
    finished = [True, True, True, True, False]
    # 1 is 1 cm from the answer (not distinct); 3 (0.7) is 3 cm off, then 2 (0.5) is 2 cm from 3.
    assert distinct_grasps(tips, scores, finished, 4, 0.02) == [0, 3, 2, 4]
    assert distinct_grasps(tips, scores, finished, 2, 0.02) == [0, 3]
    assert distinct_grasps(tips, scores, finished, 4, 0.2) == [0]  # none is 20 cm away
    assert distinct_grasps(tips, [None] * 5, finished, 3, 0.02) == [0, 2, 3]  # unscored: ranked order
    with pytest.raises(InputError):
        distinct_grasps(tips, scores, finished, 0, 0.02)


def test_natural_survivors_come_first_whatever_the_hold_head_says(runs):
    """A pinch of a 2 cm ball (natural by the verdict, judged on the cloud alone) and the same
    hand 6 cm away from it (touching nothing): the pinch answers in either order of DCoG's."""
    from dataclasses import replace

    from model.dcog.generate import ManoParams
    from model.hand.layer import HandLayer
    from tests.model.evaluation.test_naturalness import ex_pinch, posed

    pipe, clf, _, _ = runs
    torch.manual_seed(2)
    held = TrainedClassifier(
        GraspClassifier(ClassifierConfig(point_dims=(8, 16), head_dims=(8,), hold_head=True)),
        clf.hand_ids,
        clf.object_points,
        clf.hand_model,
    )
    ex = ex_pinch(pipe.asset)
    ball = np.asarray(trimesh.sample.sample_surface(ex.mesh, 1500, seed=0)[0])
    raw = pipe.run(ball, config=DCoGConfig(iterations=3, directions=2, prune=()), source="geometric", answer="dcog")
    v, _ = posed(HandLayer(pipe.asset, dtype=torch.float64), ex)
    away = np.array([0.0, 0.0, 0.06])
    hands = []
    for shift in (np.zeros(3), away):
        mano = ManoParams(np.zeros(3), ex.pose, np.zeros(10), shift)
        hands.append((mano, v + shift))
    for order in ((0, 1), (1, 0)):
        cands = [replace(raw.candidates[k], mano=hands[i][0], vertices=hands[i][1]) for k, i in enumerate(order)]
        run = replace(raw, candidates=cands)
        assert first_natural(run, [0, 1], pipe.asset, pipe.regions, ball) == order.index(0)
        assert first_natural(run, [order.index(1)], pipe.asset, pipe.regions, ball) is None
        chosen, notes = choose_answer(run, "hold", held, ball, 0, (pipe.asset, pipe.regions))
        assert notes == [] and np.allclose(chosen.best.vertices, v) and chosen.answer_natural is True
        # The pipeline's own answer step does the same.
        live, _ = GraspPipeline(pipe.asset, None, held).answer(run, "hold", ball)
        assert np.allclose(live.best.vertices, v)
    # Without the hand the hold head alone orders them (its own pick, whichever it is), unjudged.
    p = candidate_probabilities(held, ball, run, 0, "hold")
    alone = choose_answer(run, "hold", held, ball, 0)[0]
    assert np.allclose(alone.best.vertices, run.candidates[int(np.argmax(p))].vertices)
    assert alone.answer_natural is None
    # Only the hand that touches nothing: judged, and not natural, so a single map draws a second.
    far = replace(run, candidates=[replace(c, mano=hands[1][0], vertices=hands[1][1]) for c in run.candidates])
    judged = choose_answer(far, "hold", held, ball, 0, (pipe.asset, pipe.regions))[0]
    assert judged.answer_natural is False and wants_second_map(judged)
    assert not wants_second_map(chosen) and not wants_second_map(alone)
    assert not wants_second_map(replace(judged, seen=100))  # a camera view's verdict reads a guessed back
    # The second map's run answers only when its answer is natural.
    assert second_map_order(judged, chosen) == [1, 0] and second_map_order(judged, judged) == [0, 1]
