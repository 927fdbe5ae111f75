"""displacement_spread: micrometre jitter of the hand, seeded."""

import numpy as np
import pytest

from model.errors import InputError
from model.evaluation import displacement_spread
from model.evaluation.spread import jitter_offsets

from .conftest import FREE_FALL_CM, palm_box


def test_jitter_offsets_have_the_requested_length():
    o = jitter_offsets(7, 1e-6, seed=3)
    np.testing.assert_allclose(np.linalg.norm(o, axis=1), 1e-6)
    np.testing.assert_array_equal(o, jitter_offsets(7, 1e-6, seed=3))
    assert not np.array_equal(o, jitter_offsets(7, 1e-6, seed=4))


def test_free_object_has_no_spread(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    s = displacement_spread(hv, hf, box.vertices, box.faces, config=config, n=3)
    assert len(s.displacements_cm) == 3
    np.testing.assert_allclose(s.displacements_cm, FREE_FALL_CM, atol=1e-5)


def test_spread_in_contact_is_seeded(hand, config):
    hv, hf = hand
    box = palm_box(hv, 0.0)  # touching the palm: the object slides along it
    a = displacement_spread(hv, hf, box.vertices, box.faces, config=config, n=4, seed=1)
    b = displacement_spread(hv, hf, box.vertices, box.faces, config=config, n=4, seed=1)
    assert a == b
    assert a.min_cm <= a.median_cm <= a.max_cm and a.median_cm == np.median(a.displacements_cm)
    assert all(0 < d < FREE_FALL_CM for d in a.displacements_cm)
    assert (a.jitter_m, a.seed) == (1e-6, 1)


@pytest.mark.parametrize(("kw", "field"), [({"n": 0}, "n"), ({"jitter_m": float("nan")}, "jitter_m")])
def test_bad_arguments(hand, config, kw, field):
    hv, hf = hand
    box = palm_box(hv, 0.03)
    with pytest.raises(InputError) as exc:
        displacement_spread(hv, hf, box.vertices, box.faces, config=config, **kw)
    assert exc.value.field == field
