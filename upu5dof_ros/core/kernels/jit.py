"""The one switch between compiled and interpreted kernels.

Every kernel in this package is plain Python arithmetic on floats and small float64 arrays. With numba installed
(and UPU5DOF_JIT not set to 0) each is compiled with `@njit(cache=True)`; otherwise the same source runs in the
interpreter, with the same results (the tests run both ways). Batch kernels use `prange`, which is `range`
without numba. Kernels never divide by zero or take the root of a negative number on valid input, so Python's
exceptions and numba's IEEE results cannot diverge: the wrappers validate before calling.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path

#: UPU5DOF_JIT=0 (or false/no/off) runs every kernel in the interpreter, even where numba is installed.
JIT_REQUESTED = os.environ.get("UPU5DOF_JIT", "1").strip().lower() not in ("0", "false", "no", "off")

try:
    if not JIT_REQUESTED:
        raise ImportError("UPU5DOF_JIT=0")
    import numba
    JIT = True
    prange = numba.prange
except ImportError:            # numba missing or turned off: the interpreted path
    numba = None
    JIT = False
    prange = range


#: Every file whose kernels are compiled, and core/constants.py whose numbers they read as compile-time globals:
#: numba's cache checks only the decorated function's own file, so a change in a kernel it calls (in another file)
#: or in a constant would leave a stale compiled caller (a changed FK tolerance kept its old value in the cache).
#: The cache folder is therefore named after a digest of all of them: any change starts a fresh cache.
KERNEL_SOURCES = sorted([*Path(__file__).resolve().parent.glob("*.py"),
                         Path(__file__).resolve().parent.parent / "constants.py"])


def _cache_dir() -> str:
    digest = hashlib.sha256()
    for path in KERNEL_SOURCES:
        digest.update(path.read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR") or str(Path(__file__).resolve().parent / "__pycache__")
    return os.path.join(base, f"upu5dof-{digest.hexdigest()[:16]}")


CACHE_DIR = _cache_dir() if JIT else None


@contextlib.contextmanager
def _our_cache():
    """numba reads its cache folder when a function is decorated: point it at ours for our kernels only."""
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = CACHE_DIR
    try:
        yield
    finally:
        numba.config.CACHE_DIR = saved


def kernel(fn):
    """Compile a per-pose kernel (numba nopython, cached on disk) or return it unchanged."""
    if not JIT:
        return fn
    with _our_cache():
        return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


def batch_kernel(fn):
    """Compile a kernel that loops over poses with `prange` (parallel over the cores) or return it unchanged."""
    if not JIT:
        return fn
    with _our_cache():
        return numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")(fn)


# -- The warm-up registry. Every entry point (a kernel called from Python: core/'s typed faces) names the argument
#    types it is called with, next to its definition (`@warm_with(...)` above `@kernel`); core.warm_up.warm_kernels
#    compiles (or loads from the cache) every one, so that nothing compiles later, mid-run. numba compiles one
#    specialisation per argument type: a read-only array (Geometry.packed, MassModel.packed, ...) is a type of its
#    own, so is an array's dtype and number of dimensions, and a Python float, bool or int. Kernels called only
#    from other kernels need no entry: they are compiled into their callers.
#    The argument types, without numba (values are never needed: nothing runs):
A1, A2, A3 = ("array", "float64", 1, False), ("array", "float64", 2, False), ("array", "float64", 3, False)
RO1, RO2, RO3 = ("array", "float64", 1, True), ("array", "float64", 2, True), ("array", "float64", 3, True)
I1, RI2 = ("array", "int64", 1, False), ("array", "int64", 2, True)
B1, B2 = ("array", "bool", 1, False), ("array", "bool", 2, False)
FLOAT, BOOL, INT = "float64", "boolean", "int64"

#: (entry point, its signatures), in the order the kernel modules registered them.
ENTRIES: list = []


def warm_with(*signatures):
    """Register a compiled entry point's signatures (tuples of the types above) for the warm-up; stacked above
    @kernel or @batch_kernel, it returns the kernel unchanged."""
    for sig in signatures:
        if not isinstance(sig, tuple) or not all(isinstance(t, (str, tuple)) for t in sig):
            raise TypeError(f"warm_with takes tuples of argument types, got {sig!r}")

    def register(fn):
        ENTRIES.append((fn, signatures))
        return fn
    return register


def numba_type(t):
    """The numba type of one argument type above."""
    if isinstance(t, str):
        return getattr(numba.types, t)
    _, dtype, ndim, readonly = t
    return numba.types.Array(getattr(numba.types, "boolean" if dtype == "bool" else dtype), ndim, "C",
                             readonly=readonly)


def warm_entries() -> int:
    """Compile (or load from the cache) every registered signature of the kernels imported so far; the number of
    signatures (0 without numba: nothing to compile)."""
    if not JIT:
        return 0
    n = 0
    for fn, signatures in ENTRIES:
        for sig in signatures:
            fn.compile(tuple(numba_type(t) for t in sig))
            n += 1
    return n


def backend() -> str:
    """'numba <version>' or 'python (UPU5DOF_JIT=0)' / 'python (numba not installed)'."""
    if JIT:
        return f"numba {numba.__version__}"
    return "python (UPU5DOF_JIT=0)" if not JIT_REQUESTED else "python (numba not installed)"
