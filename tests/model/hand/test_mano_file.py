"""Loading MANO-format files: chumpy/sparse decoding, error reporting and the restricted unpickler."""

import builtins
import importlib
import os
import pickle
import subprocess

import numpy as np
import pytest
import scipy.sparse as sp

from model.errors import HandModelError, UnsafePickleError
from model.hand.asset import asset_from_arrays, load_hand_asset
from model.hand.mano_pickle import load_mano_pickle
from model.hand.topology import MANO_PARENTS

from .conftest import npz_arrays
from .mano_fixtures import _FakeModules, write_plain_pickle

# ---------------------------------------------------------------------------------------------
# Decoding
# ---------------------------------------------------------------------------------------------


def test_chumpy_pickle_values_equal_source_exactly(mano_files, mano_arrays):
    d = load_mano_pickle(mano_files["chumpy"].read_bytes())
    assert set(d) == set(mano_arrays)
    for k, src in mano_arrays.items():
        got = d[k]
        if isinstance(src, str):
            assert got == src
            continue
        if k == "J_regressor":
            src = src.toarray()
        assert isinstance(got, np.ndarray), k
        assert got.shape == np.shape(src), k
        np.testing.assert_array_equal(got, src, err_msg=k)
    assert d["shapedirs"].dtype == np.float64
    assert d["J_regressor"].dtype == np.float64


def test_chumpy_and_plain_give_identical_assets(mano_files, mano_arrays):
    a = load_hand_asset(mano_files["plain"])
    c = load_hand_asset(mano_files["chumpy"])
    n = load_hand_asset(mano_files["npz"])
    assert a.hash == c.hash == n.hash
    for asset in (a, c, n):
        np.testing.assert_array_equal(asset.v_template, mano_arrays["v_template"])
        np.testing.assert_array_equal(asset.shapedirs, mano_arrays["shapedirs"])
        np.testing.assert_array_equal(asset.J_regressor, mano_arrays["J_regressor"].toarray())
        np.testing.assert_array_equal(asset.faces, mano_arrays["f"].astype(np.int64))
        assert asset.faces.dtype == np.int64
        assert asset.parents.tolist() == list(MANO_PARENTS)
        assert asset.parents[0] == -1
        assert asset.num_vertices == 778 and asset.num_joints == 16
        assert asset.tip_vertex_ids.tolist() == [744, 320, 443, 554, 671]
        assert asset.name == "mano"
    assert c.source == str(mano_files["chumpy"])


def test_csc_j_regressor_densified(mano_arrays):
    Jr = mano_arrays["J_regressor"]
    assert sp.issparse(Jr) and Jr.format == "csc"
    d = load_mano_pickle(pickle.dumps(dict(mano_arrays), protocol=2))
    dense = d["J_regressor"]
    assert dense.shape == (16, 778)
    np.testing.assert_array_equal(dense, Jr.toarray())
    np.testing.assert_allclose(dense.sum(1), 1.0, atol=1e-12)


@pytest.mark.parametrize("fmt", ["csc_matrix", "csr_matrix", "csc_array", "csr_array"])
def test_sparse_formats_densified(fmt):
    ctor = getattr(sp, fmt, None)
    if ctor is None:
        pytest.skip(f"scipy lacks {fmt}")
    rng = np.random.default_rng(3)
    A = rng.random((5, 9)) * (rng.random((5, 9)) < 0.4)
    for proto in (2, 4):
        d = load_mano_pickle(pickle.dumps({"m": ctor(A)}, protocol=proto))
        np.testing.assert_array_equal(d["m"], A)


def test_sparse_duplicates_are_summed_like_scipy():
    # Non-canonical CSC: column 1 lists row 2 twice, rows unsorted.
    data = np.array([1.0, 2.0, 3.0, 4.0])
    indices = np.array([0, 2, 1, 2])
    indptr = np.array([0, 1, 4, 4])
    m = sp.csc_matrix((data, indices, indptr), shape=(3, 3))
    assert not m.has_canonical_format
    d = load_mano_pickle(pickle.dumps({"m": m}, protocol=2))
    np.testing.assert_array_equal(d["m"], m.toarray())
    assert d["m"][2, 1] == 6.0


def test_inconsistent_sparse_is_model_error():
    m = sp.csc_matrix(np.eye(3))
    m.indptr = np.array([0, 1, 2])  # one column short
    with pytest.raises(HandModelError, match="inconsistent"):
        load_mano_pickle(pickle.dumps({"m": m}, protocol=2))


def test_numpy_scalars_and_bytes_survive():
    d = load_mano_pickle(pickle.dumps({"s": np.float64(2.5), "i": np.int32(7), "b": b"\x00\xffab"}, protocol=2))
    assert d["s"] == 2.5 and d["i"] == 7 and d["b"] == b"\x00\xffab"


def test_object_arrays_refused():
    with pytest.raises(HandModelError, match="Python objects"):
        load_mano_pickle(pickle.dumps({"o": np.array([1, "a"], dtype=object)}, protocol=2))


def test_non_dict_pickle_refused():
    with pytest.raises(HandModelError, match="dict"):
        load_mano_pickle(pickle.dumps([np.zeros(3)], protocol=2))


def test_npz_with_same_keys_loads(mano_files, mano_arrays):
    a = load_hand_asset(mano_files["npz"])
    np.testing.assert_array_equal(a.posedirs, mano_arrays["posedirs"])
    np.testing.assert_array_equal(a.hands_components, mano_arrays["hands_components"])
    np.testing.assert_array_equal(a.hands_mean, mano_arrays["hands_mean"])


def test_optional_pca_arrays_default_to_identity_and_zero(mano_arrays):
    d = {k: v for k, v in npz_arrays(mano_arrays).items() if k not in ("hands_components", "hands_mean")}
    a = asset_from_arrays(d, "x")
    np.testing.assert_array_equal(a.hands_components, np.eye(45))
    np.testing.assert_array_equal(a.hands_mean, np.zeros(45))


# ---------------------------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------------------------


def test_missing_file_names_the_path(tmp_path):
    p = tmp_path / "nowhere" / "MANO_RIGHT.pkl"
    with pytest.raises(HandModelError) as ei:
        load_hand_asset(p)
    assert str(p) in str(ei.value)
    assert "\n" not in str(ei.value)


@pytest.mark.parametrize("name", ["MANO_RIGHT.json", "MANO_RIGHT.pkl.gz", "MANO_RIGHT"])
def test_wrong_extension(tmp_path, mano_arrays, name):
    p = write_plain_pickle(tmp_path / name, mano_arrays)
    with pytest.raises(HandModelError, match=r"\.pkl or \.npz"):
        load_hand_asset(p)


def test_extension_is_case_insensitive(tmp_path, mano_arrays):
    a = load_hand_asset(write_plain_pickle(tmp_path / "MANO_RIGHT.PKL", mano_arrays))
    assert a.num_vertices == 778


@pytest.mark.parametrize("key", ["v_template", "f", "weights", "kintree_table", "J_regressor", "shapedirs", "posedirs"])
def test_pickle_missing_key_names_it(tmp_path, mano_arrays, key):
    d = {k: v for k, v in mano_arrays.items() if k != key}
    p = write_plain_pickle(tmp_path / "MANO_RIGHT.pkl", d)
    with pytest.raises(HandModelError) as ei:
        load_hand_asset(p)
    msg = str(ei.value)
    assert f"missing {key}" in msg
    assert "MANO_RIGHT.pkl" in msg


def test_npz_missing_key_names_it(tmp_path, mano_arrays):
    d = {k: v for k, v in npz_arrays(mano_arrays).items() if k != "posedirs"}
    p = tmp_path / "hand.npz"
    np.savez(p, **d)
    with pytest.raises(HandModelError, match="missing posedirs"):
        load_hand_asset(p)


@pytest.mark.parametrize("frac", [0.0, 0.001, 0.1, 0.5, 0.9, 0.999])
def test_truncated_pickle_is_model_error(tmp_path, mano_files, frac):
    data = mano_files["chumpy"].read_bytes()
    cut = data[: int(len(data) * frac)]
    with pytest.raises(HandModelError) as ei:
        load_mano_pickle(cut)
    assert not isinstance(ei.value, UnsafePickleError)
    assert ei.value.__cause__ is None or isinstance(ei.value.__cause__, HandModelError)
    p = tmp_path / "MANO_RIGHT.pkl"
    p.write_bytes(cut)
    with pytest.raises(HandModelError, match="pickle"):
        load_hand_asset(p)


def test_garbage_npz_is_model_error(tmp_path):
    p = tmp_path / "hand.npz"
    p.write_bytes(b"PK\x03\x04 definitely not a zip")
    with pytest.raises(HandModelError, match="hand.npz"):
        load_hand_asset(p)


def test_npz_with_object_array_is_model_error(tmp_path, mano_arrays):
    d = npz_arrays(mano_arrays)
    d["evil"] = np.array([{"a": 1}], dtype=object)
    p = tmp_path / "hand.npz"
    np.savez(p, **d)
    with pytest.raises(HandModelError, match="plain arrays"):
        load_hand_asset(p)


def test_bad_arrays_are_model_errors(mano_arrays):
    base = npz_arrays(mano_arrays)
    bad = {
        "weights": dict(base, weights=base["weights"] * 2),
        "NaN": dict(base, v_template=np.where(np.arange(778)[:, None] == 3, np.nan, base["v_template"])),
        "f": dict(base, f=base["f"].astype(np.int64) + 778),
        "posedirs": dict(base, posedirs=base["posedirs"][..., :100]),
        "kintree_table": dict(base, kintree_table=np.stack([np.r_[-1, np.zeros(15, int)], np.arange(16)])),
    }
    for word, d in bad.items():
        with pytest.raises(HandModelError, match=word):
            asset_from_arrays(d, "x")


# ---------------------------------------------------------------------------------------------
# Hostile pickles
# ---------------------------------------------------------------------------------------------


class _Reduce:
    def __init__(self, fn, args):
        self.fn, self.args = fn, args

    def __reduce__(self):
        return self.fn, self.args


def _payloads(marker):
    m = str(marker)
    return {
        "os.system": _Reduce(os.system, (f"touch {m}",)),
        "subprocess.Popen": _Reduce(subprocess.Popen, (["touch", m],)),
        "builtins.eval": _Reduce(builtins.eval, (f"open({m!r}, 'w').close()",)),
        "builtins.exec": _Reduce(builtins.exec, (f"open({m!r}, 'w').close()",)),
        "importlib.import_module": _Reduce(importlib.import_module, ("this_module_does_not_exist",)),
    }


PAYLOADS = ["os.system", "subprocess.Popen", "builtins.eval", "builtins.exec", "importlib.import_module"]


@pytest.mark.parametrize("proto", [0, 2, 4])
@pytest.mark.parametrize("which", PAYLOADS)
def test_malicious_pickle_refused_and_not_run(tmp_path, which, proto):
    marker = tmp_path / "pwned"
    data = pickle.dumps(_payloads(marker)[which], protocol=proto)
    with pytest.raises(UnsafePickleError):
        load_mano_pickle(data)
    assert not marker.exists()


@pytest.mark.parametrize("which", PAYLOADS)
def test_malicious_pickle_in_a_mano_file_via_load_hand_asset(tmp_path, mano_arrays, which):
    marker = tmp_path / "pwned"
    d = dict(mano_arrays, extra=_payloads(marker)[which])
    p = write_plain_pickle(tmp_path / "MANO_RIGHT.pkl", d)
    with pytest.raises(UnsafePickleError) as ei:
        load_hand_asset(p)
    assert isinstance(ei.value, HandModelError)
    assert "refusing" in str(ei.value)
    assert not marker.exists()


def test_malicious_payload_inside_chumpy_state(tmp_path, mano_arrays):
    # Like the official file's shapedirs, but the Ch's 'x' is a payload.
    marker = tmp_path / "pwned"
    with _FakeModules() as fm:
        ch = fm.Ch()
        ch.__dict__.update({"x": _Reduce(os.system, (f"touch {marker}",))})
        data = pickle.dumps(dict(mano_arrays, shapedirs=ch), protocol=2)
    with pytest.raises(UnsafePickleError):
        load_mano_pickle(data)
    assert not marker.exists()


def test_copyreg_reconstructor_only_rebuilds_standins():
    # copy_reg._reconstructor(list, object, None), hand-written in protocol 0.
    data = b"ccopy_reg\n_reconstructor\n(c__builtin__\nlist\nc__builtin__\nobject\nNtR."
    with pytest.raises(UnsafePickleError):
        load_mano_pickle(data)


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")
def test_numpy_reconstruct_of_non_ndarray_subtype_refused():
    # numpy.core.multiarray._reconstruct(builtins.object, (0,), b'b'): an allowed global as subtype.
    data = b"cnumpy.core.multiarray\n_reconstruct\n(c__builtin__\nobject\n(I0\ntS'b'\ntR."
    with pytest.raises(UnsafePickleError, match="only numpy.ndarray"):
        load_mano_pickle(data)
    data = b"cnumpy._core.multiarray\n_reconstruct\n(cnumpy\ndtype\n(I0\ntS'b'\ntR."
    with pytest.raises(UnsafePickleError, match="only numpy.ndarray"):
        load_mano_pickle(data)
    # A real ndarray subclass (np.matrix) is refused too.
    with pytest.raises(UnsafePickleError):
        load_mano_pickle(pickle.dumps({"m": np.matrix(np.eye(2))}, protocol=2))
    # ...while the same request for numpy.ndarray is fine.
    ok = b"cnumpy.core.multiarray\n_reconstruct\n(cnumpy\nndarray\n(I0\ntS'b'\ntR."
    assert isinstance(load_mano_pickle(b"(dS'a'\n" + ok[:-1] + b"s.")["a"], np.ndarray)


def test_codec_other_than_latin1_refused():
    data = b"c_codecs\nencode\n(Vabc\nVutf-16\ntR."
    with pytest.raises(UnsafePickleError):
        load_mano_pickle(data)


# ---------------------------------------------------------------------------------------------
# Malformed content must surface as HandModelError
# ---------------------------------------------------------------------------------------------


def _csc_with(**state) -> bytes:
    m = sp.csc_matrix(np.eye(3))
    m.indices = m.indices.copy()
    for k, v in state.items():
        if k == "index0":
            m.indices[0] = v
        else:
            setattr(m, k, v)
    return pickle.dumps({"J_regressor": m}, protocol=2)


def _select_with(a, idxs, shape) -> bytes:
    with _FakeModules() as fm:
        s = fm.Select()
        s.__dict__.update({"a": np.asarray(a), "idxs": np.asarray(idxs), "preferred_shape": shape})
        return pickle.dumps({"v_template": s}, protocol=2)


@pytest.mark.parametrize(
    "state",
    [dict(index0=99), dict(index0=-1), dict(_shape=(-3, 3))],
    ids=["row_index_out_of_range", "negative_row_index", "negative_shape"],
)
def test_corrupt_sparse_is_model_error(state):
    with pytest.raises(HandModelError):
        load_mano_pickle(_csc_with(**state))


@pytest.mark.parametrize(
    "a,idxs,shape",
    [(np.arange(4.0), [0, 7], None), (np.arange(4.0), [0, -1], None), (np.arange(4.0), [0, 1, 2], (2, 2))],
    ids=["index_out_of_range", "negative_index", "wrong_preferred_shape"],
)
def test_corrupt_chumpy_select_is_model_error(a, idxs, shape):
    with pytest.raises(HandModelError):
        load_mano_pickle(_select_with(a, idxs, shape))


def test_valid_sparse_and_select_edge_cases_still_load():
    # The well-formed neighbours of those inputs decode fine.
    np.testing.assert_array_equal(load_mano_pickle(_csc_with(index0=0))["J_regressor"], np.eye(3))
    np.testing.assert_array_equal(load_mano_pickle(_select_with(np.arange(4.0), [3, 0], None))["v_template"], [3, 0])
    out = load_mano_pickle(_select_with(np.arange(4.0), [3, 2, 1, 0], (2, 2)))["v_template"]
    np.testing.assert_array_equal(out, [[3, 2], [1, 0]])


@pytest.mark.parametrize(
    "key,value",
    [
        ("f", np.zeros((0, 3), np.int64)),
        ("kintree_table", np.array(3)),
        ("kintree_table", np.array([["a"] * 16] * 2)),
        ("meta_json", np.array("{not json")),
    ],
    ids=["empty_faces", "scalar_kintree", "string_kintree", "bad_meta_json"],
)
def test_malformed_npz_is_model_error(tmp_path, mano_arrays, key, value):
    p = tmp_path / "hand.npz"
    np.savez(p, **dict(npz_arrays(mano_arrays), **{key: value}))
    with pytest.raises(HandModelError, match="hand.npz"):
        load_hand_asset(p)


def test_protocol_5_chumpy_free_pickle_loads(tmp_path, mano_arrays):
    p = tmp_path / "MANO_RIGHT.pkl"
    with open(p, "wb") as f:
        pickle.dump(mano_arrays, f, protocol=5)
    a = load_hand_asset(p)
    np.testing.assert_array_equal(a.v_template, mano_arrays["v_template"])


@pytest.mark.parametrize("proto", [2, 3, 4])
def test_protocols_2_to_4_load(tmp_path, mano_arrays, proto):
    p = tmp_path / "MANO_RIGHT.pkl"
    with open(p, "wb") as f:
        pickle.dump(mano_arrays, f, protocol=proto)
    a = load_hand_asset(p)
    np.testing.assert_array_equal(a.v_template, mano_arrays["v_template"])
    np.testing.assert_array_equal(a.J_regressor, mano_arrays["J_regressor"].toarray())
