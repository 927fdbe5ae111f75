"""A restricted unpickler for MANO model files, with no chumpy dependency.

The official ``MANO_RIGHT.pkl`` was written by Python 2 with chumpy: ``shapedirs`` is a
``chumpy.ch.Ch`` object and ``J_regressor`` a scipy CSC matrix. Unpickling it normally needs
chumpy (broken on Python 3.11 / numpy 2) and executes whatever globals the file names. Here every
global goes through an allow-list: numpy's array reconstruction, a few builtins containers, and
stand-ins for chumpy's ``Ch``/``Select`` and scipy's CSC/CSR matrices that only record their
state. Anything else (``os.system``, ``subprocess.Popen``, ``builtins.eval``, ...) raises
:class:`UnsafePickleError` before it can be called, so nothing in a hostile file runs.
"""

import io
import pickle
from typing import Any

import numpy as np

try:
    from numpy._core.multiarray import _reconstruct as _np_reconstruct
except ImportError:  # numpy < 2
    from numpy.core.multiarray import _reconstruct as _np_reconstruct

from ..errors import HandModelError, UnsafePickleError


class _Recorded:
    """Records the pickled state of an object we refuse to import."""

    kind = "object"
    # Class attributes: protocol-2 pickles create instances with __new__ and never call __init__.
    state: Any = None

    def __setstate__(self, state: Any) -> None:
        self.state = state


class _ChumpyCh(_Recorded):
    kind = "chumpy.Ch"


class _ChumpySelect(_Recorded):
    kind = "chumpy.Select"


class _SparseCSC(_Recorded):
    kind = "csc"


class _SparseCSR(_Recorded):
    kind = "csr"


def _reconstructor(cls: Any, base: Any, state: Any) -> Any:
    # copyreg._reconstructor, limited to classes this module itself hands out.
    if isinstance(cls, type) and issubclass(cls, _Recorded) and base is object:
        return cls()
    raise UnsafePickleError(f"pickle asks to rebuild {cls!r} from {base!r}; only arrays are allowed")


_NUMPY_RECONSTRUCT = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
}
_NUMPY_FROMBUFFER = {("numpy.core.numeric", "_frombuffer"), ("numpy._core.numeric", "_frombuffer")}
_NUMPY_SCALAR = {("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar")}

_STANDINS: dict[tuple[str, str], Any] = {
    ("chumpy.ch", "Ch"): _ChumpyCh,
    ("chumpy.reordering", "Select"): _ChumpySelect,
    ("scipy.sparse.csc", "csc_matrix"): _SparseCSC,
    ("scipy.sparse._csc", "csc_matrix"): _SparseCSC,
    ("scipy.sparse._csc", "csc_array"): _SparseCSC,
    ("scipy.sparse.csr", "csr_matrix"): _SparseCSR,
    ("scipy.sparse._csr", "csr_matrix"): _SparseCSR,
    ("scipy.sparse._csr", "csr_array"): _SparseCSR,
    ("copy_reg", "_reconstructor"): _reconstructor,
    ("copyreg", "_reconstructor"): _reconstructor,
}

_BUILTINS = {"object": object, "set": set, "frozenset": frozenset, "dict": dict, "list": list, "tuple": tuple}


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        key = (module, name)
        if key in _STANDINS:
            return _STANDINS[key]
        if key in _NUMPY_RECONSTRUCT:
            return _ndarray_reconstruct
        if key in _NUMPY_FROMBUFFER:
            return _ndarray_frombuffer
        if key in _NUMPY_SCALAR:
            return _numpy_scalar
        if module == "numpy" and name in ("ndarray", "dtype"):
            return getattr(np, name)
        if module == "numpy" and name == "float64":
            return np.float64
        if module == "_codecs" and name == "encode":
            # Python 3 writes bytes in protocol-2 pickles as _codecs.encode(text, "latin1").
            return _latin1_encode
        if module in ("builtins", "__builtin__") and name in _BUILTINS:
            return _BUILTINS[name]
        raise UnsafePickleError(
            f"refusing to load global {module}.{name}: a MANO file holds only arrays "
            "(numpy, scipy sparse, chumpy), so this file is not a MANO model or has been tampered with"
        )


def _ndarray_reconstruct(subtype: Any, shape: Any, dtype: Any) -> Any:
    if subtype is not np.ndarray:
        raise UnsafePickleError(f"pickle asks for an array of type {subtype!r}; only numpy.ndarray is allowed")
    return _np_reconstruct(subtype, shape, dtype)


def _ndarray_frombuffer(buf: Any, dtype: Any, shape: Any, order: str) -> np.ndarray:
    # How numpy writes arrays in protocol-5 pickles.
    if not isinstance(dtype, np.dtype) or dtype.hasobject:
        raise UnsafePickleError("pickle asks for an array of object dtype")
    if order not in ("C", "F"):
        raise HandModelError(f"pickled array has unknown memory order {order!r}")
    return np.frombuffer(buf, dtype=dtype).reshape(shape, order=order).copy()


def _latin1_encode(text: Any, encoding: str = "utf-8") -> bytes:
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise UnsafePickleError("pickle encodes bytes with an unexpected codec")
    return text.encode("latin1")


def _numpy_scalar(dtype: np.dtype, data: Any = None) -> Any:
    if not isinstance(dtype, np.dtype) or dtype.hasobject:
        raise UnsafePickleError("pickle holds a numpy scalar of object dtype")
    if isinstance(data, str):
        data = data.encode("latin1")
    return np.frombuffer(data, dtype=dtype)[0]


def _to_array(obj: Any, depth: int = 0) -> Any:
    """Replace recorded stand-ins by plain numpy arrays, recursively."""
    if depth > 50:
        raise HandModelError("pickle nests chumpy objects more than 50 deep")
    if isinstance(obj, _ChumpyCh):
        state = obj.state if isinstance(obj.state, dict) else {}
        if "x" not in state:
            raise HandModelError("a chumpy Ch object in the file has no 'x' array")
        return np.asarray(_to_array(state["x"], depth + 1), dtype=np.float64)
    if isinstance(obj, _ChumpySelect):
        state = obj.state if isinstance(obj.state, dict) else {}
        try:
            a = np.asarray(_to_array(state["a"], depth + 1))
            idxs = np.asarray(_to_array(state["idxs"], depth + 1), dtype=np.int64)
            shape = state.get("preferred_shape")
        except KeyError as exc:
            raise HandModelError(f"a chumpy Select object in the file lacks {exc}") from None
        if idxs.size and (idxs.min() < 0 or idxs.max() >= a.size):
            raise HandModelError(f"a chumpy Select object indexes outside its {a.size}-element source")
        out = a.ravel()[idxs]
        if shape is None:
            return out
        try:
            return out.reshape(shape)
        except (TypeError, ValueError):
            raise HandModelError(f"a chumpy Select object cannot reshape {out.size} values to {shape}") from None
    if isinstance(obj, (_SparseCSC, _SparseCSR)):
        return _sparse_to_dense(obj)
    if isinstance(obj, _Recorded):
        raise HandModelError(f"cannot convert pickled {obj.kind} to an array")
    if isinstance(obj, dict):
        return {k: _to_array(v, depth + 1) for k, v in obj.items()}
    if isinstance(obj, np.ndarray) and obj.dtype.hasobject:
        raise HandModelError("pickle holds an array of Python objects; MANO arrays are numeric")
    return obj


def _sparse_to_dense(obj: "_SparseCSC | _SparseCSR") -> np.ndarray:
    st = obj.state if isinstance(obj.state, dict) else {}
    shape = st.get("_shape", st.get("shape"))
    try:
        data = np.asarray(st["data"], dtype=np.float64)
        indices = np.asarray(st["indices"], dtype=np.int64)
        indptr = np.asarray(st["indptr"], dtype=np.int64)
        rows, cols = (int(shape[0]), int(shape[1]))
    except (KeyError, TypeError, IndexError, ValueError):
        raise HandModelError("a sparse matrix in the file lacks data/indices/indptr/shape") from None
    if rows < 0 or cols < 0 or rows * cols > 10**8:
        raise HandModelError(f"a sparse matrix in the file has an implausible shape ({rows}, {cols})")
    major, minor = (cols, rows) if obj.kind == "csc" else (rows, cols)
    if (
        indptr.ndim != 1
        or len(indptr) != major + 1
        or indptr[0] != 0
        or indptr[-1] != len(data)
        or len(indices) != len(data)
        or np.any(np.diff(indptr) < 0)
    ):
        raise HandModelError("a sparse matrix in the file has inconsistent indptr/indices/data")
    if len(indices) and (indices.min() < 0 or indices.max() >= minor):
        raise HandModelError(f"a sparse matrix in the file has indices outside 0..{minor - 1}")
    dense = np.zeros((rows, cols), dtype=np.float64)
    for k in range(major):
        sl = slice(indptr[k], indptr[k + 1])
        if obj.kind == "csc":
            np.add.at(dense[:, k], indices[sl], data[sl])
        else:
            np.add.at(dense[k], indices[sl], data[sl])
    return dense


def load_mano_pickle(data: bytes) -> dict[str, Any]:
    """Unpickle a MANO model file safely.

    data: the file's bytes. Returns a dict of numpy arrays (``shapedirs`` dense float64,
    ``J_regressor`` dense (J, V)). Raises :class:`UnsafePickleError` for any disallowed global and
    :class:`HandModelError` for anything that is not a dict of arrays.
    """
    try:
        obj = _RestrictedUnpickler(io.BytesIO(data), encoding="latin1").load()
    except UnsafePickleError:
        raise
    except HandModelError:
        raise
    except Exception as exc:  # truncated or corrupt pickle streams raise many types
        raise HandModelError(f"not a readable pickle ({type(exc).__name__}: {exc})") from None
    if not isinstance(obj, dict):
        raise HandModelError(f"a MANO pickle holds a dict of arrays, this one holds {type(obj).__name__}")
    return _to_array(obj)
