"""Each per-pose equation once, in plain arithmetic: compiled with numba where available, interpreted otherwise.

    equations.py  pose terms (Eqs. 2-6, 4a, 4c, 11b-11e), J rows (12a), V^T H V (17), quaternions, pose distance
    linalg6.py    6x6 LU solve with the Hadamard singularity test, unit-free condition number (one-sided Jacobi)
    forward.py    the FK eliminant, its roots (Aberth), Newton polish and round trip: every real assembly mode
    chains.py     one call per pose for the nodes: inverse chain, forward motion of one mode
    jog.py        one servo period of jogging (core.jog)
    batch.py      the same kernels looped over a leading axis with prange
    jit.py        the compile-or-interpret switch (UPU5DOF_JIT=0 turns compilation off)
"""
from .jit import JIT, backend  # noqa: F401
