"""The six-direction hold test: a hand that touches nothing fails every direction; a closed shell
around a small box holds it against gravity from all six."""

from dataclasses import replace

import numpy as np
import trimesh

from model.evaluation import evaluate_grasp
from model.evaluation.hold import HOLD_DIRECTIONS, hold_gravities, hold_test
from model.evaluation.simulation import prepared_object

from .conftest import FREE_FALL_CM, palm_box


def shell(inner_half_m: float, wall_m: float = 0.005) -> trimesh.Trimesh:
    """A closed hollow cube: the outer box and the inner box wound inwards, as one mesh."""
    outer = trimesh.creation.box([2 * (inner_half_m + wall_m)] * 3)
    inner = trimesh.creation.box([2 * inner_half_m] * 3)
    inner.faces = inner.faces[:, ::-1]
    return trimesh.util.concatenate([outer, inner])


def test_gravities_are_the_six_axis_directions_at_the_protocol_magnitude(config):
    g = hold_gravities(config.simulation)
    assert g.shape == (6, 3)
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 9.8)
    np.testing.assert_allclose(g[2], config.simulation.gravity_m_s2)  # "+y" is the protocol's drop
    assert HOLD_DIRECTIONS == ("+x", "-x", "+y", "-y", "+z", "-z")
    np.testing.assert_allclose(g[0::2] + g[1::2], 0)


def test_a_hand_far_from_the_object_fails_all_six(hand, config):
    """20 cm below the palm: further than the 10.7 cm an object falls in the drop's 35 steps, so it
    falls freely whichever way gravity points."""
    hv, hf = hand
    box = palm_box(hv, 0.2)
    m = evaluate_grasp(hv, hf, box.vertices, box.faces, config=replace(config, hold_test=True))
    assert m.hold_directions == 0 and m.strict_success is False
    np.testing.assert_allclose(m.hold_displacements_cm, FREE_FALL_CM, atol=1e-4)  # free fall every way
    assert m.hold_displacements_cm[2] == m.displacement_cm
    assert m.epsilon == 0 and not m.force_closure and m.closure_contacts == 0


def test_a_closed_shell_around_a_small_box_holds_all_six(config):
    box = trimesh.creation.box((0.03, 0.03, 0.03))
    cage = shell(0.0149)  # 0.1 mm into every face: contacts all round
    with prepared_object(box.vertices, box.faces, config.vhacd, config.cache_dir) as obj:
        r = hold_test(cage.vertices, cage.faces, obj, config.simulation, 2.0)
    assert r.hold_directions == 6 and r.all_hold and all(r.holds)
    assert max(r.displacements_cm) < 1.0


def test_a_palm_under_a_box_holds_only_the_directions_it_blocks(hand, config):
    """The rest hand's palm faces -z and a box rests against it from below: gravity along +z pushes
    the box into the palm (it holds), along -z it falls away."""
    hv, hf = hand
    box = palm_box(hv, -0.001)
    with prepared_object(box.vertices, box.faces, config.vhacd, config.cache_dir) as obj:
        r = hold_test(hv, hf, obj, config.simulation, 2.0)
    d = dict(zip(HOLD_DIRECTIONS, r.displacements_cm, strict=True))
    assert d["+z"] < 2.0 and d["-z"] > 2.0
    assert not r.all_hold and r.hold_directions == sum(r.holds)


def test_without_the_flag_there_is_no_hold_figure(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    m = evaluate_grasp(hv, hf, box.vertices, box.faces, config=config)
    assert m.hold_displacements_cm is None and m.hold_directions is None and m.strict_success is None


def test_known_drops_are_reused_not_rerun(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    with prepared_object(box.vertices, box.faces, config.vhacd, config.cache_dir) as obj:
        r = hold_test(hv, hf, obj, config.simulation, 2.0, known={(0.0, 9.8, 0.0): 1.25})
    assert r.displacements_cm[2] == 1.25 and r.holds[2]
    assert r.hold_directions == 1


def test_a_protocol_failure_skips_the_hold_drops_when_asked(hand, config):
    """Without hold_failures a grasp the protocol fails is strictly failed outright: its +y drop is
    one of the six, so no other drop could change that."""
    hv, hf = hand
    box = palm_box(hv, 0.2)
    m = evaluate_grasp(hv, hf, box.vertices, box.faces, config=replace(config, hold_test=True, hold_failures=False))
    assert not m.success and m.strict_success is False
    assert m.hold_displacements_cm is None and m.hold_directions is None


def test_a_passing_grasp_still_gets_all_six_drops_without_hold_failures(config):
    """Six plates, one against each face of a 2.48 cm cube and 0.1 mm into it: the cube is held every
    way, and no surface voxel's centre (on the 0.5 cm grid, 2.4 mm inside the faces) is in a plate."""
    box = trimesh.creation.box((0.0248, 0.0248, 0.0248))
    plates = []
    for axis in range(3):
        for sign in (-1, 1):
            extent = np.full(3, 0.035)
            extent[axis] = 0.005
            centre = np.zeros(3)
            centre[axis] = sign * (0.0123 + 0.0025)
            plates.append(trimesh.creation.box(extent, trimesh.transformations.translation_matrix(centre)))
    cage = trimesh.util.concatenate(plates)
    m = evaluate_grasp(
        cage.vertices, cage.faces, box.vertices, box.faces, config=replace(config, hold_test=True, hold_failures=False)
    )
    assert m.success and m.strict_success is True and m.hold_directions == 6
    assert len(m.hold_displacements_cm) == 6


def test_an_off_axis_protocol_drop_does_not_decide_the_hold(hand, config):
    """With gravity off the six axes the protocol's drop is not one of them, so a failed drop says
    nothing about the six: they run."""
    hv, hf = hand
    box = palm_box(hv, 0.2)
    g = 9.8 / np.sqrt(2)
    sim = replace(config.simulation, gravity_m_s2=(0.0, g, g))
    m = evaluate_grasp(
        hv, hf, box.vertices, box.faces, config=replace(config, simulation=sim, hold_test=True, hold_failures=False)
    )
    assert not m.success and m.hold_directions == 0 and m.strict_success is False
