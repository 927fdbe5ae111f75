import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from model.dcog.interior import TOLERANCE_M, InteriorGrid, blocked_all_ways, interior_depth


def _cloud(mesh: trimesh.Trimesh, n: int = 3000, seed: int = 0) -> np.ndarray:
    return np.asarray(trimesh.sample.sample_surface(mesh, n, seed=seed)[0])


@pytest.fixture(scope="module")
def book():
    """A 28 x 19 x 3 cm slab, 3,000 points: about 6 mm apart, half as far as its middle is deep."""
    return _cloud(trimesh.creation.box((0.28, 0.19, 0.03)))


def _depth(grid, q) -> np.ndarray:
    return interior_depth(torch.as_tensor(np.asarray(q, dtype=np.float32))[None], grid)[0].numpy()


def test_blocked_all_ways_finds_the_inside_of_a_hollow_cube_and_not_of_an_open_one():
    shell = np.zeros((7, 7, 7), dtype=bool)
    shell[1:6, 1:6, 1:6] = True
    shell[2:5, 2:5, 2:5] = False
    inside = blocked_all_ways(shell)
    assert inside[2:5, 2:5, 2:5].all() and inside.sum() == 27  # a shell cell sees out on its own side
    shell[2:5, 2:5, 5] = False  # lid off: every cell of the hollow sees out along +z
    assert not blocked_all_ways(shell)[2:5, 2:5, 2:5].any()


def test_the_middle_of_a_book_reads_its_depth_and_outside_reads_nothing(book):
    grid = InteriorGrid.build(book)
    assert grid is not None
    d = _depth(grid, [[0, 0, 0], [0.05, -0.04, 0.004], [0, 0, 0.03], [0.2, 0, 0], [0, 0, 0.017]])
    assert d[0] == pytest.approx(0.015 - TOLERANCE_M, abs=0.003)  # mid-slab: 1.5 cm from either face
    assert 0.002 < d[1] <= 0.011 - TOLERANCE_M  # 1.1 cm deep, where the inside meets the shell
    assert d[2] == d[3] == 0.0 and d[4] < 1e-3  # outside, beside it, 2 mm above its face


def test_the_gradient_points_out_through_the_nearest_face(book):
    grid = InteriorGrid.build(book)
    v = torch.tensor([[[0.02, 0.01, 0.006]]], requires_grad=True)
    interior_depth(v, grid).sum().backward()
    g = v.grad[0, 0].numpy()
    assert g[2] < 0 and abs(g[2]) > 3 * np.abs(g[:2]).max()  # descending the depth moves +z, out the top


def test_open_clouds_and_sparse_ones_have_no_inside(book):
    assert InteriorGrid.build(book[book[:, 2] < 0.014]) is None  # the top face unseen
    assert InteriorGrid.build(book[:150]) is None


def test_rotating_the_cloud_rotates_the_grid():
    pts = _cloud(trimesh.creation.box((0.06, 0.045, 0.11)), 2000, seed=1)
    Q = Rotation.from_euler("xyz", [30, -70, 110], degrees=True).as_matrix()
    probes = np.random.default_rng(0).uniform(-0.04, 0.04, (500, 3)) * [1, 0.75, 1.5]
    a = _depth(InteriorGrid.build(pts), probes)
    b = _depth(InteriorGrid.build(pts @ Q.T + [0.1, -0.2, 0.3]), probes @ Q.T + [0.1, -0.2, 0.3])
    assert (a > 0.005).sum() >= 80  # of 500, a fifth 8 mm or more inside
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_the_sparse_reading_is_torchs_trilinear_interpolation(book):
    grid = InteriorGrid.build(book)
    v = torch.tensor(np.random.default_rng(1).uniform(-0.15, 0.15, (2, 3000, 3)) * [1, 0.7, 0.15], requires_grad=True)
    v32 = v.float()
    d = interior_depth(v32, grid)
    size = torch.tensor(grid.depth.shape) - 1
    g = 2 * (v32 @ grid.to_cells_t + grid.offset_t) / size - 1
    depth = torch.as_tensor(grid.depth, dtype=torch.float32)[None, None].expand(2, -1, -1, -1, -1)
    ref = torch.nn.functional.grid_sample(depth, g.flip(-1)[:, :, None, None], align_corners=True)[:, 0, :, 0, 0]
    assert (ref > 0).sum() > 100
    np.testing.assert_allclose(d.detach().numpy(), ref.detach().numpy(), atol=1e-7)
    (gd,) = torch.autograd.grad(d.sum(), v, retain_graph=True)
    (gr,) = torch.autograd.grad(ref.sum(), v)
    np.testing.assert_allclose(gd.numpy(), gr.numpy(), atol=1e-4)  # float32, summed in another order
