"""Every flat buffer the kernels read or write, each declared once (kernels.buffer.Buffer: its fields in order, each
with a name, a shape and what it holds), each with a prefix of its own.

Each field's line binds its offset to a module-level integer, PREFIX_FIELD (numba freezes module-level integers
at compile time, so the kernels index with constants), and `end()` gives PREFIX_SIZE; the offsets follow from the
order, so fields cannot overlap and the sizes add up (test/test_layout.py checks that, and pins every number).
The typed results in core/ (InverseSolution, ForwardMode, TrackedMotion, core.simulation.StepOutput, ...) are their
only readers above the kernels, so no module outside core/ needs an offset.

The buffer convention (one for every kernel): the caller allocates what a kernel fills, as Pinocchio's Data. A
kernel's inputs and outputs are arrays its caller passes (the typed face in core/ makes them: np.empty(X_SIZE) or
a template's copy, and wraps the output in its typed result); a kernel returns only numbers (a status code, a
flag set, a distance, a ratio), never an array. The one exception is equations.pose_scratch, the allocator of a
kernel's own scratch inside compiled code.

    G_    packed geometry (Geometry.packed)          D_     packed mass model (MassModel.packed)
    CI_   inverse chain input                          CX_    inverse chain output; CHAIN_ its status codes
    FM_   forward motion of one mode (output)          MOTION_ its status codes
    FIN_  forward chain input (one measurement)        FX_    forward chain output; FC_ its validity codes
    DS_   actuator-space dynamics terms (output)       FD_    forward dynamics at one pose (output)
    SP_   simulator parameters                         SC_    simulator command row
    SO_   simulator output; SIM_ its status codes      JP_    jog parameters; JOG_ bits of what bound a step
    CAL_  calibrated machine (packed)                  CF_    calibrated forward mode row; MEASURED_ codes
    EQ_   calibrated target as its equivalent nominal pose; TARGET_ its codes
    CT_   calibrated tool IK of one tip and axis; CTOOL_ its codes
The workspace-membership kernel's own options and status codes (MB_*) stay beside it in kernels/membership.py:
core.membership is their only reader.
"""
from ..constants import MAX_SOLUTIONS
from .buffer import Buffer

# -- Packed geometry (Geometry.packed).
G = Buffer("G", "packed geometry (Geometry.packed)")
G_BASE_RADIUS = G.field("BASE_RADIUS", 1, "distance O-A_i (m)")
G_PLATFORM_RADIUS = G.field("PLATFORM_RADIUS", 1, "distance o-a_i (m)")
G_BASE_SIDE = G.field("BASE_SIDE", 1, "base triangle side (m)")
G_PLATFORM_SIDE = G.field("PLATFORM_SIDE", 1, "platform triangle side (m)")
G_A = G.field("A", (3, 3), "base joints A_1..A_3 (rows, base frame, m)")
G_M = G.field("M", (3, 3), "platform joints a_1^m..a_3^m (rows, platform frame, m)")
G_SIZE = G.end()

# -- Packed mass model (kernels.dynamics; MassModel.packed).
D = Buffer("D", "packed mass model (MassModel.packed)")
D_GRAVITY = D.field("GRAVITY", 3, "gravity (m/s^2, base frame)")
D_P_MASS = D.field("P_MASS", 1, "platform mass (kg)")
D_P_COM = D.field("P_COM", 3, "platform centre of mass (platform frame, m)")
D_P_INERTIA = D.field("P_INERTIA", 6, "platform inertia about its CoM: Ixx Iyy Izz Ixy Ixz Iyz (kg m^2)")
D_L_MASS = D.field("L_MASS", 1, "lower leg body (the cylinder, hinged at A_i): mass (kg)")
D_L_COM = D.field("L_COM", 1, "its CoM distance from A_i along the leg (m)")
D_L_IT = D.field("L_IT", 1, "its transverse inertia about the CoM (kg m^2)")
D_L_IA = D.field("L_IA", 1, "its axial inertia (kg m^2)")
D_U_MASS = D.field("U_MASS", 1, "upper leg body (the rod, hinged at a_i): mass (kg)")
D_U_COM = D.field("U_COM", 1, "its CoM distance from a_i towards A_i (m)")
D_U_IT = D.field("U_IT", 1, "its transverse inertia about the CoM (kg m^2)")
D_U_IA = D.field("U_IA", 1, "its axial inertia (kg m^2)")
D_ON = D.field("ON", 1, "1.0 when any mass is non-zero")
D_SIZE = D.end()
#: The UPU leg's index among the three legs (0-based).
UPU_LEG = 1

# -- Actuator-space dynamics terms (kernels.dynamics.actuator_terms).
DS = Buffer("DS", "actuator-space dynamics terms")
DS_M = DS.field("M", (5, 5), "M, the actuator-space mass matrix")
DS_MC = DS.field("MC", 5, "the Fc row of the same map")
DS_H = DS.field("H", 6, "velocity products h (Fc last)")
DS_G = DS.field("G", 6, "gravity terms (Fc last)")
DS_SIZE = DS.end()

# -- Forward dynamics at one pose (kernels.dynamics.forward_dynamics_chain).
FD = Buffer("FD", "forward dynamics at one pose")
FD_ACC = FD.field("ACC", 5, "actuator accelerations")
FD_FC = FD.field("FC", 1, "the UPU constraint force Fc (N)")
FD_RATIO = FD.field("RATIO", 1, "the system's Hadamard ratio (below SINGULAR_RATIO: singular, FD_ACC zero)")
FD_SIZE = FD.end()

# -- Inverse chain input (kernels.chains.inverse_chain).
CI = Buffer("CI", "inverse chain input")
CI_Q = CI.field("Q", 5, "pose parameters q (unless CI_FROM_POSE)")
CI_V = CI.field("V", 6, "twist [v; omega] at o")
CI_A = CI.field("A", 6, "acceleration [a; epsilon]")
CI_W = CI.field("W", 6, "external wrench [F; T] at o")
CI_PROJECT = CI.field("PROJECT", 1, "1.0: constraint policy 'project', else 'reject'")
CI_ACCEL_GIVEN = CI.field("ACCEL_GIVEN", 1, "1.0 when CI_A was given (else the admissible one is made)")
CI_TWIST_TOL = CI.field("TWIST_TOL", 1, "twist residual tolerance")
CI_ACCEL_TOL = CI.field("ACCEL_TOL", 1, "acceleration residual tolerance")
CI_POS = CI.field("POS", 3, "target position (with CI_FROM_POSE)")
CI_QUAT = CI.field("QUAT", 4, "target quaternion xyzw (with CI_FROM_POSE)")
CI_FROM_POSE = CI.field("FROM_POSE", 1, "1.0: the pose is CI_POS, CI_QUAT (Z-X-Y decomposition), not CI_Q")
CI_POSE_TOL = CI.field("POSE_TOL", 1, "Xo residual tolerance (m)")
CI_LIMITS = CI.field("LIMITS", 8, "Limits.packed: leg_min, leg_max, alpha, beta, lambda [min, max]")
CI_CHECK_LIMITS = CI.field("CHECK_LIMITS", 1, "1.0: judge CX_INSIDE against CI_LIMITS")
CI_MASS = CI.field("MASS", D_SIZE, "the mass model (D_*; zero: statics only)")
CI_SIZE = CI.end()

# -- Inverse chain output. CX_STATUS: CHAIN_* below (the input checks first, in the order of the inputs).
CX = Buffer("CX", "inverse chain output")
CX_STATUS = CX.field("STATUS", 1, "CHAIN_* code")
CX_TWIST_RES = CX.field("TWIST_RES", 1, "the twist's constraint residual (row 6 of J V)")
CX_ACCEL_RES = CX.field("ACCEL_RES", 1, "the acceleration's constraint residual")
CX_TWIST_PROJECTED = CX.field("TWIST_PROJECTED", 1, "1.0 when the twist was projected")
CX_ACCEL_PROJECTED = CX.field("ACCEL_PROJECTED", 1, "1.0 when a given acceleration was projected")
CX_DET = CX.field("DET", 1, "det J")
CX_RATIO = CX.field("RATIO", 1, "J's Hadamard ratio (singular below SINGULAR_RATIO)")
CX_COND = CX.field("COND", 1, "unit-free condition number (may be inf)")
CX_R = CX.field("R", (3, 3), "platform rotation R (Eq. 4a)")
CX_O = CX.field("O", 3, "platform origin o (m)")
CX_E = CX.field("E", (3, 3), "e_i = R a_i^m (rows)")
CX_A = CX.field("A", (3, 3), "platform joints a_i (rows, base frame)")
CX_LEGS = CX.field("LEGS", 3, "leg lengths r_i (m)")
CX_DELTA = CX.field("DELTA", (3, 3), "leg unit vectors delta_i (rows)")
CX_LINE = CX.field("LINE", 9, "the UPU constraint line: c, Q, d (Eqs. 11b-11e)")
CX_J = CX.field("J", (6, 6), "the Jacobian of Eq. 12a")
CX_V = CX.field("V", 6, "the twist used (admissible)")
CX_ACC = CX.field("ACC", 6, "the acceleration used")
CX_RATES = CX.field("RATES", 5, "actuator rates J V")
CX_AIN = CX.field("AIN", 6, "J A + V^T H V: actuator accelerations, the constraint row last")
CX_EFF = CX.field("EFF", 6, "efforts [Fa1 Fa2 Fa3 T_alpha T_lambda Fc], total")
CX_ACT = CX.field("ACT", 5, "actuator positions (r1, r2, r3, alpha, lambda)")
CX_CWRENCH = CX.field("CWRENCH", 6, "the UPU constraint wrench: force Fc c (N), its moment d x Fc c about o")
CX_Q = CX.field("Q", 5, "pose parameters q")
CX_POSE_RES = CX.field("POSE_RES", 1, "the Xo residual of a pose target (m)")
CX_POSE_PROJECTED = CX.field("POSE_PROJECTED", 1, "1.0 when the pose target was projected")
CX_INSIDE = CX.field("INSIDE", 1, "1.0 when inside CI_LIMITS (with CI_CHECK_LIMITS)")
CX_STATIC = CX.field("STATIC", 6, "CX_EFF's static part (Eq. 12b, the external wrench)")
CX_GRAVITY = CX.field("GRAVITY", 6, "CX_EFF's gravity part (kernels.dynamics)")
CX_INERTIAL = CX.field("INERTIAL", 6, "CX_EFF's inertial part (kernels.dynamics)")
CX_SIZE = CX.end()
CHAIN_OK, CHAIN_LEG, CHAIN_TWIST, CHAIN_ACCEL = 0, 1, 2, 3
CHAIN_NONFINITE_Q, CHAIN_DOMAIN, CHAIN_NONFINITE_V, CHAIN_NONFINITE_A, CHAIN_NONFINITE_W = 4, 5, 6, 7, 8
CHAIN_NONFINITE_POS, CHAIN_NONFINITE_QUAT, CHAIN_POSE, CHAIN_NONFINITE_RESULT = 9, 10, 11, 12

# -- Forward motion of one known assembly mode q (optional actuator rates and accelerations).
FM = Buffer("FM", "forward motion of one assembly mode")
FM_STATUS = FM.field("STATUS", 1, "MOTION_* code")
FM_COND = FM.field("COND", 1, "condition number (may be inf)")
FM_DET = FM.field("DET", 1, "det J (with rates or accelerations)")
FM_POS = FM.field("POS", 3, "platform origin o (m)")
FM_TWIST = FM.field("TWIST", 6, "twist from the actuator rates")
FM_ACCEL = FM.field("ACCEL", 6, "acceleration from the actuator accelerations")
FM_SIZE = FM.end()
MOTION_OK, MOTION_SINGULAR_VELOCITY, MOTION_SINGULAR_ACCEL = 0, 1, 2

# -- Forward chain (one measurement of a tracking node): input and output. FX_STATUS holds the FK status codes
#    (constants.FK_*); FX_VALID holds the FC_* codes (whether the inputs were valid and the result finite).
FIN = Buffer("FIN", "forward chain input")
FIN_ACT = FIN.field("ACT", 5, "actuator readings (r1, r2, r3, alpha, lambda)")
FIN_RATES = FIN.field("RATES", 5, "actuator rates")
FIN_ACCELS = FIN.field("ACCELS", 5, "actuator accelerations")
FIN_PREV = FIN.field("PREV", 5, "the previous pose q (the branch to track)")
FIN_HAS_RATES = FIN.field("HAS_RATES", 1, "1.0 when FIN_RATES were given")
FIN_HAS_ACCELS = FIN.field("HAS_ACCELS", 1, "1.0 when FIN_ACCELS were given")
FIN_LIMITS = FIN.field("LIMITS", 8, "Limits.packed")
FIN_SIZE = FIN.end()
FX = Buffer("FX", "forward chain output")
FX_VALID = FX.field("VALID", 1, "FC_* code")
FX_STATUS = FX.field("STATUS", 1, "FK status (constants.FK_*)")
FX_COUNT = FX.field("COUNT", 1, "number of assembly modes")
FX_BEST = FX.field("BEST", 1, "index of the upright mode nearest FIN_PREV (-1: none)")
FX_JUMP = FX.field("JUMP", 1, "its pose distance from FIN_PREV")
FX_MODES = FX.field("MODES", (MAX_SOLUTIONS, 5), "every mode's q (rows, sorted by beta)")
FX_UPRIGHT = FX.field("UPRIGHT", MAX_SOLUTIONS, "1.0 where the mode is upright")
FX_MOTION = FX.field("MOTION", FM_SIZE, "the best mode's forward motion (FM_*)")
FX_QUAT = FX.field("QUAT", 4, "the best mode's quaternion xyzw")
FX_INSIDE = FX.field("INSIDE", 1, "1.0 when the best mode is inside FIN_LIMITS")
FX_SIZE = FX.end()
FC_INVALID_ACTUATORS, FC_VALID, FC_INVALID_RATES, FC_NONFINITE_RESULT = 0, 1, 2, 3

# -- Simulator (kernels.simulate): its parameters, a command row (sampled at half steps) and the output of
#    simulate_steps.
SP = Buffer("SP", "simulator parameters")
SP_KP = SP.field("KP", 5, "drive position gains")
SP_KD = SP.field("KD", 5, "drive velocity gains")
SP_MAX = SP.field("MAX", 5, "effort limits")
SP_LO = SP.field("LO", 5, "low stops")
SP_HI = SP.field("HI", 5, "high stops")
SP_H = SP.field("H", 1, "the step h (s)")
SP_MAX_COND = SP.field("MAX_COND", 1, "the largest condition number")
SP_SIZE = SP.end()
SC = Buffer("SC", "simulator command row")
SC_POS = SC.field("POS", 5, "position reference")
SC_VEL = SC.field("VEL", 5, "velocity reference")
SC_EFF = SC.field("EFF", 5, "feed-forward effort")
SC_SIZE = SC.end()
SO = Buffer("SO", "simulator output")
SO_STATUS = SO.field("STATUS", 1, "SIM_* code")
SO_STEPS = SO.field("STEPS", 1, "steps done")
SO_EFFORT = SO.field("EFFORT", 5, "applied efforts at the last step (servo, saturated)")
SO_CONTACT = SO.field("CONTACT", 5, "contact per actuator during the call (-1 low stop, 1 high stop, 0 free)")
SO_COND = SO.field("COND", 1, "condition number at the last step's start")
SO_SIZE = SO.end()
SIM_OK, SIM_SINGULAR, SIM_NO_POSE, SIM_NONFINITE, SIM_ILL_CONDITIONED = 0, 1, 2, 3, 4

# -- Jogging (kernels.jog): the parameters of a step (fixed for given limits, period and slowdown: core.jog builds
#    them once), and the bits of the kernel's return value, what bound the step.
JP = Buffer("JP", "jog parameters")
JP_LOWER = JP.field("LOWER", 5, "actuator lower limits (legs, alpha, lambda)")
JP_UPPER = JP.field("UPPER", 5, "actuator upper limits")
JP_BETA = JP.field("BETA", 2, "beta [min, max]")
JP_V_LIM = JP.field("V_LIM", 5, "actuator velocity limits")
JP_A_LIM = JP.field("A_LIM", 5, "actuator acceleration limits")
JP_DT = JP.field("DT", 1, "the servo period (s)")
JP_SLOWDOWN = JP.field("SLOWDOWN", 1, "condition number where slowing starts")
JP_C_MAX = JP.field("C_MAX", 1, "the largest condition number (stop)")
JP_MARGIN = JP.field("MARGIN", 1, "distance kept from a limit")
JP_SLACK = JP.field("SLACK", 1, "braking slack (share of the acceleration limit)")
JP_SIZE = JP.end()
JOG_VELOCITY, JOG_CONDITION, JOG_LIMIT, JOG_ACCELERATION = 1, 2, 4, 8

# -- Calibrated machine (kernels.calibrated; core.calibration builds it).
CAL = Buffer("CAL", "calibrated machine (packed)")
CAL_AXES = CAL.field("AXES", (5, 3), "the UPU chain's joint screws R1, R2, P, R3, R4 at zero: unit axes (base frame)")
CAL_POINTS = CAL.field("POINTS", (5, 3), "a point on each axis (the prismatic's unused)")
CAL_HOME_R = CAL.field("HOME_R", (3, 3), "the measured frame's rotation at zero joint values (row-major)")
CAL_HOME_T = CAL.field("HOME_T", 3, "its origin")
CAL_BASE_BALLS = CAL.field("BASE_BALLS", (2, 3), "the SPS balls A_1, A_3 (base frame)")
CAL_HOME_BALLS = CAL.field("HOME_BALLS", (2, 3), "a_1, a_3 at zero joint values")
CAL_OFFSETS = CAL.field("OFFSETS", 5, "encoder zero offsets r1 r2 r3 alpha lambda (joint value = reading + offset)")
CAL_SIZE = CAL.end()
#: The chain's joint order: which actuator reading drives joints 0, 2 and 4 (joints 1 and 3 are passive).
#: (Indices into the chain's joints, not offsets of the CAL buffer.)
CAL_ALPHA, CAL_THETA2, CAL_R2, CAL_THETA3, CAL_LAMBDA = range(5)
# -- Calibrated forward modes (kernels.calibrated.calibrated_modes), a row each.
CF = Buffer("CF", "calibrated forward mode row")
CF_THETA = CF.field("THETA", 2, "passive angles theta2, theta3")
CF_POS = CF.field("POS", 3, "the measured frame's position")
CF_QUAT = CF.field("QUAT", 4, "its quaternion xyzw")
CF_UPRIGHT = CF.field("UPRIGHT", 1, "the nominal mode's upright flag")
CF_SIZE = CF.end()
#: kernels.calibrated_motion.measured_motion's return value.
MEASURED_OK, MEASURED_NO_MODE, MEASURED_SINGULAR = 0, 1, 2
# -- A target of the calibrated machine as its equivalent nominal pose (kernels.calibrated_ik.equivalent_pose).
#    kernels.calibrated_ik.inverse_pose fills the calibrated IK's part (all but EQ_Q, EQ_NOM_*, EQ_CODE).
#    TARGET_OFF_SET: solved, but the target is off the calibrated 5-D pose set by more than the chain input's
#    CI_POSE_TOL (the constraint policy decides: core.calibration.solver).
EQ = Buffer("EQ", "calibrated target as its equivalent nominal pose")
EQ_ACT = EQ.field("ACT", 5, "readings")
EQ_POS = EQ.field("POS", 3, "the calibrated pose reached: position")
EQ_QUAT = EQ.field("QUAT", 4, "... and quaternion xyzw")
EQ_Q = EQ.field("Q", 5, "the equivalent nominal pose q")
EQ_NOM_POS = EQ.field("NOM_POS", 3, "its position")
EQ_NOM_QUAT = EQ.field("NOM_QUAT", 4, "its quaternion")
EQ_RES_POS = EQ.field("RES_POS", 1, "position residual to the target (m)")
EQ_RES_ROT = EQ.field("RES_ROT", 1, "orientation residual (rad)")
EQ_THETA = EQ.field("THETA", 2, "passive angles")
EQ_ITERATIONS = EQ.field("ITERATIONS", 1, "Gauss-Newton iterations")
EQ_CLOSURE = EQ.field("CLOSURE", 1, "the closure's determinant ratio (0: singular, no actuator Jacobian)")
EQ_CODE = EQ.field("CODE", 1, "TARGET_* code")
EQ_SIZE = EQ.end()
TARGET_OK, TARGET_NO_IK, TARGET_NO_NOMINAL, TARGET_BAD_INPUT, TARGET_SINGULAR, TARGET_OFF_SET = 0, 1, 2, 3, 4, 5
# -- The calibrated tool IK of one tip and axis (kernels.calibrated_tool.tool_inverse_batch, one row per point).
#    CTOOL_* its codes: no nominal start, singular tool constraints, no convergence, beyond the pose domain (or the
#    axis reversed), no equivalent nominal pose.
CT = Buffer("CT", "calibrated tool IK of one tip and axis")
CT_ACT = CT.field("ACT", 5, "the readings r1 r2 r3 alpha lambda of the calibrated machine")
CT_Q = CT.field("Q", 5, "the equivalent nominal pose q (the nominal machine's with the same readings)")
CT_TIP = CT.field("TIP", 3, "the tip reached: the measured frame's t + R tool.offset (base frame, m)")
CT_AXIS = CT.field("AXIS", 3, "the axis reached: R tool.axis")
CT_THETA = CT.field("THETA", 2, "passive angles theta2, theta3")
CT_ITERATIONS = CT.field("ITERATIONS", 1, "Newton steps")
CT_CODE = CT.field("CODE", 1, "CTOOL_* code")
CT_SIZE = CT.end()
CTOOL_OK, CTOOL_NO_START, CTOOL_SINGULAR, CTOOL_NO_CONVERGENCE, CTOOL_DOMAIN, CTOOL_NO_NOMINAL = 0, 1, 2, 3, 4, 5
# -- One pose's stiffness (kernels.stiffness; core.stiffness is its reader). Matrices are 6x6 row-major, twists
#    [v; w] and wrenches [F; T], SI. STIFF_* are its status codes (the first check a pose failed: inverse_chain's
#    input checks, then J's regularity, then the outputs').
ST = Buffer("ST", "one pose's stiffness: the inputs, then K at o and at the tip, C, the load term and the figures")
ST_Q = ST.field("Q", 5, "in: the pose (alpha, beta, lambda, Yo, Zo); stiffness_chain reads the chain's CX_Q")
ST_W = ST.field("W", 6, "in: [F; T] at the tool tip (force at p = o + R d, torque about p), base frame")
ST_PRE = ST.field("PRE", 6, "in: efforts added to the wrench's (the weights' [Fa1 .. Fc]), when HAS_PRE")
ST_HAS_W = ST.field("HAS_W", 1, "in: 1.0 the wrench is applied (load term, deflection), 0.0 no wrench")
ST_HAS_PRE = ST.field("HAS_PRE", 1, "in: 1.0 the preload is applied (load term), 0.0 none")
ST_WANT_FORCE = ST.field("WANT_FORCE", 1, "in: 1.0 compute FORCE_K and FORCE_DIR (else left untouched)")
ST_STATUS = ST.field("STATUS", 1, "out: STIFF_OK or the first STIFF_* code that stopped the pose")
ST_K_O = ST.field("K_O", (6, 6), "out: K at o (N/m, N/rad, N m/m, N m/rad)")
ST_K_TOOL = ST.field("K_TOOL", (6, 6), "out: K at the tip")
ST_C_TOOL = ST.field("C_TOOL", (6, 6), "out: K_TOOL^-1")
ST_LOAD = ST.field("LOAD", (6, 6), "out: the load term G - M at o (zeros without a load)")
ST_EFF = ST.field("EFF", 6, "out: the efforts f (zeros without a load)")
ST_DEFL = ST.field("DEFL", 6, "out: C_TOOL [F; T], the tip's [dp; dtheta] (zeros without the wrench)")
ST_TIP = ST.field("TIP", 3, "out: the tip p = o + R d")
ST_MIN_K = ST.field("MIN_K", 1, "out: the smallest eigenvalue of sym(K_TOOL[0:3, 0:3]) (rotation held), N/m")
ST_DIR = ST.field("DIR", 3, "out: its unit eigenvector, the largest component positive")
ST_FORCE_K = ST.field("FORCE_K", 1, "out: 1 / the largest eigenvalue of sym(C_TOOL[0:3, 0:3]) (free to turn; the "
                      "smallest eigenvalue's when that is <= 0: a load-made instability), N/m")
ST_FORCE_DIR = ST.field("FORCE_DIR", 3, "out: its unit eigenvector, the largest component positive")
ST_SIZE = ST.end()
STIFF_OK, STIFF_BAD_Q, STIFF_BAD_WRENCH, STIFF_LEG, STIFF_SINGULAR, STIFF_NONFINITE = 0, 1, 2, 3, 4, 5


#: Every buffer declared above.
BUFFERS = (G, D, DS, FD, CI, CX, FM, FIN, FX, SP, SC, SO, JP, CAL, CF, EQ, CT, ST)
