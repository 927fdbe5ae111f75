"""The contact sheet of a written run: hands posed again from MANO, naturalness filled in, tiles drawn."""

import json

import numpy as np
import pytest

from model.benchmark_sheet import sheet_from_results, verdict_words
from model.errors import InputError
from model.evaluation.sheet import sheet_sample


def test_the_sample_is_seeded_and_ignores_outcomes():
    assert sheet_sample(24, 10) == list(range(10))
    a = sheet_sample(24, 100, seed=3)
    assert a == sheet_sample(24, 100, seed=3) and len(a) == 24 and a == sorted(a) and a != sheet_sample(24, 100, 4)


def test_verdict_words():
    words, good = verdict_words(
        {"natural": False, "reasons": ["flat hand: the palm carries the object"]},
        {"success": True, "strict_success": False, "hold_directions": 2},
    )
    assert words == "not natural: flat hand: the palm carries the object | success, holds 2/6" and not good
    assert verdict_words({"natural": True, "reasons": []}, {"success": True, "strict_success": True}) == (
        "natural | success, holds 6/6",
        True,
    )


def test_a_sheet_from_results_poses_the_hands_and_measures_them(tmp_path):
    flat = {"global_orient": [0.0] * 3, "hand_pose": [0.0] * 45, "betas": [0.0] * 10, "transl": [0.0, 0.0, 0.3]}
    rec = {
        "object_id": "prim/box_040x040x040mm", "case": "prim/box_040x040x040mm@1", "seed": 1, "variant": "complete",
        "metrics": {"success": False, "strict_success": False, "hold_directions": 0}, "mano": flat,
    }  # fmt: skip
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"config": {"hand_model": "builtin"}, "records": [rec, dict(rec, case="b@2", seed=2)]}))
    out, nats = sheet_from_results(path, "complete", tmp_path / "sheet.png")
    assert out.is_file() and out.stat().st_size > 10_000
    # A flat hand 30 cm from a 4 cm box touches nothing: not natural, and every finger sticks out.
    assert len(nats) == 2 and not any(n["natural"] for n in nats)
    assert all(f["state"] == "out" for f in nats[0]["fingers"].values())
    assert np.isclose(nats[0]["self_penetration_mm"], 0.0)
    with pytest.raises(InputError) as e:
        sheet_from_results(path, "geometric maps", tmp_path / "x.png")
    assert e.value.field == "variant"
