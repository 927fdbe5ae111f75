"""evaluate_grasp end to end on the built-in hand: the issue's cases, determinism, input errors."""

import numpy as np
import pytest
import torch
import trimesh

from model.errors import InputError
from model.evaluation import EvaluationConfig, GraspMetrics, evaluate_grasp

from .conftest import FREE_FALL_CM, double_sided, palm_box, plates


def test_hand_3cm_away_fails_by_displacement(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    m = evaluate_grasp(hv, hf, box.vertices, box.faces, config=config)
    assert m.volume_cm3 == 0 and m.depth_cm == 0 and m.inside_hand_vertices == 0
    assert m.displacement_cm == pytest.approx(FREE_FALL_CM, abs=1e-5)  # nothing holds it: free fall
    assert m.displacement_cm > config.success_displacement_cm and not m.success


def test_hand_pushed_15mm_in_fails_by_volume(hand, config):
    hv, hf = hand
    box = palm_box(hv, -0.015)
    m = evaluate_grasp(hv, hf, box.vertices, box.faces, config=config)
    assert m.volume_cm3 > config.success_volume_cm3 and not m.success
    assert m.volume_cm3 == pytest.approx(m.inside_voxels * 0.125)
    assert 1.0 < m.depth_cm <= 1.5 + 1e-9  # the lowest vertex is 1.5 cm in, but near the box's rim


def test_figures_are_deterministic(hand, config):
    hv, hf = hand
    box = palm_box(hv, -0.005)
    a = evaluate_grasp(hv, hf, box.vertices, box.faces, config=config)
    b = evaluate_grasp(hv.copy(), hf.copy(), box.vertices.copy(), box.faces.copy(), config=config)
    assert b.vhacd_cache_hit
    assert (a.volume_cm3, a.depth_cm, a.displacement_cm, a.success) == (
        b.volume_cm3,
        b.depth_cm,
        b.displacement_cm,
        b.success,
    )
    assert a.volume_cm3 > 0 and a.depth_cm > 0


def test_double_sided_object_gives_the_clean_figures(hand, config):
    hv, hf = hand
    box = palm_box(hv, -0.01)
    v2, f2 = double_sided(box)
    clean = evaluate_grasp(hv, hf, box.vertices, box.faces, config=config)
    dbl = evaluate_grasp(hv, hf, v2, f2, config=config)
    assert dbl.object_cleaning.was_double_sided and not clean.object_cleaning.was_double_sided
    figures = ("volume_cm3", "depth_cm", "displacement_cm")
    assert [getattr(dbl, k) for k in figures] == [getattr(clean, k) for k in figures]
    assert clean.volume_cm3 > 5 and clean.depth_cm > 0.5


def test_a_pinch_succeeds(config):
    """Plates overlapping a 4.24 cm cube by 1 mm: no surface voxel centre is inside them (the centres
    are 1.2 mm inside the cube's faces) and friction holds the cube. Depth is measured at hand
    vertices, and the plates' corners are all outside the cube."""
    cube = trimesh.creation.box((0.0424, 0.0424, 0.0424))
    hand = plates(0.0202)
    m = evaluate_grasp(hand.vertices, hand.faces, cube.vertices, cube.faces, config=config)
    assert m.volume_cm3 == 0 and m.depth_cm == 0
    assert m.displacement_cm < 1.0 and m.success


def test_thresholds_come_from_the_config(config):
    cube = trimesh.creation.box((0.0424, 0.0424, 0.0424))
    hand = plates(0.0202)
    strict = EvaluationConfig(success_displacement_cm=0.01, cache_dir=config.cache_dir)
    assert not evaluate_grasp(hand.vertices, hand.faces, cube.vertices, cube.faces, config=strict).success


def test_accepts_torch_and_lists(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    m = evaluate_grasp(torch.as_tensor(hv), hf.tolist(), box.vertices.tolist(), box.faces, config=config)
    assert isinstance(m, GraspMetrics) and m.displacement_cm > 10


@pytest.mark.parametrize(
    ("which", "mutate", "field", "words"),
    [
        ("hand_vertices", lambda a: a[None], "hand_vertices", "(V, 3)"),
        ("hand_vertices", lambda a: np.where(np.arange(len(a))[:, None] == 3, np.nan, a), "hand_vertices", "NaN"),
        ("obj_vertices", lambda a: a[:, :2], "obj_vertices", "(V, 3)"),
        ("obj_vertices", lambda a: a * 1000, "obj_vertices", "metres"),
        ("obj_faces", lambda a: a + 100, "obj_faces", "index vertices"),
        ("obj_faces", lambda a: a + 0.5, "obj_faces", "integer"),
        ("hand_faces", lambda a: a[:, :2], "hand_faces", "(F, 3)"),
        ("obj_vertices", lambda a: a.astype(str), "obj_vertices", "numeric"),
    ],
)
def test_bad_inputs_are_one_line_input_errors(hand, config, which, mutate, field, words):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    args = {"hand_vertices": hv, "hand_faces": hf, "obj_vertices": box.vertices, "obj_faces": box.faces}
    args[which] = mutate(np.asarray(args[which]))
    if which == "obj_vertices" and words == "numeric":
        args[which] = np.full(args[which].shape, "x")
    with pytest.raises(InputError) as exc:
        evaluate_grasp(**args, config=config)
    assert exc.value.field == field and words in str(exc.value) and field in str(exc.value)
    assert "\n" not in str(exc.value)
