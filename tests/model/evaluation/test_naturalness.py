"""Naturalness of hand-built grasps of the built-in hand on trimesh primitives.

The rest hand points its fingers along +x, the palm facing -z, the thumb towards +y. Each example
below is a pose (anatomical degrees, :func:`model.hand.poses.pose_from_anatomical`) and an object
placed against it. The wrap and the pinch were found offline by a differential-evolution search over
the pose and the object's placement (analytic distances to the cylinder / sphere: every finger on
the surface, nothing deeper than 1.5 mm, the thumb's and the fingers' contact normals opposed) and
are hard-coded here, rounded.

``python -m tests.model.evaluation.test_naturalness`` renders every example, two views each, to
/tmp/naturalness_examples/ to look at.
"""

from __future__ import annotations

import dataclasses
import json
import textwrap
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pytest
import torch
import trimesh

from model.dcog.generate import ManoParams
from model.errors import InputError
from model.evaluation import NaturalnessConfig, naturalness_from_mano, summarize_naturalness
from model.evaluation.meshes import prepare_hand_mesh
from model.evaluation.naturalness import (
    closed_hand,
    fast_self_penetration,
    fast_winding_numbers,
    joint_excess,
    naturalness,
    palm_vertex_ids,
    sample_object_surface,
    surface_distance_mm,
)
from model.geometry.winding import winding_numbers
from model.hand import FINGER_JOINTS, FINGERS, HandLayer, hand_regions, load_hand_asset
from model.hand.limits import angle_frames, joint_limits_deg
from model.hand.mirror import mirror_asset, mirror_points
from model.hand.poses import fist_pose, pose_from_anatomical
from model.hand.self_contact import self_penetration

torch.set_num_threads(1)

Angles = tuple[float, float, float]  # (flexion, abduction, twist) degrees
STRAIGHT: tuple[Angles, Angles, Angles] = ((0, 0, 0), (0, 0, 0), (0, 0, 0))
#: Fingers curled out of the way of a pinch (120 degrees in all).
TUCKED: tuple[Angles, Angles, Angles] = ((40, 0, 0), (50, 0, 0), (30, 0, 0))


@pytest.fixture(scope="module")
def regions(asset):
    return hand_regions(asset)


def make_pose(asset, fingers: dict[str, tuple[Angles, Angles, Angles]]) -> np.ndarray:
    """(45,) axis-angle from {finger: three (flexion, abduction, twist) in degrees}; absent fingers straight."""
    angles = {}
    for f, joints in FINGER_JOINTS.items():
        for j, a in zip(joints, fingers.get(f, STRAIGHT), strict=True):
            angles[j] = a
    return pose_from_anatomical(asset, angles)


def flexed(mcp: float, pip: float, dip: float) -> tuple[Angles, Angles, Angles]:
    return ((mcp, 0, 0), (pip, 0, 0), (dip, 0, 0))


def four(angles: tuple[Angles, Angles, Angles]) -> dict[str, tuple[Angles, Angles, Angles]]:
    return {f: angles for f in FINGERS[1:]}


class Example(NamedTuple):
    """A hand pose (45,), its global_orient (3,), the object and the two views that show it."""

    pose: np.ndarray
    orient: tuple[float, float, float]
    mesh: trimesh.Trimesh
    views: tuple[tuple[float, float, str], ...]


TOP_SIDE = ((90, -90, "from above (+z)"), (0, -90, "from the side (-y)"))


def _far_ball() -> trimesh.Trimesh:
    """An object nowhere near the hand, for examples about the hand alone."""
    ball = trimesh.creation.icosphere(2, 0.02)
    ball.apply_translation((0.1, 0.0, -0.15))
    return ball


def ex_curl(asset) -> Example:
    """Every joint of the four fingers flexed 0.9 rad: a clean curl, no part inside another."""
    d = float(np.rad2deg(0.9))
    return Example(make_pose(asset, four(flexed(d, d, d))), (0, 0, 0), _far_ball(), TOP_SIDE)


def ex_spread(asset) -> Example:
    """The four fingers' MCPs spread 0.6 rad sideways towards the thumb: they cross into each other."""
    a = -float(np.rad2deg(0.6))
    return Example(make_pose(asset, four(((0, a, 0), (0, 0, 0), (0, 0, 0)))), (0, 0, 0), _far_ball(), TOP_SIDE)


def ex_twist(asset) -> Example:
    """The index MCP twisted 60 degrees about its bone (the range is +-10)."""
    return Example(make_pose(asset, {"index": ((0, 0, 60), (0, 0, 0), (0, 0, 0))}), (0, 0, 0), _far_ball(), TOP_SIDE)


#: The open hand for pressing on things: MCPs 8 degrees (the pads reach the palm's plane), thumb
#: extended into that plane.
FLAT = {**four(flexed(8, 0, 0)), "thumb": ((-15, 10, 0), (0, 0, 0), (0, 0, 0))}


def ex_flat_box(asset) -> Example:
    """The open hand pressed on a box's top face: the palm 2 mm into it, fingers straight on it."""
    box = trimesh.creation.box((0.25, 0.2, 0.05))
    box.apply_translation((0.07, 0.0, -0.018 - 0.025))  # the palm's lowest point is at z = -20 mm
    return Example(make_pose(asset, FLAT), (0, 0, 0), box, TOP_SIDE)


def ex_flat_cylinder(asset) -> Example:
    """The open hand pressed on the side of a lying cylinder (r 4 cm, along the fingers)."""
    cyl = trimesh.creation.cylinder(0.04, 0.25, sections=64)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    cyl.apply_translation((0.07, 0.0, -0.018 - 0.04))
    return Example(make_pose(asset, FLAT), (0, 0, 0), cyl, TOP_SIDE)


def ex_resting(asset) -> Example:
    """The open hand turned palm up (pi about x), a ball (r 3.5 cm) lying on the palm."""
    ball = trimesh.creation.icosphere(3, 0.035)
    ball.apply_translation((0.035, 0.0054, 0.020 + 0.035 - 0.002))  # the palm's centre; its top is at z = 20 mm
    return Example(np.zeros(45), (np.pi, 0, 0), ball, ((0, -90, "from the side (-y)"), (-90, -90, "from below")))


def ex_splayed(asset) -> Example:
    """From above a box, fingers fanned out, only the bent index on the box's top."""
    fan = {
        "index": ((30, -15, 0), (0, 0, 0), (0, 0, 0)),
        "ring": ((0, 10, 0), (0, 0, 0), (0, 0, 0)),
        "pinky": ((0, 20, 0), (0, 0, 0), (0, 0, 0)),
        "thumb": ((-15, 0, 0), (0, 0, 0), (0, 0, 0)),
    }
    box = trimesh.creation.box((0.2, 0.2, 0.05))
    box.apply_translation((0.16, 0.0, -0.0430 + 0.001 - 0.025))  # the index pad's lowest point is at z = -43.0 mm
    return Example(make_pose(asset, fan), (0, 0, 0), box, TOP_SIDE)


def ex_wrap(asset) -> Example:
    """A power grasp of a cylinder (r 3.78 cm, tilted like a bottle): the palm on it, the four
    fingers curled over one side (97 degrees each), the thumb abducted down the other side."""
    pose = make_pose(asset, {**four(flexed(53.5, 31.2, 12.0)), "thumb": ((27.8, 42.4, 5.0), (4.8, 0, 0), (18.4, 0, 0))})
    axis = np.array([0.4434, 0.7786, -0.4440])
    cyl = trimesh.creation.cylinder(0.0378, 0.16, sections=96)
    cyl.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], axis / np.linalg.norm(axis)))
    cyl.apply_translation((0.0558, -0.0171, -0.0683))
    return Example(pose, (0, 0, 0), cyl, ((-60, -120, "from below"), (0, -90, "from the side (-y)")))


def ex_pinch(asset) -> Example:
    """A ball (r 2 cm) between the thumb's and the index's pads, the other fingers tucked in."""
    fingers = {
        "index": flexed(49.1, 47.6, 2.6),
        "middle": TUCKED,
        "ring": TUCKED,
        "pinky": TUCKED,
        "thumb": ((26.5, 34.3, -28.2), (0.2, 0, 0), (0.7, 0, 0)),
    }
    ball = trimesh.creation.icosphere(3, 0.0198)
    ball.apply_translation((0.0901, 0.0412, -0.0672))
    return Example(make_pose(asset, fingers), (0, 0, 0), ball, ((0, -90, "from the side (-y)"), (-90, -90, "palm")))


EXAMPLES: dict[str, Callable[..., Example]] = {
    "curl": ex_curl,
    "spread": ex_spread,
    "twist": ex_twist,
    "flat_box": ex_flat_box,
    "flat_cylinder": ex_flat_cylinder,
    "resting": ex_resting,
    "splayed": ex_splayed,
    "wrap": ex_wrap,
    "pinch": ex_pinch,
}


def posed(layer, ex: Example) -> tuple[np.ndarray, np.ndarray]:
    out = layer(global_orient=torch.tensor([ex.orient], dtype=torch.float64), hand_pose=torch.as_tensor(ex.pose)[None])
    return out.vertices[0].numpy(), out.normals[0].numpy()


def measure(name: str, asset, layer, regions, config: NaturalnessConfig | None = None):
    config = config or NaturalnessConfig()
    ex = EXAMPLES[name](asset)
    v, n = posed(layer, ex)
    points, normals = sample_object_surface(ex.mesh.vertices, ex.mesh.faces, config, seed=0)
    return naturalness(v, n, ex.pose, asset, regions, points, normals, config)


@pytest.fixture(scope="module")
def results(asset, layer, regions):
    return {name: measure(name, asset, layer, regions) for name in EXAMPLES}


# --- the examples ------------------------------------------------------------------------------


def test_clean_curl_has_no_self_penetration(results):
    r = results["curl"]
    assert r.self_penetration_mm < 0.5  # measured 0.0
    assert r.joint_excess_deg == 0 and r.joint_excess_joint == ""
    assert [f.state for f in r.fingers] == ["out", "curled", "curled", "curled", "curled"]
    assert r.finger("index").flexion_deg == pytest.approx(3 * np.rad2deg(0.9))


def test_sideways_spread_crosses_the_fingers(results):
    r = results["spread"]
    assert r.self_penetration_mm > 3  # measured 8.3
    assert not r.natural
    assert any(why.startswith("self-penetration") for why in r.reasons)


def test_a_fist_in_range_folds_but_nothing_crosses(asset, layer, regions):
    """MCP 80, PIP 95, DIP 60 degrees: the skin of each flexed joint sinks into the next segment
    (linear blend skinning), which is a fold, not a finger through anything."""
    out = layer(hand_pose=torch.as_tensor(make_pose(asset, four(flexed(80, 95, 60))))[None])
    v, n = out.vertices[0].numpy(), out.normals[0].numpy()
    assert fast_self_penetration(v, asset.faces, n).max_depth_m * 1e3 > 7  # the whole measure: 7.6
    r = naturalness(v, n, make_pose(asset, four(flexed(80, 95, 60))), asset, regions, *_far_surface())
    assert r.self_penetration_mm < 0.5  # measured 0.0
    assert r.fold_mm > 7  # measured 7.6
    assert not any(why.startswith("self-penetration") for why in r.reasons)


def test_fingertips_pressed_into_the_palm_cross(asset, layer, regions):
    """Every joint at the top of its range (90, 100, 80): the fingertips sink into the palm."""
    pose = make_pose(asset, four(flexed(90, 100, 80)))
    out = layer(hand_pose=torch.as_tensor(pose)[None])
    r = naturalness(out.vertices[0].numpy(), out.normals[0].numpy(), pose, asset, regions, *_far_surface())
    assert r.self_penetration_mm > 3  # measured 4.8
    assert any(why.startswith("self-penetration") for why in r.reasons)


def _far_surface():
    ball = _far_ball()
    return np.asarray(ball.vertices), np.asarray(ball.vertex_normals)


def test_twist_beyond_range(results):
    r = results["twist"]
    assert r.joint_excess_deg == pytest.approx(50.0, abs=1e-6)
    assert (r.joint_excess_joint, r.joint_excess_axis) == ("index1", "twist")
    assert not r.natural and any("index1 twist" in why for why in r.reasons)
    assert r.self_penetration_mm <= 3  # measured 2.4: the twist alone is the reason


@pytest.mark.parametrize("name", ["flat_box", "flat_cylinder"])
def test_flat_hand_pressed_on_a_side(results, name):
    r = results[name]
    assert r.palm_contact and r.flat_hand and not r.natural
    assert any(why.startswith("flat hand") for why in r.reasons)
    assert all(f.flexion_deg < 45 for f in r.fingers)


def test_flat_box_touches_with_every_finger_yet_is_flat(results):
    """Touching alone is not a grasp: five fingers on the box, none bent around it."""
    r = results["flat_box"]
    assert r.touching == FINGERS and r.flat_hand
    assert not r.thumb_opposed


def test_object_resting_on_the_open_palm(results):
    r = results["resting"]
    assert r.palm_contact and r.flat_hand and r.touching == ()
    assert r.palm_distance_mm < 5 and not r.natural


def test_splayed_fingers_with_one_on_the_object(results):
    r = results["splayed"]
    assert r.touching == ("index",) and not r.thumb_opposed and not r.palm_contact
    assert not r.natural
    assert any(why.startswith("touching: index") for why in r.reasons)
    assert any("stick out" in why for why in r.reasons)
    assert r.self_penetration_mm < 0.5


def test_natural_wrap_around_a_cylinder(results):
    r = results["wrap"]
    assert r.natural, r.reasons
    assert r.thumb_opposed and len(r.touching) >= 3 and "thumb" in r.touching
    assert r.palm_contact and not r.flat_hand
    assert r.self_penetration_mm < 0.5 and r.joint_excess_deg == 0
    assert all(r.finger(f).flexion_deg > 90 for f in FINGERS[1:])


def test_natural_pinch_of_a_ball(results):
    r = results["pinch"]
    assert r.thumb_opposed and "index" in r.opposed_to
    assert r.touching == ("thumb", "index") and not r.palm_contact
    assert r.finger("thumb").tip_distance_mm < 2 and r.finger("index").tip_distance_mm < 2  # pads, not sides
    assert r.natural, r.reasons
    assert [r.finger(f).state for f in ("middle", "ring", "pinky")] == ["curled"] * 3


def test_stricter_rule_turns_the_pinch_unnatural(asset, layer, regions):
    """The thresholds decide: the pads' normals are about 30 degrees from antiparallel, so a
    10-degree opposition limit rejects the pinch, for that reason only."""
    r = measure("pinch", asset, layer, regions, NaturalnessConfig(opposition_max_angle_deg=10.0))
    assert not r.thumb_opposed and r.reasons == ("the thumb opposes no touching finger",)


# --- the measures against naive references -----------------------------------------------------


@pytest.mark.parametrize("which", ["spread", "random"])
def test_fast_self_penetration_equals_the_reference(asset, layer, which):
    """The far-field winding number and the pruned depth search give self_contact's numbers."""
    if which == "spread":
        pose = ex_spread(asset).pose
    else:
        pose = np.random.default_rng(3).normal(0.0, 0.4, 45)
    out = layer(hand_pose=torch.as_tensor(pose)[None])
    v, n = out.vertices[0].numpy(), out.normals[0].numpy()
    ref = self_penetration(v, asset.faces, n)
    fast = fast_self_penetration(v, asset.faces, n)
    assert ref.count > 20  # a real test: many vertices inside
    assert fast.count == ref.count
    assert fast.max_depth_m == pytest.approx(ref.max_depth_m, abs=1e-12)
    assert fast.mean_depth_m == pytest.approx(ref.mean_depth_m, abs=1e-12)


@pytest.mark.parametrize("mesh", ["coarse sphere", "long box"])
def test_fast_winding_decides_like_the_exact_one(mesh):
    """On meshes of few, large triangles (coarser than any hand) and points near their surface."""
    m = trimesh.creation.icosphere(1, 0.05) if mesh == "coarse sphere" else trimesh.creation.box((0.2, 0.03, 0.02))
    rng = np.random.default_rng(5)
    points, _ = trimesh.sample.sample_surface(m, 2000, seed=5)
    points = points + rng.normal(0.0, 0.002, points.shape)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    exact = winding_numbers(points, v, f)
    fast = fast_winding_numbers(points, v, f)
    assert 0.2 < np.mean(exact > 0.5) < 0.8
    np.testing.assert_array_equal(fast > 0.5, exact > 0.5)
    assert np.abs(fast - exact).max() < 0.1


def test_open_wrist_is_closed_like_prepare_hand_mesh(asset, layer):
    """A MANO-like hand with an open wrist: the cached closure equals prepare_hand_mesh per pose."""
    rest = asset.v_template
    keep = rest[asset.faces].mean(1)[:, 0] > -0.016  # cut off the wrist's end
    open_asset = dataclasses.replace(asset, faces=asset.faces[keep])
    v = layer(hand_pose=torch.as_tensor(fist_pose(asset))[None]).vertices[0].numpy()
    cv, cf = closed_hand(v, open_asset)
    ref = prepare_hand_mesh(v, open_asset.faces)
    assert ref.capped_loops == 1
    np.testing.assert_array_equal(cf, ref.faces)
    np.testing.assert_allclose(cv, ref.vertices, atol=1e-15)


def test_joint_excess_against_a_loop(asset):
    pose = np.random.default_rng(0).normal(0.0, 0.5, 45)
    angles, excess = joint_excess(pose, asset)
    frames, limits = angle_frames(asset.rest_joints()), joint_limits_deg()
    for j in range(15):
        a = np.rad2deg(frames[j] @ pose[3 * j : 3 * j + 3])
        np.testing.assert_allclose(angles[j], a, atol=1e-9)
        for k in range(3):
            lo, hi = limits[j, k]
            assert excess[j, k] == pytest.approx(max(0.0, lo - a[k], a[k] - hi), abs=1e-9)


def test_surface_distance_against_brute_force():
    rng = np.random.default_rng(1)
    obj = rng.normal(size=(300, 3)) * 0.05
    nrm = obj / np.linalg.norm(obj, axis=1, keepdims=True)
    q = rng.normal(size=(50, 3)) * 0.06
    d = np.linalg.norm(q[:, None] - obj[None], axis=2)
    np.testing.assert_allclose(surface_distance_mm(q, obj, None, 30.0), d.min(1) * 1e3, atol=1e-9)
    nearest = d.argmin(1)
    inner = ((q - obj[nearest]) * nrm[nearest]).sum(1) < 0
    want = np.where(inner & (d.min(1) * 1e3 <= 30.0), 0.0, d.min(1) * 1e3)
    np.testing.assert_allclose(surface_distance_mm(q, obj, nrm, 30.0), want, atol=1e-9)


def test_palm_sunk_into_a_face_touches_only_with_normals(asset, layer, regions):
    """The open hand sunk into a large box, its top face at z = 0 through the middle of the hand:
    the palm (z -20 to -8 mm) lies 8 mm and more inside. With the surface normals it touches the
    box; from a bare cloud it is 8 mm from the nearest point and does not."""
    ex = ex_flat_box(asset)
    v, n = posed(layer, ex)
    box = trimesh.creation.box((0.3, 0.3, 0.1))
    box.apply_translation((0.07, 0.0, -0.05))
    points, normals = sample_object_surface(box.vertices, box.faces)
    with_n = naturalness(v, n, ex.pose, asset, regions, points, normals)
    without = naturalness(v, n, ex.pose, asset, regions, points, None)
    assert with_n.palm_contact and with_n.palm_distance_mm == 0 and with_n.flat_hand
    assert not without.palm_contact and without.palm_distance_mm > 7


def test_samples_of_a_double_sided_mesh_point_outward():
    box = trimesh.creation.box((0.02, 0.03, 0.01))
    v = np.concatenate([box.vertices, box.vertices])
    f = np.concatenate([box.faces, box.faces[:, ::-1] + len(box.vertices)])
    points, normals = sample_object_surface(v, f, seed=2)
    assert len(points) == NaturalnessConfig().min_samples  # a small box: the floor
    assert np.all((points * normals).sum(1) > 0)  # the box is centred on the origin
    again, _ = sample_object_surface(v, f, seed=2)
    np.testing.assert_array_equal(points, again)


def test_palm_region(asset):
    ids = palm_vertex_ids(asset)
    rest = asset.v_template[ids]
    assert 150 < len(ids) < 500
    assert rest[:, 2].max() < -0.005  # the palmar side (-z), not the back
    assert np.all(asset.weights[ids].argmax(1) == 0)


# --- the helper, the summary, the boundary -----------------------------------------------------


def test_from_mano_equals_posing_by_hand(asset, layer, regions, results):
    ex = ex_wrap(asset)
    mano = ManoParams(np.zeros(3), ex.pose, np.zeros(10), np.zeros(3))
    r = naturalness_from_mano(mano, asset, ex.mesh.vertices, ex.mesh.faces, regions=regions, seed=0)
    assert r.as_dict() == results["wrap"].as_dict()
    # Moving hand and object together changes nothing but the sampling.
    shift = np.array([0.3, -0.2, 0.1])
    moved = ManoParams(np.zeros(3), ex.pose, np.zeros(10), shift)
    r2 = naturalness_from_mano(moved, asset, ex.mesh.vertices + shift, ex.mesh.faces, seed=0)
    assert r2.natural and r2.touching == r.touching
    assert r2.self_penetration_mm == pytest.approx(r.self_penetration_mm, abs=1e-9)


def test_a_left_hand_is_measured_as_its_mirror_image(asset, regions, results):
    """The wrap mirrored through x = 0 (a left hand's grasp of the mirrored cylinder) measures the
    same; naturalness() itself refuses a left hand, whose joint frames it cannot read."""
    ex = ex_wrap(asset)
    left = mirror_asset(asset)
    mano = ManoParams(np.zeros(3), ex.pose, np.zeros(10), np.array([0.01, 0.02, 0.03])).mirrored()
    v = mirror_points(ex.mesh.vertices + [0.01, 0.02, 0.03])
    r = naturalness_from_mano(mano, left, v, ex.mesh.faces[:, ::-1], regions=regions, seed=0)
    want = results["wrap"]
    assert r.natural and r.touching == want.touching and r.opposed_to == want.opposed_to
    assert r.self_penetration_mm == pytest.approx(want.self_penetration_mm, abs=1e-9)
    assert [f.flexion_deg for f in r.fingers] == pytest.approx([f.flexion_deg for f in want.fingers], abs=1e-9)
    with pytest.raises(InputError) as e:
        naturalness(v, v, ex.pose, left, regions, v)
    assert e.value.field == "asset"


def test_as_dict_is_json(results):
    d = json.loads(json.dumps(results["wrap"].as_dict()))
    assert d["natural"] is True and d["touching_fingers"] == 5
    assert list(d["fingers"]) == list(FINGERS) and d["fingers"]["thumb"]["state"] == "touching"
    assert d["config"]["self_penetration_max_mm"] == 3.0  # model/benchmark.py reads this key
    assert set(d) >= {"self_penetration_mm", "joint_excess_deg", "flat_hand", "thumb_opposed", "reasons"}


def test_summary_rates(results):
    s = summarize_naturalness([results["wrap"], results["flat_box"], results["spread"], results["pinch"]])
    assert s["count"] == 4
    assert s["natural_pct"] == 50.0 and s["flat_hand_pct"] == 25.0
    assert s["self_penetration_pct"] == 25.0 and s["thumb_opposed_pct"] == 50.0
    assert s["mean_touching_fingers"] == pytest.approx((5 + 5 + 0 + 2) / 4)
    empty = summarize_naturalness([])
    assert empty["count"] == 0 and np.isnan(empty["natural_pct"])


def test_bad_inputs_name_the_field(asset, layer, regions):
    ex = ex_wrap(asset)
    v, n = posed(layer, ex)
    pts = np.zeros((10, 3))
    with pytest.raises(InputError) as e:
        naturalness(v[:-1], n, ex.pose, asset, regions, pts)
    assert e.value.field == "hand_vertices"
    with pytest.raises(InputError) as e:
        naturalness(v, n, ex.pose[:44], asset, regions, pts)
    assert e.value.field == "hand_pose"
    with pytest.raises(InputError) as e:
        naturalness(v, n, ex.pose, asset, regions, pts, np.zeros((9, 3)))
    assert e.value.field == "object_normals"
    with pytest.raises(InputError) as e:
        naturalness(v, n, ex.pose, asset, regions, np.zeros((0, 3)))
    assert e.value.field == "object_points"
    with pytest.raises(InputError) as e:
        NaturalnessConfig(contact_mm=-1.0)
    assert e.value.field == "contact_mm"
    bad = ManoParams(np.zeros(3), np.zeros(45), np.zeros(10), np.zeros(2))
    with pytest.raises(InputError) as e:
        naturalness_from_mano(bad, asset, ex.mesh.vertices, ex.mesh.faces)
    assert e.value.field == "transl"


def render_examples(out_dir: str = "/tmp/naturalness_examples") -> None:
    """Every example, its two views, the finger regions coloured and the palm in blue."""
    from model.hand.render import region_vertex_colors, render_mesh

    asset = load_hand_asset("builtin")
    layer, regions = HandLayer(asset, dtype=torch.float64), hand_regions(asset)
    for name, build in EXAMPLES.items():
        ex = build(asset)
        v, _ = posed(layer, ex)
        r = measure(name, asset, layer, regions)
        colors = region_vertex_colors(len(v), regions.tips, regions.fingers)
        colors[palm_vertex_ids(asset)] = (0.6, 0.6, 0.95)
        m = ex.mesh
        vertices = np.concatenate([v, m.vertices])
        faces = np.concatenate([asset.faces, m.faces + len(v)])
        colors = np.concatenate([colors, np.tile([0.55, 0.55, 0.55], (len(m.vertices), 1))])
        title = f"{name}: natural {r.natural}; touching {', '.join(r.touching) or '-'}"
        title = "\n".join([title, *textwrap.wrap("; ".join(r.reasons), 90)])
        render_mesh(f"{out_dir}/{name}.png", vertices, faces, colors, views=ex.views, title=title)


if __name__ == "__main__":
    render_examples()
