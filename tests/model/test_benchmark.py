"""The benchmark end to end on a tiny budget: cases (catalogue and held-out), every map source,
records, the summary table, the report and pictures."""

import json

import numpy as np
import pytest

from model.benchmark import (
    VARIANTS,
    BenchmarkCase,
    BenchmarkConfig,
    benchmark_objects,
    cases_from_heldout,
    run_benchmark,
    summarize_records,
    variant_config,
    write_outputs,
)
from model.cvae.network import ContactCVAE, CVAEConfig
from model.cvae.train import save_weights
from model.data.engine import EngineConfig, make_data
from model.dcog.config import DCoGConfig
from model.errors import InputError
from model.objects import object_ids

TINY = DCoGConfig(iterations=10, directions=2)


def test_variants_switch_terms_off_and_name_their_map():
    base = DCoGConfig()
    assert variant_config(base, "w/o E_dc").weights.dc == 0.0
    assert variant_config(base, "w/o joint limits").weights.limit == 0.0
    assert variant_config(base, "complete").weights == base.weights
    assert VARIANTS["complete"].source == "cvae" and VARIANTS["only opt."].source == "heldout"
    assert set(VARIANTS) >= {"complete", "only opt.", "w/o E_dct", "w/o E_dcf", "w/o E_dc", "w/o E_net"}
    with pytest.raises(InputError, match="unknown variants"):
        BenchmarkConfig(variants=("nope",))
    with pytest.raises(InputError, match="cvae_weights"):
        BenchmarkConfig(variants=("complete",), cvae_weights=None)


def test_benchmark_objects_are_varied_and_held_out():
    test = object_ids("test")
    sel = benchmark_objects(test, 25)
    assert len(sel) == len(set(sel)) == 25 and set(sel) <= set(test)
    assert any(i.startswith("prim/") for i in sel) and any(i.startswith("pb/random_") for i in sel)
    assert not set(sel) & set(object_ids("train"))
    assert benchmark_objects(test, 25) == sel


def test_benchmark_on_heldout_cases_with_every_map_source(tmp_path):
    # Held-out grasps: the data engine on one test object, as `graingrasp data make --split test` runs it.
    heldout = tmp_path / "heldout"
    oid = "prim/box_090x054x036mm"
    assert oid in object_ids("test")
    make_data([oid], EngineConfig(attempts_per_object=2, points=1000, dcog=DCoGConfig(iterations=60, directions=3),
                                  threads=1), heldout)  # fmt: skip
    cases = cases_from_heldout(heldout)
    assert cases and all(c.object_id == oid and c.heldout_labels.shape == (1000,) for c in cases)
    weights = tmp_path / "cvae.pt"
    save_weights(weights, ContactCVAE(CVAEConfig(point_dims=(8, 16), global_dims=(16,), emb_dim=4,
                                                 encoder_dims=(16,), latent=4, decoder_dims=(16,))))  # fmt: skip
    cfg = BenchmarkConfig(
        variants=("only opt.", "geometric maps", "complete"), dcog=TINY, points=1000, threads=1, pictures=1,
        cvae_weights=str(weights), classifier_weights=None,
    )  # fmt: skip
    records = run_benchmark(cases[:1], cfg)
    by = {r.variant: r for r in records}
    assert by["only opt."].map_source == "heldout" and by["geometric maps"].map_source == "geometric"
    # The held-out map decides the fingers: one it leaves out gets weight 0.
    counts = np.bincount(cases[0].heldout_labels, minlength=6)[1:]
    assert [w > 0 for w in by["only opt."].finger_weights] == [c > 0 for c in counts]
    for r in records:
        m = r.metrics
        assert m["volume_cm3"] >= 0 and m["displacement_cm"] >= 0 and isinstance(m["success"], bool)
        assert r.case == f"{oid}@{cases[0].seed}" and not r.used_net
    table = write_outputs(records, cfg, tmp_path / "out", 1, 1.0, notes=["a note"])
    for row in table.values():
        assert row["grasps"] + row["no_map"] == row["cases"] == 1
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| only opt. | annotated from a held-out grasp |" in report and "a note" in report
    assert "E_net is off in every row" in report
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert "hand_vertices" not in data["records"][0] and data["cases"] == 1
    assert (tmp_path / "out" / "summary.png").stat().st_size > 10_000
    assert len(list((tmp_path / "out").glob("grasp_*.png"))) == 1


def test_catalogue_cases_and_missing_heldout_maps(tmp_path):
    cfg = BenchmarkConfig(variants=("geometric maps",), dcog=TINY, points=800, threads=1, cvae_weights=None,
                          classifier_weights=None)  # fmt: skip
    records = run_benchmark(["prim/box_090x054x036mm"], cfg)
    assert len(records) == 1 and records[0].seed is None and records[0].case == "prim/box_090x054x036mm"
    with pytest.raises(InputError, match="needs held-out maps"):
        run_benchmark([BenchmarkCase("prim/box_090x054x036mm")], BenchmarkConfig(
            variants=("only opt.",), cvae_weights=None, classifier_weights=None))  # fmt: skip
    # A case whose map was unusable is a failure in the success rate, not a dropped case.
    t = summarize_records(records, n_cases=2)["geometric maps"]
    assert t["cases"] == 2 and t["no_map"] == 1 and t["success_rate"] <= 0.5
