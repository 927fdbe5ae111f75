"""Contact and avoid regions: their three forms, the CLI's spelling, what they select, the errors
that name their field, and the decoding that keeps every finger's points inside a region."""

import numpy as np
import pytest
import torch

from model.contact.regions import MIN_CONTACT_POINTS, PointRegion, avoid_mask, contact_mask
from model.cvae.decoding import decode_labels
from model.errors import InputError

GRID = np.stack(np.meshgrid(*[np.linspace(-0.05, 0.05, 11)] * 3, indexing="ij"), -1).reshape(-1, 3)


def test_three_forms_select_their_points():
    box = PointRegion.of({"box": {"min": [0, -1, -1], "max": [1, 1, 1]}}, "contact_region")
    assert box.select(GRID).sum() == 6 * 121 and np.all(GRID[box.select(GRID), 0] >= 0)
    ball = PointRegion.of({"sphere": {"center": [0, 0, 0], "radius": 0.011}}, "avoid_region")
    assert ball.select(GRID).sum() == 7  # the centre and its 6 neighbours 1 cm away
    mask = np.zeros(len(GRID), dtype=bool)
    mask[::3] = True
    m = PointRegion.of({"mask": mask.tolist()}, "contact_region")
    np.testing.assert_array_equal(m.select(GRID), mask)
    assert PointRegion.of(box.to_json(), "x").select(GRID).sum() == box.select(GRID).sum()


def test_cli_forms(tmp_path):
    assert PointRegion.parse("box:0,-1,-1,1,1,1", "contact_region").select(GRID).sum() == 6 * 121
    assert PointRegion.parse("sphere:0,0,0,0.011", "avoid_region").select(GRID).sum() == 7
    np.save(tmp_path / "m.npy", np.arange(len(GRID)) < 40)
    assert PointRegion.parse(str(tmp_path / "m.npy"), "contact_region").select(GRID).sum() == 40
    for bad in ("box:1,2,3", "sphere:a,b,c,d", "cube:1,2,3,4", str(tmp_path / "none.npy")):
        with pytest.raises(InputError) as e:
            PointRegion.parse(bad, "avoid_region")
        assert e.value.field == "avoid_region"


@pytest.mark.parametrize(
    "spec, field",
    [
        ({}, "contact_region"),
        ({"box": {"min": [0, 0, 0], "max": [1, 1, 1]}, "sphere": {}}, "contact_region"),
        ({"box": {"min": [0, 0, 0], "max": [1, 0, 1]}}, "contact_region.box"),
        ({"box": {"min": [0, 0, 0]}}, "contact_region.box.max"),
        ({"box": {"min": [0, 0, "a"], "max": [1, 1, 1]}}, "contact_region.box.min"),
        ({"sphere": {"center": [0, 0, 0], "radius": 0}}, "contact_region.sphere.radius"),
        ({"sphere": {"center": [0, 0], "radius": 1}}, "contact_region.sphere.center"),
        ({"mask": [0.5, 1.0]}, "contact_region.mask"),
    ],
)
def test_malformed_regions_name_their_field(spec, field):
    with pytest.raises(InputError) as e:
        PointRegion.of(spec, "contact_region")
    assert e.value.field == field


def test_regions_that_leave_too_little_are_refused():
    tiny = PointRegion.of({"sphere": {"center": [0, 0, 0], "radius": 0.011}}, "contact_region")
    with pytest.raises(InputError, match="holds 7 of") as e:
        contact_mask(tiny, GRID)
    assert e.value.field == "contact_region"
    nowhere = PointRegion.of({"box": {"min": [1, 1, 1], "max": [2, 2, 2]}}, "avoid_region")
    with pytest.raises(InputError, match="none of the cloud") as e:
        avoid_mask(nowhere, GRID)
    everything = PointRegion.of({"box": {"min": [-1, -1, -1], "max": [1, 1, 1]}}, "avoid_region")
    with pytest.raises(InputError, match="leaving fewer than") as e:
        avoid_mask(everything, GRID)
    assert e.value.field == "avoid_region"
    short = PointRegion.of({"mask": [True] * 10}, "contact_region")
    with pytest.raises(InputError, match="10 entries") as e:
        contact_mask(short, GRID)
    assert e.value.field == "contact_region.mask"
    # Outliers do not count towards a region.
    half = PointRegion.of({"box": {"min": [0, -1, -1], "max": [1, 1, 1]}}, "contact_region")
    kept = GRID[:, 0] < -0.001
    with pytest.raises(InputError):
        contact_mask(half, GRID, kept)
    assert contact_mask(half, GRID).sum() >= MIN_CONTACT_POINTS


def test_decoding_keeps_every_finger_inside_the_allowed_points():
    g = torch.Generator().manual_seed(0)
    xyz = torch.as_tensor(GRID, dtype=torch.float32)
    logits = torch.randn(3, 6, len(GRID), generator=g)
    logits[:, 0] -= 2.0  # most points would be some finger's
    allowed = GRID[:, 2] > 0.025  # the top two layers
    lab = decode_labels(logits, xyz, (1, 1, 1, 1, 1), k=8, patch_radius=0.02, allowed=allowed).numpy()
    assert np.all(lab[:, ~allowed] == 0)
    for row in lab:
        assert all((row == c).sum() >= 8 for c in range(1, 6))
    free = decode_labels(logits, xyz, (1, 1, 1, 1, 1), k=8, patch_radius=0.02).numpy()
    assert np.any(free[:, ~allowed] > 0)  # the region is what kept them out


def test_mirrored_regions():
    box = PointRegion.of({"box": {"min": [0.01, 0, 0], "max": [0.03, 1, 1]}}, "r").mirrored()
    np.testing.assert_allclose(box.low, [-0.03, 0, 0])
    np.testing.assert_allclose(box.high, [-0.01, 1, 1])
    ball = PointRegion.of({"sphere": {"center": [0.02, 0.01, 0], "radius": 0.01}}, "r").mirrored()
    np.testing.assert_allclose(ball.center, [-0.02, 0.01, 0])
