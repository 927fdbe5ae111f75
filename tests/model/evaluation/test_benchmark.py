"""The benchmark end to end on a tiny budget: records, summary table, report and pictures."""

import json

from model.dcog.config import DCoGConfig
from model.evaluation.benchmark import (
    VARIANTS,
    BenchmarkConfig,
    benchmark_objects,
    run_benchmark,
    variant_config,
    write_outputs,
)
from model.objects import object_ids


def test_variants_switch_terms_off():
    base = DCoGConfig()
    assert variant_config(base, "w/o E_dc").weights.dc == 0.0
    assert variant_config(base, "w/o joint limits").weights.limit == 0.0
    assert variant_config(base, "complete").weights == base.weights
    assert set(VARIANTS) >= {"complete", "w/o E_dct", "w/o E_dcf", "w/o E_dc", "w/o E_net"}


def test_benchmark_objects_are_varied_and_held_out():
    test = object_ids("test")
    sel = benchmark_objects(test, 25)
    assert len(sel) == len(set(sel)) == 25 and set(sel) <= set(test)
    assert any(i.startswith("prim/") for i in sel) and any(i.startswith("pb/random_") for i in sel)
    assert not set(sel) & set(object_ids("train"))
    assert benchmark_objects(test, 25) == sel


def test_benchmark_runs_and_reports(tmp_path):
    cfg = BenchmarkConfig(
        limit=1, variants=("complete", "w/o E_dc"), dcog=DCoGConfig(iterations=10, directions=2), points=1000,
        threads=1, pictures=1,
    )  # fmt: skip
    ids = ["prim/box_090x054x036mm"]
    records = run_benchmark(ids, cfg)
    assert [r.variant for r in records] == ["complete", "w/o E_dc"]
    for r in records:
        m = r.metrics
        assert m["volume_cm3"] >= 0 and m["displacement_cm"] >= 0 and isinstance(m["success"], bool)
        assert r.optimize_s > 0 and r.hand_vertices.shape[1] == 3
    table = write_outputs(records, cfg, tmp_path, len(ids), 1.0)
    assert set(table) == {"complete", "w/o E_dc"}
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["records"]) == 2 and "hand_vertices" not in data["records"][0]
    report = (tmp_path / "report.md").read_text()
    assert "| complete |" in report and "| w/o E_dc |" in report
    assert (tmp_path / "summary.png").stat().st_size > 10_000
    assert len(list(tmp_path.glob("grasp_*.png"))) == 1
