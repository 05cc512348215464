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
FK_NEWTON_ACCEPT = 1e-9
FK_NEWTON_STOP = 1e-14
FK_NEWTON_ITERATIONS = 8
#: |det| of the legs 1, 3 system below this times (b^2 + d^2) at a root: the two legs are (nearly) dependent there
#: and the roots of leg 1's own equation are tried as well (core.kernels.forward).
FK_DEPENDENT = 1e-2
#: Two polished solutions closer than this (max |dq|) are the same mode.
SAME_MODE = 1e-7

#: Forward-displacement status strings, indexed by the kernels' status codes.
STATUS_OK, STATUS_NONE, STATUS_CONTINUUM = "ok", "no_solution", "continuum"
STATUSES = (STATUS_OK, STATUS_NONE, STATUS_CONTINUUM)
FK_OK, FK_NONE, FK_CONTINUUM = 0, 1, 2

#: Policies for a target that is off the 5-DoF constraint (pose Xo residual, twist or acceleration row 6).
POLICY_REJECT, POLICY_PROJECT = "reject", "project"
POLICIES = (POLICY_REJECT, POLICY_PROJECT)

# The simulator (core.kernels.simulate).
#: Newton tracking of the pose from the actuators: leg-length residual accepted (m, relative to 1 + r1) and the
#: most iterations per right-hand-side evaluation.
SIM_NEWTON_TOL = 1e-13
SIM_NEWTON_ITERATIONS = 12
#: The calibrated machine (kernels.calibrated): Newton / Gauss-Newton stop when the step's 1-norm (rad, m) is below
#: CAL_NEWTON_STEP, give up after CAL_NEWTON_MAX iterations, and a passive-angle step is capped at CAL_STEP_LIMIT
#: rad (a start far from a mode must not jump to another).
CAL_NEWTON_STEP = 1e-9
CAL_NEWTON_MAX = 40
CAL_STEP_LIMIT = 0.3
#: The calibrated tool IK (core.calibration.tool, kernels.calibrated_tool): Newton on the chain's joints for a tip
#: and an axis, at most CAL_TOOL_ITERATIONS steps, each at most CAL_TOOL_STEP_LIMIT (rad or m, largest component);
#: it stops at CAL_TOOL_STOP (m, rad; rounding: ~1e-15) and accepts a result within CAL_TOOL_TOLERANCE (m, rad).
CAL_TOOL_ITERATIONS = 30
CAL_TOOL_STEP_LIMIT = 0.1
CAL_TOOL_STOP = 1e-13
CAL_TOOL_TOLERANCE = 1e-11
#: Starts per passive angle of the grid FK falls back to when no nominal mode leads to a calibrated one.
CAL_GRID = 7
#: Steps between condition-number checks (10 ms at 1 kHz; each costs about 3.5 us).
SIM_CONDITION_EVERY = 10

# Mass models (core.mass).
#: Relative tolerance of the physical-inertia checks (positive semi-definite, triangle inequality).
INERTIA_TOLERANCE = 1e-12

# Jogging (core.jog, nodes.inverse.servo).
#: Distance (m, rad) kept from a stroke or angle limit by the braking curve.
JOG_LIMIT_MARGIN = 1e-4
#: The share of the acceleration limit that the braking curve plans with (the rest is room for the ramp).
JOG_BRAKING_SLACK = 0.8
#: How close (unit-free, rad and m) the jog's own pose must be to the latest set-point to go on from it; farther,
#: another input (a pose, a plan) moved the set-point and the jog starts again from there, at rest.
JOG_SAME_SET_POINT = 1e-9

# Messages (nodes.common.messages, nodes.inverse.trajectory_chunks).
#: A quaternion whose norm is within this of 1 is normalised; anything further off is rejected.
QUATERNION_NORM_TOLERANCE = 1e-6
#: A measured orientation (MEASUREMENTS.yaml) is normalised when its norm is within this of 1 (tracker data is
#: written with a few digits); anything further off is refused.
MEASURED_QUATERNION_TOLERANCE = 0.1
#: The calibrated machine (kernels.calibrated): two FK solutions closer than this (rad, summed over the passive
#: angles) are one mode; the grid FK falls back to spans +-CAL_GRID_SPAN rad in each passive angle; a 2x2 closure
#: whose determinant is below CAL_SINGULAR of its terms' size is singular.
CAL_SAME_MODE = 1e-9
CAL_GRID_SPAN = 1.2
CAL_SINGULAR = 1e-12

#: The fields of an actuator command, in the order of a complete one (a JointTrajectoryPoint's, actuator/command's).
COMMAND_FIELDS = ("positions", "velocities", "accelerations", "effort")

#: Batch functions given at most this many poses loop the single-pose kernel in the calling thread instead of
#: launching the parallel one: waking numba's worker threads costs more than it saves for a few poses (milliseconds
#: on a 2-core machine whose other core runs a real-time simulator).
SERIAL_MAX = 8
