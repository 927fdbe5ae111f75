"""The built-in open hand: geometry, anthropometry, regions, limits, shape space, determinism."""

import json

import numpy as np
import pytest
import torch
import trimesh

from model.errors import HandModelError
from model.geometry.mesh import vertex_normals
from model.hand import builtin_generator as gen
from model.hand.limits import (
    anatomical_frames,
    angle_frames,
    clamp_to_limits,
    joint_limits_deg,
    limit_penalty,
    palmar_normal,
    to_anatomical,
)
from model.hand.measure import measure_hand
from model.hand.poses import fist_pose, pregrasp_pose
from model.hand.regions import hand_regions
from model.hand.self_contact import self_penetration
from model.hand.topology import FINGER_JOINTS, FINGERS, MANO_PARENTS


def test_mesh_is_closed_manifold_and_outward(asset):
    mesh = trimesh.Trimesh(asset.v_template, asset.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward orientation
    edges = np.sort(np.concatenate([asset.faces[:, [0, 1]], asset.faces[:, [1, 2]], asset.faces[:, [2, 0]]]), 1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # every edge in exactly two faces
    assert mesh.euler_number == 2  # one sphere-like surface
    assert 1000 <= asset.num_vertices <= 3000


def test_vertices_evenly_spread(asset):
    mesh = trimesh.Trimesh(asset.v_template, asset.faces, process=False)
    e = mesh.edges_unique_length * 1e3
    assert 3.5 < np.median(e) < 6.5  # mm
    assert np.percentile(e, 99) < 2.5 * np.median(e)


def test_anthropometry_in_adult_range(asset):
    m = measure_hand(asset)
    assert 17.0 <= m.length_cm <= 19.0
    assert 7.5 <= m.breadth_cm <= 8.5
    # Adult hand volumes by water displacement lie roughly between 250 and 550 ml.
    assert 250 <= m.volume_cm3 <= 550
    assert m.watertight


def test_mano_kinematic_tree_and_bone_lengths(asset):
    assert tuple(asset.parents.tolist()) == MANO_PARENTS
    J = asset.rest_joints() * 1e3
    for f in ("index", "middle", "ring", "pinky"):
        j1, j2, j3 = FINGER_JOINTS[f]
        _, pp, mp, _ = gen.BONE_LENGTHS_MM[f]
        assert np.linalg.norm(J[j2] - J[j1]) == pytest.approx(pp, abs=0.01)
        assert np.linalg.norm(J[j3] - J[j2]) == pytest.approx(mp, abs=0.01)
    # Thumb: CMC (thumb1) to MCP (thumb2) is the metacarpal, MCP to IP (thumb3) the proximal phalanx.
    mc, pp, _, _ = gen.BONE_LENGTHS_MM["thumb"]
    assert np.linalg.norm(J[14] - J[13]) == pytest.approx(mc, abs=0.01)
    assert np.linalg.norm(J[15] - J[14]) == pytest.approx(pp, abs=0.01)
    # The regressed joints are the designed skeleton.
    np.testing.assert_allclose(J, gen.skeleton_mm()[0], atol=1e-6)


def test_skinning_weights_partition_of_unity(asset):
    W = asset.weights
    assert W.min() >= 0
    np.testing.assert_allclose(W.sum(1), 1, atol=1e-9)
    # Every joint moves some vertices, and fingertips follow their distal joint.
    assert np.all(W.max(0) > 0.9)
    for f, tip in zip(FINGERS, asset.tip_vertex_ids, strict=True):
        assert W[tip].argmax() == FINGER_JOINTS[f][2]


def test_regions_nonempty_and_palmar(asset):
    r = hand_regions(asset)
    J = asset.rest_joints()
    frames = anatomical_frames(J)
    normals = vertex_normals(asset.v_template, asset.faces)
    for f in FINGERS:
        j3 = FINGER_JOINTS[f][2]
        palmar = frames[j3 - 1][1]
        tips, finger = r.tips[f], r.fingers[f]
        assert len(tips) >= 5 and len(finger) >= 30
        assert set(tips) <= set(np.flatnonzero(asset.weights.argmax(1) == j3))
        # On the palmar side: normals point palmar-wards, and the points lie palmar of the bone axis.
        assert np.all(normals[tips] @ palmar > 0.4)
        axis = J[j3] - J[FINGER_JOINTS[f][1]]
        axis /= np.linalg.norm(axis)
        rel = asset.v_template[tips] - J[j3]
        off = rel - np.outer(rel @ axis, axis)
        assert np.all(off @ palmar > 0)
        assert np.mean(normals[finger] @ palmar_normal(J)) > 0.2 if f != "thumb" else True
    # Tip regions are disjoint between fingers.
    lab = r.tip_labels(asset.num_vertices)
    assert sum(len(r.tips[f]) for f in FINGERS) == np.count_nonzero(lab)


def test_region_json_override(tmp_path, asset):
    ids = {f: [int(i) for i in range(k * 10, k * 10 + 4)] for k, f in enumerate(FINGERS)}
    p = tmp_path / "tip_index.json"
    p.write_text(json.dumps(ids))
    r = hand_regions(asset, tip_json=p)
    assert r.source["tips"] == str(p) and r.source["fingers"] == "auto"
    np.testing.assert_array_equal(r.tips["ring"], [30, 31, 32, 33])
    bad = tmp_path / "bad.json"
    for content, msg in (
        ({"thumb": [1]}, "exactly the keys"),
        (dict(ids, pinky=[]), "non-empty"),
        (dict(ids, index=[10**6]), "outside"),
        (dict(ids, middle=["a"]), "integer"),
    ):
        bad.write_text(json.dumps(content))
        with pytest.raises(HandModelError, match=msg):
            hand_regions(asset, finger_json=bad)
    bad.write_text("{nope")
    with pytest.raises(HandModelError, match="not valid JSON"):
        hand_regions(asset, tip_json=bad)
    with pytest.raises(HandModelError, match="not found"):
        hand_regions(asset, tip_json=tmp_path / "missing.json")


def test_joint_limits_penalty_and_clamp(asset):
    frames = torch.as_tensor(angle_frames(asset.rest_joints()))
    lim = torch.as_tensor(np.deg2rad(joint_limits_deg()))
    inside = torch.as_tensor(pregrasp_pose(asset))[None]
    assert limit_penalty(inside, frames, lim).item() == 0.0
    # Index MCP flexed to 120 degrees (limit 90), PIP hyper-extended by 20 degrees (limit 0).
    ang = to_anatomical(inside, frames).clone()
    ang[0, 0, 0] = np.deg2rad(120)
    ang[0, 1, 0] = np.deg2rad(-20)
    bad = torch.einsum("jab,nja->njb", frames, ang).reshape(1, 45)
    expected = np.deg2rad(30) ** 2 + np.deg2rad(20) ** 2
    assert limit_penalty(bad, frames, lim).item() == pytest.approx(expected, rel=1e-9)
    clamped = clamp_to_limits(bad, frames, lim)
    assert limit_penalty(clamped, frames, lim).item() == pytest.approx(0.0, abs=1e-20)
    a = to_anatomical(clamped, frames)
    assert a[0, 0, 0].item() == pytest.approx(np.pi / 2)
    assert a[0, 1, 0].item() == pytest.approx(0.0, abs=1e-12)
    # Differentiable: the gradient pushes the violating angle back.
    x = bad.clone().requires_grad_(True)
    limit_penalty(x, frames, lim).sum().backward()
    g = to_anatomical(x.grad, frames)
    assert g[0, 0, 0] > 0 and g[0, 1, 0] < 0


def test_flexion_curls_towards_palm(asset, layer):
    """Positive flexion moves each fingertip to the palmar side (-z for the built-in hand)."""
    rest = layer().keypoints[0, 16:]
    bent = layer(hand_pose=torch.as_tensor(pregrasp_pose(asset))[None]).keypoints[0, 16:]
    n = torch.as_tensor(palmar_normal(asset.rest_joints()))
    assert torch.all((bent - rest) @ n > 0.003)


def test_fist_self_penetration_bounded(asset, layer):
    """Measured: 66 of 2194 vertices (3.0 %) penetrate, max depth 7.5 mm, all in the palmar folds of
    flexed MCP/PIP joints; the bound leaves a little room for regeneration."""
    out = layer(hand_pose=torch.as_tensor(fist_pose(asset))[None])
    sp = self_penetration(out.vertices[0].numpy(), asset.faces, out.normals[0].numpy())
    assert sp.fraction < 0.04
    assert sp.max_depth_m < 0.010
    rest = layer()
    sp0 = self_penetration(rest.vertices[0].numpy(), asset.faces, rest.normals[0].numpy())
    assert sp0.max_depth_m < 0.001


def test_shape_space(asset, layer):
    base = layer()
    b = torch.zeros(1, 10, dtype=torch.float64)
    b[0, 0] = 1.0
    big = layer(betas=b)
    # beta_0 scales about the wrist by 5 %.
    torch.testing.assert_close(big.vertices - big.joints[:, :1], 1.05 * (base.vertices - base.joints[:, :1]))
    b = torch.zeros(1, 10, dtype=torch.float64)
    b[0, 1] = 1.0
    long = layer(betas=b)
    for f, tip in zip(FINGERS, asset.tip_vertex_ids, strict=True):
        j1 = FINGER_JOINTS[f][0]
        l0 = (base.vertices[0, tip] - base.joints[0, j1]).norm()
        l1 = (long.vertices[0, tip] - long.joints[0, j1]).norm()
        assert 1.04 < (l1 / l0).item() < 1.08
    b = torch.zeros(1, 10, dtype=torch.float64)
    b[0, 2:] = 3.0
    torch.testing.assert_close(layer(betas=b).vertices, base.vertices)


def test_generator_reproduces_shipped_asset(asset):
    """The committed asset is exactly what the generator script makes."""
    pytest.importorskip("skimage")
    from model.hand.asset import asset_from_arrays

    fresh = asset_from_arrays(gen.generate(), "builtin")
    assert fresh.hash == asset.hash
