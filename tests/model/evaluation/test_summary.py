"""summarize: success rate and means over all and over successful grasps."""

import pytest

from model.errors import InputError
from model.evaluation import GraspMetrics, summarize
from model.evaluation.meshes import CleaningReport

_CLEAN = CleaningReport(0, 0, 0, 0, 0, 0)


def _m(vol, depth, disp, ok):
    return GraspMetrics(vol, depth, disp, ok, 0, 0, 0, 1, True, _CLEAN)


def test_means_over_all_and_successful():
    ms = [_m(1.0, 0.2, 0.5, True), _m(3.0, 0.4, 1.5, True), _m(8.0, 1.2, 9.0, False), _m(0.0, 0.0, 10.0, False)]
    s = summarize(ms)
    assert (s.count, s.successes, s.success_rate) == (4, 2, 0.5)
    assert s.successful is not None
    assert (s.successful.volume_cm3, s.successful.depth_cm, s.successful.displacement_cm) == pytest.approx(
        (2.0, 0.3, 1.0)
    )
    assert (s.all.volume_cm3, s.all.depth_cm, s.all.displacement_cm) == pytest.approx((3.0, 0.45, 5.25))
    assert (s.all.count, s.successful.count) == (4, 2)


def test_no_success_and_empty():
    s = summarize([_m(8.0, 1.0, 9.0, False)])
    assert s.successful is None and s.success_rate == 0.0 and s.all.volume_cm3 == 8.0
    with pytest.raises(InputError, match="empty"):
        summarize([])


def test_wilson_interval():
    from model.evaluation.summary import wilson_interval

    lo, hi = wilson_interval(31, 40)  # 77.5 %
    assert 0.62 < lo < 0.63 and 0.87 < hi < 0.89
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_paired_difference_agrees_with_the_large_sample_interval_and_is_tighter_than_two_wilsons():
    import numpy as np

    from model.evaluation.summary import paired_difference, wilson_interval

    n, both, only_a, only_b = 1000, 700, 100, 60
    a = [1] * both + [1] * only_a + [0] * only_b + [0] * (n - both - only_a - only_b)
    b = [1] * both + [0] * only_a + [1] * only_b + [0] * (n - both - only_a - only_b)
    d, (lo, hi) = paired_difference(a, b)
    se = np.sqrt((only_a + only_b) / n**2 - (only_a - only_b) ** 2 / n**3)  # McNemar's Wald form
    assert d == pytest.approx(0.04)
    assert lo == pytest.approx(d - 1.96 * se, abs=2e-3) and hi == pytest.approx(d + 1.96 * se, abs=2e-3)
    # Unpaired, the two rates' own intervals overlap; paired, 0 is excluded.
    assert wilson_interval(800, n)[0] < wilson_interval(760, n)[1] and lo > 0


def test_paired_difference_of_a_method_with_itself_is_zero_and_errors_name_the_problem():
    from model.evaluation.summary import paired_difference

    d, (lo, hi) = paired_difference([True, False, True, True], [True, False, True, True])
    assert d == 0 and lo < 0 < hi
    with pytest.raises(InputError, match="equal-length"):
        paired_difference([True], [True, False])
