"""V-HACD decomposition: the cache (hits, keys, corrupt entries, concurrent writers)."""

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import trimesh

from model.evaluation import vhacd as vhacd_mod
from model.evaluation.config import VhacdParams
from model.evaluation.vhacd import convex_decomposition, count_hulls, decomposition_key


def _cylinder():
    m = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    return np.asarray(m.vertices) - m.vertices.mean(0), np.asarray(m.faces)


def test_second_call_is_a_cache_hit(tmp_path, monkeypatch):
    v, f = _cylinder()
    calls = []
    real = vhacd_mod._run_vhacd
    monkeypatch.setattr(vhacd_mod, "_run_vhacd", lambda *a: calls.append(1) or real(*a))
    t0 = time.perf_counter()
    first = convex_decomposition(v, f, VhacdParams(), tmp_path)
    t1 = time.perf_counter()
    second = convex_decomposition(v, f, VhacdParams(), tmp_path)
    t2 = time.perf_counter()
    assert not first.cache_hit and second.cache_hit and len(calls) == 1
    assert first.path == second.path == tmp_path / f"{first.key}.obj"
    assert first.hulls == second.hulls >= 1
    assert t2 - t1 < (t1 - t0) / 3
    assert [p.name for p in tmp_path.iterdir()] == [first.path.name]  # no temporary files left


def test_key_depends_on_mesh_and_parameters():
    v, f = _cylinder()
    k = decomposition_key(v, f, VhacdParams())
    assert k == decomposition_key(v.copy(), f.copy(), VhacdParams())
    assert k != decomposition_key(v + 1e-9, f, VhacdParams())
    assert k != decomposition_key(v, f[:, ::-1], VhacdParams())
    assert k != decomposition_key(v, f, VhacdParams(resolution=100_000))


def test_empty_cache_entry_is_recomputed(tmp_path):
    v, f = _cylinder()
    key = decomposition_key(v, f, VhacdParams())
    (tmp_path / f"{key}.obj").write_text("")
    d = convex_decomposition(v, f, VhacdParams(), tmp_path)
    assert not d.cache_hit and d.hulls >= 1 and count_hulls(d.path) == d.hulls


def _decompose_in_child(cache_dir):
    v, f = _cylinder()
    d = convex_decomposition(v, f, VhacdParams(), cache_dir)
    return d.key, d.hulls


def test_parallel_processes_share_a_cache(tmp_path):
    with ProcessPoolExecutor(3, mp_context=multiprocessing.get_context("spawn")) as ex:
        results = list(ex.map(_decompose_in_child, [tmp_path] * 3))
    assert len(set(results)) == 1 and results[0][1] >= 1
    assert [p.name for p in tmp_path.iterdir()] == [f"{results[0][0]}.obj"]
