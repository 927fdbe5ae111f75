"""Synthetic MANO-format model files for tests: random but valid arrays under the official key names.

No MANO data is used or derived: every array comes from a seeded random generator.
"""

import pickle
import sys
import types
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from model.hand.topology import MANO_PARENTS

V_MANO = 778


def synthetic_mano_arrays(seed: int = 0, V: int = V_MANO) -> dict:
    rng = np.random.default_rng(seed)
    J = 16
    v = rng.normal(size=(V, 3)) * 0.04 + np.array([0.09, 0.005, 0.006])
    faces = np.stack([rng.permutation(V)[:3] for _ in range(2 * V - 4)]).astype(np.uint32)
    W = rng.random((V, J)) ** 4
    W /= W.sum(1, keepdims=True)
    Jr = rng.random((J, V)) * (rng.random((J, V)) < 0.05)
    Jr[:, 0] += 1e-3
    Jr /= Jr.sum(1, keepdims=True)
    kin = np.stack([np.array([2**32 - 1] + list(MANO_PARENTS[1:]), dtype=np.int64), np.arange(J)])
    q, _ = np.linalg.qr(rng.normal(size=(45, 45)))
    return {
        "v_template": v,
        "f": faces,
        "weights": W,
        "J_regressor": sp.csc_matrix(Jr),
        "kintree_table": kin,
        "shapedirs": rng.normal(size=(V, 3, 10)) * 0.003,
        "posedirs": rng.normal(size=(V, 3, 135)) * 0.002,
        "hands_components": q * 1.5,
        "hands_mean": rng.normal(size=45) * 0.2,
        "bs_style": "lbs",
        "bs_type": "lrotmin",
    }


class _FakeModules:
    """Temporarily define chumpy's class paths so a test can write chumpy-style pickles."""

    def __enter__(self):
        ch = types.ModuleType("chumpy.ch")
        reo = types.ModuleType("chumpy.reordering")

        class Ch:
            pass

        class Select:
            pass

        Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
        Select.__module__, Select.__qualname__ = "chumpy.reordering", "Select"
        ch.Ch, reo.Select = Ch, Select
        self.saved = {k: sys.modules.get(k) for k in ("chumpy", "chumpy.ch", "chumpy.reordering")}
        sys.modules.update({"chumpy": types.ModuleType("chumpy"), "chumpy.ch": ch, "chumpy.reordering": reo})
        self.Ch, self.Select = Ch, Select
        return self

    def __exit__(self, *exc):
        for k, m in self.saved.items():
            if m is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = m


def write_plain_pickle(path: Path, arrays: dict) -> Path:
    """A chumpy-free pickle with a CSC J_regressor (what smplx and other tools read)."""
    with open(path, "wb") as f:
        pickle.dump(arrays, f, protocol=2)
    return path


def write_chumpy_pickle(path: Path, arrays: dict) -> Path:
    """Like the official file: shapedirs as a chumpy Ch, and v_template behind a chumpy Select."""
    with _FakeModules() as fm:
        sd = fm.Ch()
        sd.__dict__.update({"x": arrays["shapedirs"], "_dirty_vars": set(), "_itr": None, "_depends_on_deps": {}})
        base = fm.Ch()
        flat = arrays["v_template"].ravel()
        perm = np.random.default_rng(1).permutation(flat.size)
        base.__dict__.update({"x": flat[np.argsort(perm)].copy(), "_dirty_vars": set()})
        sel = fm.Select()
        # Select picks a.ravel()[idxs] and reshapes: rebuilds v_template from a permuted buffer.
        shape = arrays["v_template"].shape
        sel.__dict__.update({"a": base, "idxs": perm.argsort().argsort(), "preferred_shape": shape})
        out = dict(arrays, shapedirs=sd, v_template=sel)
        with open(path, "wb") as f:
            pickle.dump(out, f, protocol=2)
    return path
