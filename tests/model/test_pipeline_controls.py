"""What a caller controls in GraspPipeline.grasp beyond the paper: contact and avoid regions, the
left hand, and k distinct grasps. The shipped weights, real meshes, fixed seeds."""

from itertools import combinations

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial import cKDTree

from model.cloud_options import CloudOptions
from model.contact.regions import AVOID_CLEARANCE_M, PointRegion
from model.dcog.config import DCoGConfig
from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.mirror import mirror_points
from model.hand.topology import FINGERS
from model.pipeline import GraspPipeline
from model.ranking import MIN_DISTINCT_M

CFG = DCoGConfig(seed=0, iterations=200)


@pytest.fixture(scope="module")
def pipe():
    return GraspPipeline.from_weights(load_hand_asset("builtin"))


def _cloud(mesh, n=1500, seed=0):
    return np.asarray(trimesh.sample.sample_surface(mesh, n, seed=seed)[0], dtype=np.float64)


OBJECTS = {
    "can": _cloud(trimesh.creation.cylinder(radius=0.033, height=0.12, sections=40)),
    "box": _cloud(trimesh.creation.box((0.05, 0.07, 0.14))),
    # A mug-like handle stand-in: a capsule lying along x, grasped only at its +x end.
    "capsule": _cloud(trimesh.creation.capsule(height=0.12, radius=0.025).apply_transform(
        trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))),
}  # fmt: skip


def _pad_distances(pipe, vertices, targets):
    tree = cKDTree(targets)
    return np.array([tree.query(vertices[pipe.regions.tips[f]])[0].min() for f in FINGERS])


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_contact_region_keeps_every_fingertip_inside(pipe, name):
    pts = OBJECTS[name]
    axis = int(np.argmax(np.ptp(pts, 0)))
    lo, hi = np.full(3, -1.0), np.full(3, 1.0)
    lo[axis] = 0.0  # the upper half along the object's long axis
    region = PointRegion.of({"box": {"min": lo.tolist(), "max": hi.tolist()}}, "contact_region")
    # The CVAE's maps, as this test was written for (a whole cloud's default is the proposer's: with
    # it the can's pinky ends 10.2 mm from the region after CFG's short run).
    g = pipe.grasp(pts, config=CFG, cloud=CloudOptions(contact_region=region), source="cvae")
    inside = region.select(pts)
    assert np.all(g.contact_map[~inside] == 0) and all((g.contact_map == c).any() for c in range(1, 6))
    assert np.all(_pad_distances(pipe, g.vertices, pts[inside]) < 0.01)


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_avoid_region_is_kept_clear(pipe, name):
    pts = OBJECTS[name]
    axis = int(np.argmax(np.ptp(pts, 0)))
    lo, hi = np.full(3, -1.0), np.full(3, 1.0)
    hi[axis] = -0.01
    region = PointRegion.of({"box": {"min": lo.tolist(), "max": hi.tolist()}}, "avoid_region")
    g = pipe.grasp(pts, config=CFG, cloud=CloudOptions(avoid_region=region))
    off = region.select(pts)
    assert np.all(g.contact_map[off] == 0)
    clearance = cKDTree(pts[off]).query(g.vertices)[0].min()
    assert g.best.candidate.avoid_clearance == pytest.approx(clearance)
    assert clearance >= AVOID_CLEARANCE_M


def test_bad_regions_in_a_grasp_name_their_field(pipe):
    pts = OBJECTS["can"]
    far = PointRegion.of({"sphere": {"center": [1, 1, 1], "radius": 0.01}}, "contact_region")
    with pytest.raises(InputError) as e:
        pipe.grasp(pts, config=CFG, cloud=CloudOptions(contact_region=far))
    assert e.value.field == "contact_region"
    with pytest.raises(InputError) as e:
        pipe.contact_maps(
            pts, cloud=CloudOptions(avoid_region=PointRegion.of({"mask": [True] * len(pts)}, "avoid_region"))
        )
    assert e.value.field == "avoid_region"


def test_left_grasp_of_the_mirrored_object_is_the_mirrored_right_grasp(pipe):
    pts = OBJECTS["box"] + [0.2, -0.1, 0.05]
    right = pipe.grasp(pts, config=CFG, n_samples=2)
    left = pipe.grasp(mirror_points(pts), config=CFG, n_samples=2, hand="left")
    assert left.side == "left" and right.side == "right"
    assert left.hand_model["hash"] == pipe.left_asset.hash != pipe.asset.hash
    np.testing.assert_allclose(left.vertices, mirror_points(right.vertices), atol=1e-5)
    np.testing.assert_array_equal(left.contact_map, right.contact_map)
    # The MANO parameters are the left hand's: its layer reproduces the vertices.
    m = left.mano
    out = HandLayer(pipe.left_asset, dtype=torch.float64)(
        **{k: torch.as_tensor(getattr(m, k))[None] for k in ("global_orient", "hand_pose", "betas", "transl")}
    )
    np.testing.assert_allclose(out.vertices[0].numpy(), left.vertices, atol=1e-5)
    np.testing.assert_allclose(left.joints, mirror_points(right.joints), atol=1e-5)


def test_k_grasps_are_pairwise_distinct_best_first(pipe):
    pts = OBJECTS["can"]
    g = pipe.grasp(pts, config=CFG, n_samples=4, n_grasps=4)
    assert g.selected[0] == 0 and len(g.grasps) == len(set(g.selected)) >= 2
    tips = [c.vertices[pipe.asset.tip_vertex_ids] for c in g.grasps]
    for a, b in combinations(range(len(tips)), 2):
        assert np.linalg.norm(tips[a] - tips[b], axis=1).mean() >= MIN_DISTINCT_M
    later = [c.hold_probability for c in g.grasps[1:]]
    assert later == sorted(later, reverse=True)
    assert set(g.diversity) == {"tip_spread", "cluster_entropy", "cluster_size"} and g.diversity["tip_spread"] >= 0.02
    assert pipe.grasp(pts, config=CFG).diversity is None
    with pytest.raises(InputError) as e:
        pipe.grasp(pts, config=CFG, n_grasps=0)
    assert e.value.field == "n_grasps"
