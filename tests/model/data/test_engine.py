"""The data engine on a tiny budget: attempts logged, kept grasps saved and annotated, resume, card."""

import json

import numpy as np

from model.data.engine import LOG_NAME, EngineConfig, attempt_seed, done_keys, make_data
from model.dcog.config import DCoGConfig
from model.objects import object_ids


def test_attempt_seed_stable_and_distinct():
    assert attempt_seed(0, "prim/box", 0) == attempt_seed(0, "prim/box", 0)
    assert len({attempt_seed(0, "prim/box", k) for k in range(50)}) == 50
    assert attempt_seed(1, "prim/box", 0) != attempt_seed(0, "prim/box", 0)


def test_make_data_resumes_and_writes_card(tmp_path):
    train = object_ids("train")
    ids = [i for i in train if i.startswith("prim/box")][:1]
    cfg = EngineConfig(attempts_per_object=2, points=1000, dcog=DCoGConfig(iterations=40, directions=2), threads=1)
    card = make_data(ids, cfg, tmp_path)
    recs = [json.loads(line) for line in (tmp_path / LOG_NAME).read_text().splitlines()]
    assert [r["attempt"] for r in recs] == [0, 1]
    assert card["attempts"] == 2 and card["objects"] == 1 and card["kept"] == sum(r["success"] for r in recs)
    assert abs(sum(card["class_balance"].values()) - 1) < 1e-9 or card["kept"] == 0
    for r in recs:
        if r["success"]:
            z = np.load(tmp_path / r["file"])
            assert z["points"].shape == (1000, 3) and z["labels"].shape == (1000,)
            assert z["labels"].max() <= 5 and (z["labels"] > 0).any()
            assert z["hand_pose"].shape == (45,) and str(z["object_id"]) == ids[0] and bool(z["success"])
        else:
            assert not bool(np.load(tmp_path / r["file"])["success"])
    # A second run finds everything done and runs nothing.
    before = (tmp_path / LOG_NAME).read_text()
    make_data(ids, cfg, tmp_path)
    assert (tmp_path / LOG_NAME).read_text() == before
    assert done_keys(tmp_path) == {f"{ids[0]}#0", f"{ids[0]}#1"}
    # A line cut short by a killed run is ignored, so that attempt runs again.
    (tmp_path / LOG_NAME).write_text(before.splitlines()[0] + "\n" + '{"key": "prim/bo')
    assert done_keys(tmp_path) == {f"{ids[0]}#0"}
