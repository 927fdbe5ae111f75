"""Size notes: objects at the edges of a hand's range are named by their size; too small is refused."""

import numpy as np
import pytest
import torch
import trimesh

from model.dcog.config import DCoGConfig
from model.dcog.generate import generate_grasp
from model.dcog.object_size import ObjectSize, object_size, size_notes
from model.errors import InputError
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions


def _surface(mesh: trimesh.Trimesh, n: int = 600) -> np.ndarray:
    return np.asarray(trimesh.sample.sample_surface(mesh, n, seed=0)[0])


def _rotated(pts: np.ndarray) -> np.ndarray:
    R = trimesh.transformations.random_rotation_matrix(np.random.default_rng(4).random(3))[:3, :3]
    return pts @ R.T + [0.3, -0.2, 0.1]


def test_object_size_reads_principal_extents_in_any_frame():
    s = object_size(_rotated(_surface(trimesh.creation.box((0.12, 0.05, 0.03)))))
    # Sampling tilts the principal axes by about a degree, which lengthens the short extents.
    assert s.length_m == pytest.approx(0.12, abs=4e-3)
    assert s.width_m == pytest.approx(0.05, abs=4e-3)
    assert s.thickness_m == pytest.approx(0.03, abs=4e-3)


def test_a_hand_sized_object_gets_no_note():
    assert size_notes(ObjectSize(0.08, 0.06, 0.05)) == []
    assert size_notes(ObjectSize(0.30, 0.02, 0.01)) == []


def test_the_notes_name_the_size():
    (bead,) = size_notes(object_size(_surface(trimesh.creation.icosphere(3, radius=0.004))))
    assert bead.startswith("the object is 0.8 cm across: smaller than a fingertip pinch")
    (big,) = size_notes(object_size(_rotated(_surface(trimesh.creation.box((1.0, 0.6, 0.4))))))
    assert big.startswith("the object is 1 m across: larger than a hand spans")
    g = np.stack(np.meshgrid(np.linspace(-0.06, 0.06, 25), np.linspace(-0.03, 0.03, 13)), -1).reshape(-1, 2)
    sheet = _rotated(np.c_[g, np.zeros(len(g))])
    (flat,) = size_notes(object_size(sheet))
    assert flat.startswith("the object is flat (0.0 cm thick, 12 cm x 6.0 cm)")
    wire = _surface(trimesh.creation.cylinder(radius=0.001, height=0.12))
    (line,) = size_notes(object_size(wire))
    assert line.startswith("the object is nearly a line (0.2 cm wide, 12 cm long)")


def test_under_five_millimetres_is_refused_with_the_size():
    with pytest.raises(InputError, match=r"the object is 3 mm across: too small for two fingertips"):
        size_notes(object_size(_surface(trimesh.creation.icosphere(3, radius=0.0015))))


def test_grasp_results_carry_the_note_and_refuse_a_speck():
    asset = load_hand_asset("builtin")
    layer, regions = HandLayer(asset, dtype=torch.float64), hand_regions(asset)
    cfg = DCoGConfig(iterations=2, directions=1)
    bead = _surface(trimesh.creation.icosphere(3, radius=0.4), 600)  # 8 mm in cm
    res = generate_grasp(layer, regions, bead, config=cfg, units="cm")
    assert any(n.startswith("the object is 0.8 cm across") for n in res.notes)
    normal = generate_grasp(layer, regions, _surface(trimesh.creation.box((0.08, 0.06, 0.05))), config=cfg)
    assert not any("the object is" in n for n in normal.notes)
    with pytest.raises(InputError, match="3 mm across"):
        generate_grasp(layer, regions, bead * 0.375, config=cfg, units="cm")
