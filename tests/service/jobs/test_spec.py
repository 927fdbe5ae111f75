"""A job's spec is checked completely before acceptance, with the service's own limits."""

import numpy as np
import pytest

from model.errors import InputError
from service.jobs.spec import GraspSpec, ReturnOptions, check_grasp, finger_weights_from
from service.settings import Settings


@pytest.fixture
def cloud(box_cloud):
    return box_cloud


def _err(spec, settings=None) -> InputError:
    with pytest.raises(InputError) as e:
        check_grasp(spec, settings or Settings(job_store=":memory:"))
    return e.value


def test_check_normalises_and_keeps_options(cloud):
    spec = check_grasp(
        GraspSpec(points=cloud.astype(np.float32) * 100, units="cm", iterations=50, seed=4),
        Settings(job_store=":memory:"),
    )
    assert spec.points.dtype == np.float64 and spec.units == "cm" and spec.iterations == 50 and spec.seed == 4
    back = GraspSpec.from_stored(spec.options_json(), *spec.arrays())
    assert np.array_equal(back.points, spec.points) and back.config() == spec.config()


def test_progress_counts_the_second_map_one_drawn_map_may_need(cloud):
    from model.dcog.scene import Scene

    one = GraspSpec(points=cloud, iterations=50)
    assert one.max_maps == 2 and one.total_iterations == 100
    assert GraspSpec.total_iterations_from(one.options_json()) == 100
    assert GraspSpec(points=cloud, iterations=50, n_samples=3).total_iterations == 150
    given = GraspSpec(points=cloud, iterations=50, contact_map=np.ones(len(cloud), dtype=np.int64))
    seen = GraspSpec(points=cloud, iterations=50, scene=Scene.of(camera=np.array([0.0, -0.4, 0.1])))
    assert given.total_iterations == 50 and seen.total_iterations == 50
    # A job stored before the count was kept: its n_samples.
    assert GraspSpec.total_iterations_from('{"n_samples": 1, "iterations": 50}') == 50


def test_limits_come_from_the_settings(cloud):
    small = Settings(job_store=":memory:", max_points=100, max_iterations=40, max_samples=2, max_directions=6)
    assert _err(GraspSpec(points=cloud), small).field == "points"
    ok = cloud[:100]
    assert _err(GraspSpec(points=ok, iterations=41), small).field == "iterations"
    assert _err(GraspSpec(points=ok, iterations=40, n_samples=3), small).field == "n_samples"
    assert _err(GraspSpec(points=ok, iterations=40, directions=7), small).field == "directions"
    assert check_grasp(GraspSpec(points=ok, iterations=40, n_samples=2, directions=6), small).iterations == 40


def test_contact_map_checks(cloud):
    n = len(cloud)
    assert _err(GraspSpec(points=cloud, contact_map=np.zeros(n - 1, int))).field == "contact_map"
    lab = np.arange(n) % 6
    assert _err(GraspSpec(points=cloud, contact_map=lab, n_samples=2)).field == "n_samples"
    no_pinky = np.where(lab == 5, 0, lab)
    assert "pinky" in str(_err(GraspSpec(points=cloud, contact_map=no_pinky)))
    fw = finger_weights_from({"pinky": 0})
    assert check_grasp(
        GraspSpec(points=cloud, contact_map=no_pinky, finger_weights=fw), Settings(job_store=":memory:")
    ).finger_weights == (1, 1, 1, 1, 0)
    with pytest.raises(InputError, match="unknown finger"):
        finger_weights_from({"toe": 1})


def test_bad_values(cloud):
    bad = cloud.copy()
    bad[3, 1] = np.nan
    assert "NaN" in str(_err(GraspSpec(points=bad)))
    assert _err(GraspSpec(points=cloud, finger_weights=(0, 0, 0, 0, 0))).field == "finger_weights"
    assert _err(GraspSpec(points=cloud, units="inch")).field == "units"


def test_return_options_trim_the_stored_result_for_every_adapter():
    stored = {"mano": {"transl": [0.0, 0.0, 0.1]}, "vertices": [[0.0, 1.0, 2.0]], "joints": [[1.0, 1.0, 1.0]]}
    stored["trajectory"] = [[[0.0, 0.0, 0.0]]]
    faces = np.array([[0, 1, 2], [2, 1, 3]])
    bare = ReturnOptions().trim(stored, faces)
    assert bare == {"mano": stored["mano"], "vertices": None, "joints": None, "trajectory": None, "faces": None}
    full = ReturnOptions(vertices=True, faces=True, joints=True, trajectory=True).trim(stored, faces)
    assert full["faces"] == [[0, 1, 2], [2, 1, 3]] and full["vertices"] == stored["vertices"]
    assert full["trajectory"] == stored["trajectory"] and stored["vertices"] is not None  # the stored form stays
    assert ReturnOptions(joints=True).trim(stored, faces)["joints"] == [[1.0, 1.0, 1.0]]
