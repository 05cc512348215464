"""Every tolerance, status string and policy name of the core, in one place that every path imports.

The compiled kernels read these at compile time (numba freezes module-level numbers), the wrappers use them in
their checks and messages, and the nodes and the CLI report them: change one here and every path follows.
"""
import math

#: |alpha| and |beta| must stay this far below pi/2 (tan alpha and 1/cos beta appear in Eqs. 4c, 10d, 11e).
ANGLE_MARGIN = 1e-6
#: The largest |alpha| or |beta| of the pose domain (rad).
HALF_PI_DOMAIN = math.pi / 2 - ANGLE_MARGIN
#: Legs shorter than this (m) are degenerate: delta_i = (a_i - A_i)/r_i is undefined.
MIN_LEG = 1e-9
#: A square system whose Hadamard ratio |det M| / prod(row norms) is below this is treated as singular.
#: (The ratio is 1 for orthogonal rows and 0 for singular M; it is invariant to scaling the rows, e.g. units.)
SINGULAR_RATIO = 1e-12

# Forward displacement (core.kernels.forward).
#: At most this many assembly modes (the eliminant is a trigonometric polynomial of degree 3 in beta).
MAX_SOLUTIONS = 6
DEGREE = 3
#: Samples of the eliminant per turn of beta: 2 * DEGREE + 2 >= 2 * DEGREE + 1 gives its coefficients exactly.
FK_SAMPLES = 8
#: A root z of z^3 g(z) counts as a candidate when ||z| - 1| is below this; Newton and the round trip then decide.
CIRCLE_TOL = 1e-3
#: Round-trip tolerance on leg lengths (m, relative to max(1, r_i)) for an FK solution to be accepted.
ROUND_TRIP_TOL = 1e-9
#: |g| below this fraction of its scale at every sample means g == 0: a continuum of solutions (self-motion).
CONTINUUM_TOL = 1e-11
#: Newton on the two leg equations: residual accepted (relative to the largest coefficient) and its stop.
NEWTON_ACCEPT = 1e-9
NEWTON_STOP = 1e-14
NEWTON_ITERATIONS = 8
#: Two polished solutions closer than this (max |dq|) are the same mode.
SAME_MODE = 1e-7

#: Forward-displacement status strings, indexed by the kernels' status codes.
STATUS_OK, STATUS_NONE, STATUS_CONTINUUM = "ok", "no_solution", "continuum"
STATUSES = (STATUS_OK, STATUS_NONE, STATUS_CONTINUUM)
FK_OK, FK_NONE, FK_CONTINUUM = 0, 1, 2

#: Policies for a target that is off the 5-DoF constraint (pose Xo residual, twist or acceleration row 6).
POLICY_REJECT, POLICY_PROJECT = "reject", "project"
POLICIES = (POLICY_REJECT, POLICY_PROJECT)
