"""Depth images: reading, back-projection against known geometry, the table, the object on it."""

import io

import numpy as np
import pytest
from PIL import Image

from model.errors import InputError
from model.io.depth import Intrinsics, back_project, object_from_depth, read_depth, read_mask

K = Intrinsics(fx=500.0, fy=500.0, cx=159.5, cy=119.5)
H, W = 240, 320


def _rays() -> np.ndarray:
    r, c = np.mgrid[0:H, 0:W]
    return np.stack([(c - K.cx) / K.fx, (r - K.cy) / K.fy, np.ones((H, W))], -1)


def render(box_lo=None, box_hi=None, table_z: float = 0.8, tilt: float = 0.0) -> np.ndarray:
    """Depth (z, metres) of a table (the plane through (0, 0.1, table_z) tilted about x) and an
    axis-aligned box in the camera frame, per pixel: the nearest hit of each ray."""
    d = _rays()
    n = np.array([0.0, -np.cos(tilt), -np.sin(tilt)])  # facing the camera, up is -y
    p0 = np.array([0.0, 0.1, table_z])
    t = (p0 @ n) / (d @ n)
    t = np.where(t > 0, t, np.inf)
    if box_lo is not None:
        lo, hi = np.asarray(box_lo), np.asarray(box_hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = lo / d, hi / d
        tmin = np.minimum(t1, t2).max(-1)
        tmax = np.maximum(t1, t2).min(-1)
        hit = (tmax >= tmin) & (tmax > 0)
        t = np.where(hit & (tmin < t), tmin, t)
    return np.where(t < 5.0, t, 0.0)  # z = t, as d has z = 1; no reading beyond the sensor's 5 m


def test_a_wall_at_half_a_metre_back_projects_to_half_a_metre():
    pts, pix = back_project(np.full((H, W), 0.5), K)
    assert pts.shape == (H * W, 3) and np.allclose(pts[:, 2], 0.5)
    assert pts[:, 0].min() == pytest.approx(-K.cx / K.fx * 0.5) and pts[:, 1].max() == pytest.approx(
        (H - 1 - K.cy) / K.fy * 0.5
    )
    assert (pix[:, 0] < H).all() and (pix[:, 1] < W).all()


def test_a_box_on_a_table_is_found_with_and_without_a_mask():
    lo, hi = np.array([-0.04, 0.02, 0.68]), np.array([0.04, 0.1, 0.76])  # standing on the table (y = 0.1)
    depth = render(lo, hi)
    found = object_from_depth(depth, K)
    n, p = found.plane
    assert np.allclose(n, [0, -1, 0], atol=0.01) and p[1] == pytest.approx(0.1, abs=0.002)  # normal to the camera side
    inside = np.all((found.points >= lo - 0.002) & (found.points <= hi + 0.002), axis=1)
    assert inside.mean() > 0.98 and len(found.points) > 500
    assert any("nearest the image centre" in s for s in found.notes)
    # The mask says which pixels are the box: the same points.
    boxed = render(lo, hi) < render() - 1e-6
    masked = object_from_depth(depth, K, mask=boxed)
    assert np.all((masked.points >= lo - 0.002) & (masked.points <= hi + 0.002), axis=1).all()


def test_png_in_millimetres_and_npy_in_metres():
    depth = render(table_z=0.9)
    mm = np.round(depth * 1000).astype(np.uint16)
    buf = io.BytesIO()
    Image.fromarray(mm).save(buf, format="PNG")
    back = read_depth(buf.getvalue(), "d.png")
    assert np.abs(back - depth).max() < 0.0006
    np.save(arr := io.BytesIO(), depth.astype(np.float32))
    assert np.allclose(read_depth(arr.getvalue(), "d.npy"), depth, atol=1e-6)
    assert np.allclose(read_depth(arr.getvalue(), "d.npy", units="mm"), depth / 1000, atol=1e-9)


def _err(fn, *args, **kw) -> InputError:
    with pytest.raises(InputError) as e:
        fn(*args, **kw)
    return e.value


def test_bad_depth_inputs_name_their_field():
    eight = io.BytesIO()
    Image.fromarray(np.full((H, W), 80, dtype=np.uint8)).save(eight, format="PNG")
    assert "16-bit" in str(e := _err(read_depth, eight.getvalue(), "d.png")) and e.field == "depth"
    np.save(ints := io.BytesIO(), np.full((H, W), 500, dtype=np.int16))
    assert "float32" in str(e := _err(read_depth, ints.getvalue(), "d.npy")) and e.field == "depth"
    np.save(zeros := io.BytesIO(), np.zeros((H, W), dtype=np.float32))
    assert "no reading" in str(e := _err(read_depth, zeros.getvalue(), "d.npy")) and e.field == "depth"
    assert _err(read_depth, b"x", "d.jpg").field == "depth"
    np.save(small := io.BytesIO(), np.ones((10, 10), dtype=np.uint8))
    assert _err(read_mask, small.getvalue(), "m.npy", (H, W)).field == "mask"
    assert _err(Intrinsics.of, {"fx": 500, "fy": 500, "cx": 1}).field == "intrinsics"
    assert _err(Intrinsics.of, {"fx": 0, "fy": 500, "cx": 1, "cy": 1}).field == "intrinsics.fx"
    assert _err(Intrinsics.of, {"fx": 500, "fy": -1, "cx": 1, "cy": 1}).field == "intrinsics.fy"
    assert Intrinsics.of([500, 500, 160, 120]) == Intrinsics(500.0, 500.0, 160.0, 120.0)
    # A table and nothing on it.
    assert _err(object_from_depth, render(), K).field == "depth"
