"""Bad input to DCoG raises InputError naming the field, with a one-line message."""

import numpy as np
import pytest

from model.dcog.config import DCoGConfig
from model.dcog.inputs import validate_cloud, validate_contact_map
from model.errors import InputError


def _cloud(n=500, seed=0):
    return np.random.default_rng(seed).normal(size=(n, 3)) * 0.03


def _check(exc, field, *words):
    assert exc.value.field == field
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_good_cloud_centred_and_scaled():
    p = _cloud() * 1000 + 250.0  # millimetres, off-centre
    c, frame = validate_cloud(p, "mm")
    np.testing.assert_allclose(c.mean(0), 0, atol=1e-12)
    np.testing.assert_allclose(frame.to_caller(c), p, atol=1e-9)
    assert frame.scale == 0.001


@pytest.mark.parametrize(
    "points,words",
    [
        (np.full((100, 3), np.nan), ["NaN"]),
        (np.where(np.arange(100)[:, None] == 5, np.inf, _cloud(100)), ["NaN or Inf", "1 of"]),
        (_cloud(63), ["63 rows", "64"]),
        (np.zeros((100, 3)), ["one spot"]),
        (np.outer(np.linspace(0, 0.1, 100), [1, 2, 3]), ["one line"]),
        (_cloud().reshape(-1, 6)[:, :4], ["(N, 3)"]),
        (np.array([["a", "b", "c"]] * 70), ["numeric"]),
    ],
    ids=["nan", "inf", "too_few", "one_spot", "one_line", "wrong_shape", "strings"],
)
def test_bad_clouds(points, words):
    with pytest.raises(InputError) as exc:
        validate_cloud(points)
    _check(exc, "points", *words)


def test_units_errors():
    with pytest.raises(InputError) as exc:
        validate_cloud(_cloud(), "inch")
    _check(exc, "units", "m, cm, mm")
    with pytest.raises(InputError) as exc:
        validate_cloud(_cloud() * 100, "m")  # a 15 m object: probably centimetres
    _check(exc, "units", "units")


def test_contact_map_errors():
    fw = (1.0, 1.0, 1.0, 1.0, 1.0)
    lab = np.repeat(np.arange(6), 20)
    assert validate_contact_map(lab, 120, fw).dtype == np.int64
    with pytest.raises(InputError) as exc:
        validate_contact_map(lab[:-1], 120, fw)
    _check(exc, "contact_map", "119 labels", "120 points")
    with pytest.raises(InputError) as exc:
        validate_contact_map(np.where(lab == 4, 0, lab), 120, fw)
    _check(exc, "contact_map", "ring")
    # ...unless that finger's weight is zero.
    validate_contact_map(np.where(lab == 4, 0, lab), 120, (1, 1, 1, 0, 1))
    with pytest.raises(InputError) as exc:
        validate_contact_map(lab + 1, 120, fw)
    _check(exc, "contact_map", "0..5")
    with pytest.raises(InputError) as exc:
        validate_contact_map(lab + 0.5, 120, fw)
    _check(exc, "contact_map", "integers")
    with pytest.raises(InputError) as exc:
        validate_contact_map(lab.reshape(20, 6), 120, fw)
    _check(exc, "contact_map", "one label per point")


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(finger_weights=(1, 1, 1, 1)), "finger_weights"),
        (dict(finger_weights=(0, 0, 0, 0, 0)), "finger_weights"),
        (dict(finger_weights=(1, -1, 1, 1, 1)), "finger_weights"),
        (dict(finger_weights=(1, float("nan"), 1, 1, 1)), "finger_weights"),
        (dict(iterations=0), "iterations"),
        (dict(directions=0), "directions"),
        (dict(drop_p=1.0), "drop_p"),
    ],
)
def test_config_errors(kw, field):
    with pytest.raises(InputError) as exc:
        DCoGConfig(**kw)
    assert exc.value.field == field
