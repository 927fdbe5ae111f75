"""The benchmark end to end on a tiny budget: cases (catalogue and held-out), every map source,
records, the summary table, the report and pictures."""

import json
from dataclasses import replace

import numpy as np
import pytest

from model.benchmark import (
    VARIANTS,
    BenchmarkCase,
    BenchmarkConfig,
    GraspRecord,
    benchmark_objects,
    case_object,
    cases_from_heldout,
    run_benchmark,
    variant_config,
)
from model.benchmark_cases import (
    CASE_SET,
    CASES_PATH,
    DEFAULT_BLOBS,
    GROUPS,
    LARGE_M,
    THIN_M,
    case_seed,
    group_of_case,
    load_case_list,
    one_per_family,
    stratified_objects,
)
from model.benchmark_report import group_tables, report_markdown, summarize_records, write_outputs
from model.cvae.network import ContactCVAE, CVAEConfig
from model.cvae.weights import save_weights
from model.data.engine import EngineConfig, make_data
from model.dcog.config import DCoGConfig
from model.errors import InputError
from model.objects import object_ids
from model.objects.real_source import real_objects

TINY = DCoGConfig(iterations=10, directions=2)


def _tiny_cvae(folder):
    """An untrained CVAE small enough to sample in milliseconds, saved as a weights file -> its path."""
    path = folder / "cvae.pt"
    cfg = CVAEConfig(point_dims=(8, 16), global_dims=(16,), emb_dim=4, encoder_dims=(16,), latent=4, decoder_dims=(16,))
    save_weights(path, ContactCVAE(cfg))
    return path


def test_variants_switch_terms_off_and_name_their_map():
    base = DCoGConfig()
    assert variant_config(base, "w/o E_dc").weights.dc == 0.0
    assert variant_config(base, "w/o joint limits").weights.limit == 0.0
    assert variant_config(base, "complete").weights == base.weights
    assert VARIANTS["complete"].source == "cvae" and VARIANTS["only opt."].source == "heldout"
    assert set(VARIANTS) >= {"complete", "only opt.", "w/o E_dct", "w/o E_dcf", "w/o E_dc", "with E_net"}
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
    make_data(
        [oid],
        EngineConfig(attempts_per_object=2, points=1000, dcog=DCoGConfig(iterations=60, directions=3), threads=1),
        heldout,
    )
    cases = cases_from_heldout(heldout)
    assert cases and all(c.object_id == oid and c.heldout_labels.shape == (1000,) for c in cases)
    weights = _tiny_cvae(tmp_path)
    cfg = BenchmarkConfig(
        variants=("only opt.", "geometric maps", "complete"),
        dcog=TINY,
        points=1000,
        threads=1,
        pictures=1,
        cvae_weights=str(weights),
        classifier_weights=None,
    )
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
    # Naturalness beside the protocol, the chosen hand's MANO parameters, and the contact sheet.
    rec = data["records"][0]
    assert set(rec["naturalness"]) >= {"natural", "flat_hand", "self_penetration_mm", "reasons"}
    assert len(rec["mano"]["hand_pose"]) == 45
    assert "| natural % |" in report and (tmp_path / "out" / "contact_sheet.png").stat().st_size > 10_000


def test_catalogue_cases_and_only_opt_without_heldout_maps(tmp_path):
    """Without a held-out grasp, 'only opt.' takes the map annotated from the geometric row's grasp on
    the same cloud (run once, whatever its outcome); the hold test and force closure are in every record."""
    from model.contact.annotate import annotate_contacts
    from model.data.engine import ANNOTATION_MAX_DISTANCE_M
    from model.hand.asset import load_hand_asset
    from model.hand.regions import hand_regions

    cfg = BenchmarkConfig(
        variants=("only opt.", "geometric maps"),
        dcog=TINY,
        points=800,
        threads=1,
        cvae_weights=None,
        classifier_weights=None,
    )
    case = BenchmarkCase("prim/box_090x054x036mm", seed=5)
    records = run_benchmark([case], cfg)
    by = {r.variant: r for r in records}
    assert by["only opt."].map_source == "annotated" and by["geometric maps"].map_source == "geometric"
    _, pts = case_object(case, cfg)
    tips = hand_regions(load_hand_asset("builtin")).tips
    labels = annotate_contacts(
        pts, by["geometric maps"].hand_vertices.astype(np.float64), tips, max_distance=ANNOTATION_MAX_DISTANCE_M
    )
    counts = np.bincount(labels, minlength=6)[1:]
    assert [w > 0 for w in by["only opt."].finger_weights] == [c > 0 for c in counts]
    for r in records:
        assert len(r.metrics["hold_displacements_cm"]) == 6 and r.metrics["hold_directions"] in range(7)
        assert r.metrics["strict_success"] == (r.metrics["volume_cm3"] < 5 and r.metrics["hold_directions"] == 6)
        assert r.metrics["epsilon"] >= 0 and r.metrics["force_closure"] == (r.metrics["epsilon"] > 0)
    cat = run_benchmark(["prim/box_090x054x036mm"], replace(cfg, variants=("geometric maps",)))
    assert len(cat) == 1 and cat[0].seed is None and cat[0].case == "prim/box_090x054x036mm"
    # A case whose map was unusable is a failure in every rate, not a dropped case.
    t = summarize_records(cat, n_cases=2)["geometric maps"]
    assert t["cases"] == 2 and t["no_map"] == 1 and t["success_rate"] <= 0.5
    assert t["strict_success_rate"] <= 0.5 and t["force_closure_rate"] <= 0.5
    lo, hi = t["force_closure_ci95"]
    assert 0 <= lo <= t["force_closure_rate"] <= hi <= 1
    table = summarize_records(records, 1)
    report = report_markdown(table, cfg, 1)
    assert "| only opt. | annotated from the geometric row's grasp |" in report and "strict %" in report
    # The rule's row is every other row's paired reference, case by case.
    vs = table["only opt."]["vs_reference"]
    assert vs["reference"] == "geometric maps" and vs["cases"] == 1 and "vs_reference" not in table["geometric maps"]
    m = {v: by[v].metrics for v in by}
    assert vs["success"][0] == int(m["only opt."]["success"]) - int(m["geometric maps"]["success"])
    assert vs["success"][1] <= vs["success"][0] <= vs["success"][2]
    assert "Each row minus 'geometric maps' on the same cases" in report and "| only opt. | 1 |" in report


def test_the_committed_case_list_is_fixed_grouped_and_held_out():
    listed = load_case_list()
    test = set(object_ids("test", "everything"))
    train = set(object_ids("train", "everything"))
    ids = [o for o, _ in listed]
    assert len(set(ids)) == len(ids) and set(ids) <= test and not set(ids) & train
    assert all(seed == case_seed(CASE_SET, o) for o, seed in listed)
    data = json.loads(CASES_PATH.read_text())
    groups = [c["group"] for c in data["cases"]]
    assert groups == sorted(groups, key=GROUPS.index)  # real objects first: the headline
    assert all(c["group"] == group_of_case(c["object_id"]) for c in data["cases"])
    real = [c["object_id"] for c in data["cases"] if c["group"] == "real"]
    assert real == one_per_family(object_ids("test", "real")) and len(real) == 19
    families = [real_objects()[i].family for i in real]
    assert len(set(families)) == len(families)
    assert {i for i in object_ids("test") if not i.startswith("pb/random_")} <= set(
        ids
    )  # every named object and primitive
    blobs = [c["extent_m"] for c in data["cases"] if c["group"] == "blobs"]
    assert len(blobs) == DEFAULT_BLOBS < len(real)  # a minority
    for c in data["cases"]:
        assert c["large_or_thin"] == (c["extent_m"] > LARGE_M or c["smallest_m"] < THIN_M)
    assert sum(c["large_or_thin"] for c in data["cases"] if c["group"] == "real") == 11


def test_stratified_objects_follow_size_ranks():
    ids = ["prim/a", *(f"pb/random_{k:03d}" for k in range(10))]
    size = {f"pb/random_{k:03d}": (10 - k) / 100 for k in range(10)}.__getitem__  # larger number, smaller blob
    got = stratified_objects(ids, size, 3)
    assert got == ["prim/a", "pb/random_009", "pb/random_005", "pb/random_000"]  # ranks 0, 4, 9
    with pytest.raises(InputError, match="blobs"):
        stratified_objects(ids, size, 11)


def test_best_of_n_rows_pool_the_single_sample_runs(tmp_path):
    """'complete best-of-4 by E_pen' grasps four CVAE maps (the first is the 'complete' row's own run)
    and answers with the one DCoG's rule ranks first; every map gives every finger points."""
    from model.dcog.optimizer import rank_candidates

    weights = _tiny_cvae(tmp_path)
    cfg = BenchmarkConfig(
        variants=("complete", "complete best-of-4 by E_pen"),
        dcog=TINY,
        points=600,
        threads=1,
        cvae_weights=str(weights),
        classifier_weights=None,
    )
    records = run_benchmark([BenchmarkCase("prim/box_090x054x036mm", seed=5)], cfg)
    one, best = (next(r for r in records if r.variant == v) for v in cfg.variants)
    assert best.optimize_s > 2 * one.optimize_s  # four runs, one of them the 'complete' row's
    e = [one.energies, best.energies]
    assert (
        rank_candidates(np.array([x["pen"] for x in e]), np.array([x["dis"] for x in e]), 0.0)[0] == 1 or e[0] == e[1]
    )
    assert one.map_fingers == best.map_fingers == [True] * 5
    table = summarize_records(records, 1)
    assert table["complete"]["five_finger_rate"] == 1.0
    assert "| five-finger maps % |" in report_markdown(table, cfg, 1)
    with pytest.raises(InputError, match="unknown variants"):
        BenchmarkConfig(variants=("complete best-of-4, by E_pen",))


def test_a_camera_row_counts_the_fingers_on_the_cloud_dcog_read(tmp_path):
    """A one-camera row grasps the view with its guessed back and is scored on the whole mesh; its
    map's fingers are counted on that completed cloud, where a finger may touch the back alone."""
    weights = _tiny_cvae(tmp_path)
    cfg = BenchmarkConfig(
        variants=("partial view + camera",),
        dcog=TINY,
        points=600,
        threads=1,
        cvae_weights=str(weights),
        classifier_weights=None,
        completion_weights=None,
    )
    (rec,) = run_benchmark([BenchmarkCase("prim/box_090x054x036mm", seed=5)], cfg)
    assert rec.view == "partial camera"
    assert 0.2 < rec.view_facts["visible_fraction"] < 0.8 and rec.view_facts["outliers"] == 0
    assert rec.map_fingers == [True] * 5
    assert summarize_records([rec], 1)["partial view + camera"]["five_finger_rate"] == 1.0


def test_a_cases_view_draws_from_a_stream_of_its_own():
    """The camera must not reuse the numbers that posed the object (posed_object seeds its pose
    with the case's seed): at every benchmark seed the view's seed differs from the case's, and
    seeds differ between benchmark seeds and cases."""
    import numpy as np

    from model.benchmark import BenchmarkConfig, view_seed

    seeds = {(b, c): view_seed(BenchmarkConfig(seed=b), c) for b in (0, 1, 2) for c in (0, 7, 171511853)}
    assert len(set(seeds.values())) == len(seeds)
    for (_, c), s in seeds.items():
        assert s != c and 0 <= s < 2**31
        assert not np.allclose(np.random.default_rng(s).normal(size=3), np.random.default_rng(c).normal(size=3))
    assert view_seed(BenchmarkConfig(seed=1), 7) == seeds[1, 7]  # a pure function of the two seeds


def _record(object_id: str, variant: str, success: bool, natural: bool) -> GraspRecord:
    cleaning = dict.fromkeys(
        (
            "merged_vertices",
            "duplicate_faces",
            "opposite_faces",
            "degenerate_faces",
            "unused_vertices",
            "flipped_faces",
        ),
        0,
    )
    metrics = dict(
        volume_cm3=1.0, depth_cm=0.2, displacement_cm=0.5 if success else 5.0, success=success, inside_voxels=1,
        object_voxels=100, inside_hand_vertices=0, vhacd_hulls=1, vhacd_cache_hit=True, object_cleaning=cleaning,
        epsilon=0.01, force_closure=success, strict_success=success, hold_directions=6 if success else 2,
    )  # fmt: skip
    nat = {
        "natural": natural,
        "flat_hand": not natural,
        "self_penetration_mm": 0.0,
        "config": {"self_penetration_max_mm": 3.0},
    }
    return GraspRecord(
        object_id, f"{object_id}@1", 1, variant, "cvae" if variant == "complete" else "geometric", [1.0] * 5, False,
        metrics, 1.0, 1.0, 0, {}, {}, naturalness=nat,
    )  # fmt: skip


def test_reports_keep_each_group_apart_with_its_own_paired_interval():
    groups = {
        "real/a": {"group": "real", "large_or_thin": True},
        "real/b": {"group": "real", "large_or_thin": False},
        "prim/c": {"group": "shapes", "large_or_thin": False},
        "pb/random_d": {"group": "blobs", "large_or_thin": False},
    }
    recs = [
        _record("real/a", "complete", True, True),
        _record("real/a", "geometric maps", False, False),
        _record("real/b", "complete", True, False),
        _record("real/b", "geometric maps", True, False),
        _record("prim/c", "complete", False, True),
        _record("prim/c", "geometric maps", True, True),
        _record("pb/random_d", "complete", True, True),
        _record("pb/random_d", "geometric maps", True, True),
    ]
    tables = group_tables(recs, groups)
    assert list(tables) == [
        "real household objects (2 cases)",
        "real objects over 15 cm or under 2 cm (1 cases)",
        "named objects and primitives (1 cases)",
        "random blobs (1 cases)",
        "all cases (4 cases)",
    ]
    real = tables["real household objects (2 cases)"]
    assert real["complete"]["success_rate"] == 1.0 and real["geometric maps"]["success_rate"] == 0.5
    assert real["complete"]["naturalness"]["natural_rate"] == 0.5
    assert (
        real["complete"]["vs_reference"]["success"][0] == 0.5 and real["complete"]["vs_reference"]["natural"][0] == 0.5
    )
    assert tables["named objects and primitives (1 cases)"]["complete"]["vs_reference"]["success"][0] == -1.0
    report = report_markdown(tables["all cases (4 cases)"], BenchmarkConfig(variants=()), 4, groups=tables)
    assert (
        report.index("## real household objects") < report.index("## named objects") < report.index("## random blobs")
    )
    assert "| complete | CVAE sample | 2 | 100.0" in report
