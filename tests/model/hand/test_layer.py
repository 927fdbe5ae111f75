"""HandLayer against smplx's MANO (a test peer only) on synthetic MANO-format files, plus layer contracts."""

import numpy as np
import pytest
import torch

from model.errors import InputError
from model.geometry.mesh import vertex_normals_torch
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.rotations import axis_angle_to_matrix
from model.hand.topology import FINGERS, MANO_TIP_VERTEX_IDS

smplx = pytest.importorskip("smplx")

F64 = torch.float64
TOL = dict(rtol=0.0, atol=1e-5)


@pytest.fixture(scope="module")
def our_layers(mano_files) -> dict[str, HandLayer]:
    return {k: HandLayer(load_hand_asset(p), dtype=F64) for k, p in mano_files.items()}


@pytest.fixture(scope="module")
def smplx_model(mano_files):
    """smplx.MANO on the plain pickle (the only variant smplx can read), one per configuration."""
    cache = {}

    def get(use_pca: bool, k: int, flat: bool):
        key = (use_pca, k, flat)
        if key not in cache:
            cache[key] = smplx.MANO(
                str(mano_files["plain"]),
                use_pca=use_pca,
                num_pca_comps=k,
                flat_hand_mean=flat,
                dtype=F64,
                ext="pkl",
            )
        return cache[key]

    return get


def _inputs(seed: int, B: int, width: int):
    g = torch.Generator().manual_seed(seed)
    return dict(
        global_orient=torch.randn(B, 3, generator=g, dtype=F64),
        hand_pose=torch.randn(B, width, generator=g, dtype=F64) * 0.6,
        betas=torch.randn(B, 10, generator=g, dtype=F64),
        transl=torch.randn(B, 3, generator=g, dtype=F64) * 0.2,
    )


POSE_MODES = [
    pytest.param(False, 45, id="axis_angle"),
    pytest.param(True, 6, id="pca6"),
    pytest.param(True, 12, id="pca12"),
]


@pytest.mark.parametrize("variant", ["plain", "chumpy", "npz"])
@pytest.mark.parametrize("flat", [True, False], ids=["flat", "mean"])
@pytest.mark.parametrize("use_pca,k", POSE_MODES)
def test_matches_smplx(our_layers, smplx_model, variant, flat, use_pca, k):
    ours = our_layers[variant]
    ref = smplx_model(use_pca, k, flat)
    x = _inputs(seed=100 * ["plain", "chumpy", "npz"].index(variant) + 10 * flat + k, B=5, width=k)
    o = ours(**x, pca=use_pca, flat_hand_mean=flat)
    with torch.no_grad():
        s = ref(betas=x["betas"], global_orient=x["global_orient"], hand_pose=x["hand_pose"], transl=x["transl"])
    assert s.joints.shape == (5, 16, 3)
    assert o.vertices.shape == (5, 778, 3) and o.joints.shape == (5, 16, 3)
    torch.testing.assert_close(o.vertices, s.vertices, **TOL)
    torch.testing.assert_close(o.joints, s.joints, **TOL)
    # The poses are not trivial: the hand really moved from its template.
    assert (o.vertices - ours.v_template).abs().max() > 0.01
    # full_pose is the absolute pose (mean added), as smplx builds it internally.
    expected_hand = x["hand_pose"] @ ours.hands_components[:k] if use_pca else x["hand_pose"]
    if not flat:
        expected_hand = expected_hand + ours.hands_mean
    torch.testing.assert_close(o.full_pose, torch.cat([x["global_orient"], expected_hand], -1))


@pytest.mark.parametrize("flat", [True, False], ids=["flat", "mean"])
def test_full_pose_reproduces_with_flat_hand_mean(layer64, flat):
    x = _inputs(3, B=3, width=12)
    o = layer64(**x, pca=True, flat_hand_mean=flat)
    again = layer64(o.full_pose[:, :3], o.full_pose[:, 3:], x["betas"], x["transl"], flat_hand_mean=True)
    torch.testing.assert_close(again.vertices, o.vertices, rtol=0, atol=1e-12)


def test_pca_45_components_is_a_linear_map_of_axis_angle(layer64):
    # smplx treats num_pca_comps=45 as axis-angle, so check ours against its own axis-angle path.
    x = _inputs(4, B=3, width=45)
    o = layer64(**x, pca=True)
    aa = x["hand_pose"] @ layer64.hands_components
    ref = layer64(x["global_orient"], aa, x["betas"], x["transl"], pca=False)
    torch.testing.assert_close(o.vertices, ref.vertices, rtol=0, atol=1e-12)


def test_defaults_are_zero_pose_and_fewer_betas_are_zero_padded(layer64, smplx_model):
    o = layer64()
    assert o.vertices.shape == (1, 778, 3)
    ref = smplx_model(False, 45, True)
    z = torch.zeros(1, 3, dtype=F64)
    with torch.no_grad():
        s = ref(
            betas=torch.zeros(1, 10, dtype=F64),
            global_orient=z,
            hand_pose=torch.zeros(1, 45, dtype=F64),
            transl=z,
        )
    torch.testing.assert_close(o.vertices, s.vertices, **TOL)
    # With zero pose and shape the hand is the template.
    torch.testing.assert_close(o.vertices[0], layer64.v_template, rtol=0, atol=1e-12)

    b3 = torch.randn(2, 3, dtype=F64)
    padded = torch.cat([b3, torch.zeros(2, 7, dtype=F64)], -1)
    torch.testing.assert_close(layer64(betas=b3).vertices, layer64(betas=padded).vertices, rtol=0, atol=0)


def test_keypoints_are_joints_then_fingertips(layer64):
    assert FINGERS == ("thumb", "index", "middle", "ring", "pinky")
    assert MANO_TIP_VERTEX_IDS == (744, 320, 443, 554, 671)
    assert layer64.tip_vertex_ids.tolist() == [744, 320, 443, 554, 671]
    x = _inputs(5, B=2, width=45)
    o = layer64(**x)
    assert o.keypoints.shape == (2, 21, 3)
    torch.testing.assert_close(o.keypoints[:, :16], o.joints, rtol=0, atol=0)
    for i, vid in enumerate((744, 320, 443, 554, 671)):
        torch.testing.assert_close(o.keypoints[:, 16 + i], o.vertices[:, vid], rtol=0, atol=0)


def _area_weighted_normals_np(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(norm > 0, n / np.maximum(norm, 1e-300), 0.0)


def test_layer_normals_unit_and_area_weighted(layer64):
    x = _inputs(6, B=2, width=45)
    o = layer64(**x)
    n = o.normals
    assert n.shape == o.vertices.shape
    faces = layer64.faces.numpy()
    used = np.zeros(778, bool)
    used[faces.ravel()] = True
    lengths = n.norm(dim=-1)
    torch.testing.assert_close(lengths[:, used], torch.ones_like(lengths[:, used]), rtol=0, atol=1e-9)
    # A vertex in no face gets a zero vector, not NaN.
    assert torch.isfinite(n).all()
    assert (lengths[:, ~used] == 0).all()
    for b in range(2):
        ref = _area_weighted_normals_np(o.vertices[b].detach().numpy(), faces)
        np.testing.assert_allclose(n[b].detach().numpy(), ref, atol=1e-9)
    assert layer64(**x, return_normals=False).normals is None


def test_normals_rotate_with_the_hand(layer64):
    x = _inputs(7, B=1, width=45)
    o0 = layer64(torch.zeros(1, 3, dtype=F64), x["hand_pose"], x["betas"])
    o1 = layer64(x["global_orient"], x["hand_pose"], x["betas"], x["transl"])
    R = axis_angle_to_matrix(x["global_orient"])[0]
    torch.testing.assert_close(o1.normals[0], o0.normals[0] @ R.T, rtol=0, atol=1e-9)


def test_vertex_normals_point_outward_on_a_sphere():
    trimesh = pytest.importorskip("trimesh")
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.7)
    v = torch.as_tensor(np.asarray(sphere.vertices) + [0.1, -0.2, 0.3], dtype=F64)
    f = torch.as_tensor(np.asarray(sphere.faces), dtype=torch.int64)
    n = vertex_normals_torch(v[None], f)[0]
    radial = v - torch.tensor([0.1, -0.2, 0.3], dtype=F64)
    radial = radial / radial.norm(dim=-1, keepdim=True)
    torch.testing.assert_close(n.norm(dim=-1), torch.ones(len(v), dtype=F64), rtol=0, atol=1e-12)
    assert (n - radial).norm(dim=-1).max() < 0.05
    # Flipping the winding flips every normal.
    n_in = vertex_normals_torch(v[None], f[:, [0, 2, 1]])[0]
    torch.testing.assert_close(n_in, -n, rtol=0, atol=1e-12)


def test_axis_angle_to_matrix_gradcheck_including_zero():
    r = torch.tensor(
        [[0.0, 0.0, 0.0], [1e-6, -2e-6, 5e-7], [0.3, -0.2, 0.1], [1.0, 2.0, -0.5], [0.0, 3.0, 0.0]],
        dtype=F64,
        requires_grad=True,
    )
    assert torch.autograd.gradcheck(axis_angle_to_matrix, (r,), eps=1e-7, atol=1e-6)
    # Value at exactly zero is the identity, gradient there is the skew generator.
    z = torch.zeros(3, dtype=F64, requires_grad=True)
    R = axis_angle_to_matrix(z)
    torch.testing.assert_close(R, torch.eye(3, dtype=F64))
    (g,) = torch.autograd.grad(R[2, 1], z)  # d R21 / d r = e_x
    torch.testing.assert_close(g, torch.tensor([1.0, 0.0, 0.0], dtype=F64))


def test_gradients_flow_from_zero_hand_pose(layer64):
    g = torch.Generator().manual_seed(8)
    go = (torch.randn(2, 3, generator=g, dtype=F64) * 0.5).requires_grad_()
    hp = torch.zeros(2, 45, dtype=F64, requires_grad=True)
    tr = torch.zeros(2, 3, dtype=F64, requires_grad=True)
    betas = torch.zeros(2, 10, dtype=F64, requires_grad=True)
    w = torch.randn(2, 778, 3, generator=g, dtype=F64)
    o = layer64(go, hp, betas, tr)
    loss = (o.vertices * w).sum() + o.normals.sum() + o.keypoints.square().sum()
    loss.backward()
    for name, t in (("global_orient", go), ("hand_pose", hp), ("transl", tr), ("betas", betas)):
        assert t.grad is not None, name
        assert torch.isfinite(t.grad).all(), name
        assert t.grad.abs().max() > 0, name
    # Every finger joint influences the loss.
    assert (hp.grad.reshape(2, 15, 3).abs().amax(-1) > 0).all()


def test_layer_gradcheck_at_zero_hand_pose(layer64):
    g = torch.Generator().manual_seed(9)
    w = torch.randn(1, 778, 3, generator=g, dtype=F64)
    betas = torch.randn(1, 10, generator=g, dtype=F64)

    def f(go, hp, tr):
        return (layer64(go, hp, betas, tr, return_normals=False).vertices * w).sum()

    go = torch.tensor([[0.2, -0.1, 0.3]], dtype=F64, requires_grad=True)
    hp = torch.zeros(1, 45, dtype=F64, requires_grad=True)
    tr = torch.zeros(1, 3, dtype=F64, requires_grad=True)
    assert torch.autograd.gradcheck(f, (go, hp, tr), eps=1e-6, atol=1e-5)


def test_float32_layer_close_to_float64(mano_files, layer64):
    l32 = HandLayer(load_hand_asset(mano_files["plain"]))
    assert l32.v_template.dtype == torch.float32
    x = _inputs(10, B=2, width=45)
    o32 = l32(**{k: v.float() for k, v in x.items()})
    o64 = layer64(**x)
    assert o32.vertices.dtype == torch.float32
    torch.testing.assert_close(o32.vertices.double(), o64.vertices, rtol=0, atol=1e-5)


def _bad(layer, **kw):
    with pytest.raises(InputError) as ei:
        layer(**kw)
    return ei.value


def test_bad_inputs_raise_input_error(layer64):
    z = lambda *s: torch.zeros(*s, dtype=F64)  # noqa: E731
    assert _bad(layer64, hand_pose=z(2, 44)).field == "hand_pose"
    assert _bad(layer64, hand_pose=z(2, 6)).field == "hand_pose"  # PCA width without pca=True
    assert _bad(layer64, hand_pose=z(2, 46), pca=True).field == "hand_pose"
    assert _bad(layer64, hand_pose=z(2, 0), pca=True).field == "hand_pose"
    assert _bad(layer64, betas=z(2, 11)).field == "betas"
    assert _bad(layer64, global_orient=z(2, 3), hand_pose=z(3, 45)).field == "hand_pose"
    assert _bad(layer64, global_orient=z(2, 3), transl=z(3, 3)).field == "transl"
    assert _bad(layer64, hand_pose=z(2, 45), global_orient=z(2, 4)).field == "global_orient"
    assert _bad(layer64, global_orient=z(2, 3), betas=z(1, 10)).field == "betas"
    assert _bad(layer64, hand_pose=z(45)).field == "hand_pose"  # unbatched
    with pytest.raises(InputError):
        layer64.root_joint(z(1, 11))
    # InputError is a ValueError, so generic callers still catch it.
    assert isinstance(_bad(layer64, betas=z(1, 11)), ValueError)


@pytest.mark.parametrize(
    "names",
    [
        pytest.param(("hand_pose",), id="hand_pose"),
        pytest.param(("global_orient",), id="global_orient"),
        pytest.param(("transl",), id="transl"),
        pytest.param(("betas",), id="betas"),
        pytest.param(("global_orient", "hand_pose"), id="pose"),
        pytest.param(
            ("global_orient", "hand_pose", "betas", "transl"),
            id="all",
        ),
    ],
)
def test_float32_inputs_on_float64_layer(layer64, names):
    """Either computed as the float64 layer would on the rounded inputs, or InputError naming the field."""
    x = _inputs(12, B=2, width=45)
    mixed = {k: v.float() if k in names else v for k, v in x.items()}
    try:
        o = layer64(**mixed)
    except InputError as exc:
        assert exc.field in names
        return
    ref = layer64(**{k: v.double() for k, v in mixed.items()})
    assert o.vertices.dtype == F64
    torch.testing.assert_close(o.vertices, ref.vertices, rtol=0, atol=1e-12)


def test_empty_batch(layer64):
    try:
        o = layer64(hand_pose=torch.zeros(0, 45, dtype=F64))
    except InputError:
        return
    assert o.vertices.shape == (0, 778, 3)
    assert o.keypoints.shape == (0, 21, 3)


def test_the_hash_is_computed_once_and_names_the_hand():
    asset = load_hand_asset("builtin")
    assert asset.hash is asset.hash and len(asset.hash) == 16
    assert asset.identity() == {"name": "builtin", "hash": asset.hash, "side": "right"}
