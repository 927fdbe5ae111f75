import numpy as np
import pytest

from model.errors import InputError
from model.evaluation.diversity import map_disagreement, tip_spread


def test_map_disagreement():
    a = np.array([0, 1, 1, 2, 0, 0])
    assert map_disagreement(np.stack([a, a])) == 0.0
    b = np.array([0, 1, 3, 0, 0, 5])  # touched by either: points 1, 2, 3, 5; differ at 2, 3, 5
    assert map_disagreement(np.stack([a, b])) == pytest.approx(3 / 4)
    c = np.array([4, 0, 0, 0, 4, 0])  # disjoint from a
    assert map_disagreement(np.stack([a, c])) == 1.0
    assert map_disagreement(np.stack([a, b, c])) == pytest.approx((3 / 4 + 1 + 1) / 3)
    with pytest.raises(InputError):
        map_disagreement(a[None])


def test_tip_spread():
    t = np.zeros((2, 5, 3))
    t[1, :, 0] = 0.02
    assert tip_spread(t) == pytest.approx(0.02)
    t3 = np.concatenate([t, t[1:] * 2])
    assert tip_spread(t3) == pytest.approx((0.02 + 0.04 + 0.02) / 3)
    with pytest.raises(InputError):
        tip_spread(np.zeros((1, 5, 3)))
