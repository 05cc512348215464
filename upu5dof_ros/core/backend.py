"""What runs the kernels, for the layers above core/: the backend's name, whether its cache is cold, and the
number of threads a parallel (batch) kernel uses from the calling thread. No layer above core/ imports core.kernels.
"""
from __future__ import annotations

import os

from .kernels import jit


def backend() -> str:
    """'numba <version>' or 'python (UPU5DOF_JIT=0)' / 'python (numba not installed)'."""
    return jit.backend()


def compiled() -> bool:
    """True when the kernels are compiled (numba), False when they run in the interpreter."""
    return jit.JIT


def kernels_cold() -> bool:
    """True when the compiled kernels are not cached yet (the next start compiles them: tens of seconds)."""
    if not jit.JIT or jit.CACHE_DIR is None:
        return False
    for _, _, files in os.walk(jit.CACHE_DIR):         # numba keeps one sub-folder per source file
        if any(name.endswith(".nbi") for name in files):
            return False
    return True


def set_kernel_threads(n: int) -> None:
    """The threads of the parallel kernels called from this thread (numba's count is per calling thread): n,
    clipped to 1 .. NUMBA_NUM_THREADS; nothing without numba."""
    if jit.JIT:
        jit.numba.set_num_threads(max(1, min(int(n), jit.numba.config.NUMBA_NUM_THREADS)))


__all__ = ["backend", "compiled", "kernels_cold", "set_kernel_threads"]
