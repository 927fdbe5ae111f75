"""Left hands: the mirrored built-in hand and a user's left file, posed against the right hand
mirrored."""

import dataclasses

import numpy as np
import pytest
import torch
import trimesh

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.mirror import left_shapedirs_fixed, mirror_asset, mirror_axis_angle, mirror_points

D = torch.float64


@pytest.fixture(scope="module")
def right():
    a = load_hand_asset("builtin")
    rng = np.random.default_rng(0)
    # The built-in hand has no pose correctives and a flat mean: give it some, so that their
    # mirroring is tested too.
    return dataclasses.replace(
        a, posedirs=rng.normal(size=a.posedirs.shape) * 1e-3, hands_mean=rng.normal(size=45) * 0.1
    )


def _pose(seed, B=4):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.randn(B, 3, generator=g, dtype=D) * 0.8,
        torch.randn(B, 45, generator=g, dtype=D) * 0.4,
        torch.randn(B, 10, generator=g, dtype=D),
        torch.randn(B, 3, generator=g, dtype=D) * 0.1,
    )


def test_left_hand_poses_as_the_mirrored_right_hand(right):
    left = mirror_asset(right)
    assert left.side == "left" and right.side == "right" and left.hash != right.hash
    go, hp, b, t = _pose(1)
    r = HandLayer(right, dtype=D)(global_orient=go, hand_pose=hp, betas=b, transl=t, flat_hand_mean=False)
    m = lambda x: torch.as_tensor(mirror_axis_angle(x.numpy()))  # noqa: E731
    lh = HandLayer(left, dtype=D)(
        global_orient=m(go),
        hand_pose=m(hp),
        betas=b,
        transl=torch.as_tensor(mirror_points(t.numpy())),
        flat_hand_mean=False,
    )
    np.testing.assert_allclose(lh.vertices.numpy(), mirror_points(r.vertices.numpy()), atol=1e-12)
    np.testing.assert_allclose(lh.normals.numpy(), mirror_points(r.normals.numpy()), atol=1e-9)
    np.testing.assert_allclose(lh.keypoints.numpy(), mirror_points(r.keypoints.numpy()), atol=1e-12)
    # Mirroring twice gives the right hand back.
    assert mirror_asset(left).hash == right.hash


def test_builtin_left_mesh_is_closed_with_outward_normals():
    left = load_hand_asset("builtin", side="left")
    mesh = trimesh.Trimesh(left.v_template, left.faces, process=False)
    assert left.side == "left" and mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals enclose a positive volume
    # And it is the left one: the thumb lies on the other side of the palm's plane.
    r = load_hand_asset("builtin").rest_joints()
    J = left.rest_joints()
    det = lambda j: np.linalg.det(np.stack([j[1] - j[0], j[7] - j[0], j[13] - j[0]]))  # noqa: E731
    assert np.sign(det(J)) == -np.sign(det(r)) != 0


def test_official_left_shapedirs_are_corrected(tmp_path, right):
    good = mirror_asset(right)
    # The official left file has the right hand's shape directions in x.
    buggy = dataclasses.replace(good, shapedirs=np.concatenate([right.shapedirs[:, :1], good.shapedirs[:, 1:]], 1))
    fixed, changed = left_shapedirs_fixed(buggy)
    assert changed and np.allclose(fixed.shapedirs, good.shapedirs)
    assert left_shapedirs_fixed(good) == (good, False)
    # Loading such a file as a left hand applies the correction and says so.
    arrays = {
        "v_template": buggy.v_template, "f": buggy.faces, "weights": buggy.weights,
        "kintree_table": np.stack([np.r_[-1, buggy.parents[1:]], np.arange(16)]),
        "J_regressor": buggy.J_regressor, "shapedirs": buggy.shapedirs, "posedirs": buggy.posedirs,
    }  # fmt: skip
    np.savez(tmp_path / "MANO_LEFT.npz", **arrays)
    loaded = load_hand_asset(tmp_path / "MANO_LEFT.npz", side="left")
    assert loaded.side == "left" and np.allclose(loaded.shapedirs, good.shapedirs)
    assert "shape directions" in loaded.meta["notes"][0]
    as_right = load_hand_asset(tmp_path / "MANO_LEFT.npz")
    assert as_right.side == "right" and np.allclose(as_right.shapedirs, buggy.shapedirs)
