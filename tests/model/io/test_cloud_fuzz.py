"""Property-based tests of the input parsers that take bytes from strangers: whatever the bytes,
they return a checked array or raise InputError naming the field; nothing else escapes and no
pickle ever runs."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from model.errors import InputError
from model.io.cloud import MESH_SUFFIXES, load_labels, load_mesh, load_npy

SETTINGS = settings(
    max_examples=300, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None
)


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=True)
    return buf.getvalue()


VALID = _npy(np.random.default_rng(0).normal(size=(100, 3)))
HEADER_END = VALID.index(b"\n") + 1


def _mutations():
    """Valid .npy bytes cut, flipped, or with a rewritten header, plus arbitrary bytes."""
    cut = st.integers(0, len(VALID)).map(lambda n: VALID[:n])
    flip = st.tuples(st.integers(0, len(VALID) - 1), st.integers(1, 255)).map(
        lambda t: VALID[: t[0]] + bytes([VALID[t[0]] ^ t[1]]) + VALID[t[0] + 1 :]
    )
    header = st.sampled_from(
        [
            "{'descr': '|O', 'fortran_order': False, 'shape': (3,), }",
            "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999, 3), }",
            "{'descr': '<f8', 'fortran_order': True, 'shape': (100, 3), }",
            "{'descr': '<U5', 'fortran_order': False, 'shape': (100, 3), }",
            "{'descr': '<f8', 'shape': (100, 3)}",
            "__import__('os').system('echo pwned')",
        ]
    ).map(
        lambda h: b"\x93NUMPY\x01\x00" + len(h.encode()).to_bytes(2, "little") + h.encode() + b"\n" + VALID[HEADER_END:]
    )
    return st.one_of(cut, flip, header, st.binary(max_size=2000))


@SETTINGS
@given(data=_mutations())
def test_npy_parser_returns_a_cloud_or_an_input_error(data):
    try:
        arr = load_npy(data, field="file")
    except InputError as e:
        assert e.field == "file" and str(e)
        return
    assert arr.dtype == np.float64 and arr.ndim == 2 and arr.shape[1] == 3


@SETTINGS
@given(data=_mutations())
def test_label_parser_returns_labels_or_an_input_error(data):
    try:
        lab = load_labels(data)
    except InputError as e:
        assert e.field == "contact_map"
        return
    assert lab.ndim == 1


def test_pickled_payloads_never_run(tmp_path, capfd):
    class Evil:
        def __reduce__(self):
            return (print, ("PICKLE RAN",))

    data = _npy(np.array([Evil()], dtype=object))
    with pytest.raises(InputError, match="not Python objects"):
        load_npy(data)
    with pytest.raises(InputError):
        load_labels(data)
    assert "PICKLE RAN" not in capfd.readouterr().out


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None)
@given(
    suffix=st.sampled_from(MESH_SUFFIXES),
    data=st.one_of(
        st.binary(max_size=3000),
        st.sampled_from(
            [
                b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\nendfacet\nendsolid",
                b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n0\n1\n",
                b"glTF\x02\x00\x00\x00\xff\xff\xff\xff",
                b"v 0 0 0\nv 1 0 0\nf 1 2 3\n",
                b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            ]
        ),
    ),
)
def test_mesh_parser_returns_a_mesh_or_an_input_error(suffix, data):
    try:
        mesh = load_mesh(data, suffix, field="file")
    except InputError as e:
        assert e.field == "file" and suffix in str(e)
        return
    assert len(mesh.faces) > 0 and np.isfinite(mesh.vertices).all() and mesh.area > 0
