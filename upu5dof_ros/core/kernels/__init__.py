"""Each per-pose equation once, in plain arithmetic: compiled with numba where available, interpreted otherwise.

    equations.py  pose terms (Eqs. 2-6, 4a, 4c, 11b-11e), J rows (12a), V^T H V (17), quaternions, pose distance
    linalg6.py    6x6 LU solve with the Hadamard singularity test, inverse, unit-free condition number (Jacobi)
    forward.py    the FK eliminant, its roots (Aberth), Newton polish and round trip: every real assembly mode
    chains.py     one call per pose for the nodes: inverse chain, forward motion of one mode, forward chain
    dynamics.py   inverse and forward dynamics of the seven bodies (virtual work), actuator-space terms
    simulate.py   the simulated machine: Newton pose tracking, drives, stops, RK4 (core.simulation wraps it)
    jog.py        one servo period of jogging (core.jog)
    membership.py certified workspace membership (branch and bound), best condition (core.membership wraps it)
    usable.py     the design sweep's usable-cell flags and constraint margins (core.membership)
    rotations.py  SO(3) per rotation: quaternion of a matrix, log map, Rodrigues, the unit rule (core.rotations' twin)
    stiffness.py  K at o and at the tool tip, C, the weakest directions, load term, deflection (core.stiffness)
    batch.py      the same kernels looped over a leading axis with prange
    layout.py     every flat buffer's fields, named once (read by the kernels and by core/ only)
    jit.py        the compile-or-interpret switch (UPU5DOF_JIT=0 turns compilation off)

Only core/ imports this package; core.backend tells the layers above which backend runs it.
"""
from .jit import JIT, backend  # noqa: F401
