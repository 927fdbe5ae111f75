"""DCoG end to end on a small real object: frames, MANO output, seeds, finger weights, progress."""

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from model.contact.proposer import propose_contacts
from model.dcog.config import PAPER_NET_WEIGHT, DCoGConfig, EnergyWeights
from model.dcog.generate import generate_grasp
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions

D = torch.float64


@pytest.fixture(scope="module")
def hand():
    asset = load_hand_asset("builtin")
    return HandLayer(asset, dtype=D), hand_regions(asset)


@pytest.fixture(scope="module")
def obj():
    """An asymmetric object: a 6 x 4.5 x 11 cm box with a handle-like block on one side."""
    m = trimesh.util.concatenate(
        [trimesh.creation.box((0.06, 0.045, 0.11)), trimesh.creation.box((0.02, 0.03, 0.04), np.eye(4))]
    )
    m.apply_translation([0.0, 0.0, 0.0])
    pts, _ = trimesh.sample.sample_surface(m, 1500, seed=1)
    pts = np.asarray(pts)
    return pts, propose_contacts(pts - pts.mean(0), seed=0)


CFG = DCoGConfig(iterations=40, directions=3, seed=7)


def _mano_vertices(layer, m) -> np.ndarray:
    """(V, 3) the layer's hand for one candidate's MANO parameters, metres."""
    out = layer(
        global_orient=torch.as_tensor(m.global_orient)[None],
        hand_pose=torch.as_tensor(m.hand_pose)[None],
        betas=torch.as_tensor(m.betas)[None],
        transl=torch.as_tensor(m.transl)[None],
    )
    return out.vertices[0].numpy()


def test_frames_equivariant(hand, obj):
    layer, regions = hand
    pts, lab = obj
    r1 = generate_grasp(layer, regions, pts, lab, config=CFG)
    Q = Rotation.from_euler("xyz", [30, -70, 110], degrees=True).as_matrix()
    t = np.array([0.4, -1.2, 0.25])
    r2 = generate_grasp(layer, regions, (pts @ Q.T + t) * 100.0, lab, config=CFG, units="cm")
    assert r2.best.direction == r1.best.direction
    moved = (r1.best.vertices @ Q.T + t) * 100.0
    np.testing.assert_allclose(r2.best.vertices, moved, atol=1e-4)  # cm, i.e. 1 micrometre
    for c1, c2 in zip(r1.candidates, r2.candidates, strict=True):
        assert c2.energies["pen"] == pytest.approx(c1.energies["pen"], rel=1e-3, abs=1e-9)


def test_mano_output_reproduces_vertices(hand, obj):
    layer, regions = hand
    pts, lab = obj
    res = generate_grasp(layer, regions, pts * 1000, lab, config=CFG, units="mm")
    for c in res.candidates:
        np.testing.assert_allclose(_mano_vertices(layer, c.mano) * 1000, c.vertices, atol=1e-6)
    assert res.hand_model == {"name": "builtin", "hash": layer.hash, "side": "right"}
    assert set(res.timings) == {"total_s", "optimize_s"}


def test_seed_reproducible_and_progress(hand, obj):
    layer, regions = hand
    pts, lab = obj
    seen = []
    a = generate_grasp(layer, regions, pts, lab, config=CFG, progress=lambda i, n: seen.append((i, n)))
    b = generate_grasp(layer, regions, pts, lab, config=CFG)
    c = generate_grasp(layer, regions, pts, lab, config=CFG.with_(seed=8))
    np.testing.assert_array_equal(a.best.vertices, b.best.vertices)
    assert not np.allclose(a.best.vertices, c.best.vertices)
    assert seen == [(i, 40) for i in range(1, 41)]


def test_ranked_by_penetration_and_all_candidates_returned(hand, obj):
    layer, regions = hand
    pts, lab = obj
    res = generate_grasp(layer, regions, pts, lab, config=CFG)
    assert sorted(c.direction for c in res.candidates) == [0, 1, 2]
    pens = [c.energies["pen"] for c in res.candidates]
    positive = [p for p in pens if p > 0]
    assert pens[: len(positive)] == sorted(positive)
    assert set(res.best.energies) == {"dis", "dct", "dcf", "net", "pen", "limit", "scene"}
    assert res.best.energies["scene"] == 0 and res.best.plane_clearance is None  # no scene given


def test_optimization_pulls_tips_onto_contacts(hand, obj):
    layer, regions = hand
    pts, lab = obj
    short = generate_grasp(layer, regions, pts, lab, config=CFG.with_(iterations=1))
    d0 = np.mean(list(short.best.tip_distance_mm.values()))
    # One seed's 120 iterations end anywhere from 8 to 17 mm: judge the mean of three.
    d1 = [
        np.mean(
            list(
                generate_grasp(
                    layer, regions, pts, lab, config=CFG.with_(iterations=120, seed=s)
                ).best.tip_distance_mm.values()
            )
        )
        for s in (7, 8, 9)
    ]
    assert max(d1) < 0.5 * d0 and np.mean(d1) < 15.0


def test_zero_finger_weight_frees_that_finger(hand, obj):
    """Determinable generation: with the pinky's weight 0 its tip is no longer pulled onto its map."""
    layer, regions = hand
    pts, lab = obj
    cfg = CFG.with_(iterations=120, directions=2)
    full = generate_grasp(layer, regions, pts, lab, config=cfg)
    free = generate_grasp(layer, regions, pts, lab, config=cfg.with_(finger_weights=(1, 1, 1, 1, 0)))
    assert free.best.tip_distance_mm["pinky"] > full.best.tip_distance_mm["pinky"]
    # The maps without pinky contacts are accepted once its weight is 0.
    generate_grasp(
        layer, regions, pts, np.where(lab == 5, 0, lab), config=cfg.with_(iterations=2, finger_weights=(1, 1, 1, 1, 0))
    )


def test_net_energy_every_k_iterations_with_its_weight_scaled(hand, obj):
    layer, regions = hand
    pts, lab = obj
    calls = []

    class Net:
        hand_ids = torch.arange(0, layer.num_vertices, 7)

        def __call__(self, hand_points, obj_points):
            calls.append(hand_points.shape)
            return (hand_points[:, :, 2].mean(dim=1) + 1.0) ** 2  # a pull along z, differentiable

    net = Net()
    on = CFG.with_(weights=EnergyWeights(net=PAPER_NET_WEIGHT))
    generate_grasp(layer, regions, pts, lab, config=CFG.with_(iterations=9, net_every=3), net_energy=net)
    assert calls == []  # E_net is off by default: a classifier given is not called
    generate_grasp(layer, regions, pts, lab, config=on.with_(iterations=9, net_every=3), net_energy=net)
    assert len(calls) == 3 + 1  # iterations 1, 4, 7 and the final scoring
    assert all(c[1] == len(net.hand_ids) for c in calls)  # only the vertices it reads
    calls.clear()
    generate_grasp(layer, regions, pts, lab, config=on.with_(iterations=9, net_every=1), net_energy=net)
    assert len(calls) == 9 + 1
    with pytest.raises(Exception, match="net_every"):
        DCoGConfig(net_every=0)


def test_pruning_keeps_the_survivors_runs_and_the_best_candidate(hand, obj):
    """Successive halving: the kept directions run exactly as they would have without pruning (Drop's
    samples are drawn for every direction), so when the full run's answer is among the lowest
    energies at the pruning iteration, the pruned run returns the same hand."""
    from model.dcog.inputs import validate_cloud
    from model.dcog.optimizer import run_dcog

    layer, regions = hand
    pts, _ = validate_cloud(obj[0], "m")
    lab = propose_contacts(pts, seed=0)
    # Seed 3: a run whose answer is among the 3 lowest energies at iteration 20 (seeds 0-2 are not,
    # with the anatomy prior), the case this test is for.
    cfg = DCoGConfig(iterations=60, directions=6, seed=3)
    full = run_dcog(layer, regions, pts, lab, cfg.with_(prune=()))
    rank = np.argsort(np.argsort(full.history[19, :, 0]))  # total energy ranks at iteration 20
    pruned = run_dcog(layer, regions, pts, lab, cfg.with_(prune=((20, 3),)))
    assert [c.pruned_at is None for c in pruned.candidates] == [True] * 3 + [False] * 3
    assert {c.direction for c in pruned.candidates[:3]} == set(np.flatnonzero(rank < 3))
    assert all(c.pruned_at == 20 for c in pruned.candidates[3:])
    by_dir = {c.direction: c for c in full.candidates}
    for c in pruned.candidates[:3]:
        np.testing.assert_array_equal(c.vertices, by_dir[c.direction].vertices)
    assert rank[full.chosen_direction] < 3  # the case this test is for, as it is with this seed
    assert pruned.chosen_direction == full.chosen_direction
    assert np.isnan(pruned.history[25, [c.direction for c in pruned.candidates[3:]]]).all()


def test_prune_options_are_checked():
    with pytest.raises(Exception, match="prune"):
        DCoGConfig(prune=((0, 3),))
    with pytest.raises(Exception, match="prune"):
        DCoGConfig(prune=((100, 2), (50, 3)))
    assert DCoGConfig(directions=2).prune == ((60, 3),)  # keeps more than there are: a no-op


def test_every_candidate_keeps_its_joints_in_range_and_its_fingers_apart(hand, obj):
    """Joint limits are hard (each step projects into them); the collision part of E_limit is
    what the capsule model measures, and switching it off lets the fingers overlap more."""
    from model.hand.collision import capsule_overlap, hand_capsules
    from model.hand.limits import angle_frames, joint_limits_deg, to_anatomical

    layer, regions = hand
    pts, lab = obj
    asset = layer.asset
    frames = torch.as_tensor(angle_frames(asset.rest_joints()), dtype=D)
    lim = np.deg2rad(joint_limits_deg())
    caps = hand_capsules(asset)
    overlaps = {}
    for w in (1.0, 0.0):
        res = generate_grasp(layer, regions, pts, lab, config=CFG.with_(weights=EnergyWeights(collision=w)))
        worst = 0.0
        for c in res.candidates:
            a = to_anatomical(torch.as_tensor(c.mano.hand_pose, dtype=D)[None], frames)[0].numpy()
            assert (a >= lim[..., 0] - 1e-6).all() and (a <= lim[..., 1] + 1e-6).all()
            ov = capsule_overlap(
                caps.ends(torch.as_tensor(_mano_vertices(layer, c.mano))[None]),
                torch.as_tensor(caps.radii),
                torch.as_tensor(caps.pairs),
            )
            worst = max(worst, float(ov.max()))
        overlaps[w] = worst
    # 40 iterations on this box: 2.3 mm at the worst with the term, 8.0 mm without it.
    assert overlaps[1.0] < 0.004 < overlaps[0.0]
