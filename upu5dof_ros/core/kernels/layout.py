"""Every flat buffer the kernels read or write, its fields named once, each buffer with a prefix of its own.

The kernels index these buffers by the numbers below (numba freezes module-level integers at compile time); the
typed results in core/ (InverseSolution, ForwardMode, TrackedMotion, core.simulation.StepOutput, ...) are their
only readers above the kernels, so no module outside core/ needs an offset.

    G_    packed geometry (Geometry.packed)          D_     packed mass model (MassModel.packed)
    CI_   inverse chain input                          CX_    inverse chain output; CHAIN_ its status codes
    FM_   forward motion of one mode (output)          MOTION_ its status codes
    FIN_  forward chain input (one measurement)        FX_    forward chain output; FC_ its validity codes
    DS_   actuator-space dynamics terms (output)       SP_    simulator parameters
    SC_   simulator command row                        SO_    simulator output; SIM_ its status codes
    JOG_  bits of what bound a jogging step
The workspace-membership kernel's own options and status codes (MB_*) stay beside it in kernels/membership.py:
core.membership is their only reader.
"""

# -- Packed geometry: G[G_E] = E, G[G_e] = e, G[G_L] = L, G[G_l] = l, G[G_A:G_A + 9] = A_1..A_3 (rows),
#    G[G_M:G_M + 9] = a_1^m..a_3^m (rows).
G_E, G_e, G_L, G_l, G_A, G_M = 0, 1, 2, 3, 4, 13

# -- Packed mass model (kernels.dynamics): gravity (3); platform mass, CoM (3), inertia Ixx Iyy Izz Ixy Ixz Iyz;
#    lower and upper leg bodies: mass, CoM distance, transverse and axial inertia; D_ON = 1.0 when any mass is
#    non-zero.
D_GRAVITY, D_P_MASS, D_P_COM, D_P_INERTIA = 0, 3, 4, 7
D_L_MASS, D_L_COM, D_L_IT, D_L_IA, D_U_MASS, D_U_COM, D_U_IT, D_U_IA = 13, 14, 15, 16, 17, 18, 19, 20
D_ON, D_SIZE = 21, 22
#: The UPU leg's index among the three legs (0-based).
UPU_LEG = 1

# -- Actuator-space dynamics terms (kernels.dynamics.actuator_terms): M (5x5), Mc (the Fc row of the same map, 5),
#    h (6: velocity products, Fc last) and gravity (6).
DS_M, DS_MC, DS_H, DS_G, DS_SIZE = 0, 25, 30, 36, 42

# -- Inverse chain input: q 0:5 (or a position and a quaternion with CI_FROM_POSE), V, A, W, flags, tolerances,
#    the limits (leg_min, leg_max, alpha, beta, lambda [min, max]: Limits.packed) and the mass model (D_*).
CI_Q, CI_V, CI_A, CI_W, CI_PROJECT, CI_ACCEL_GIVEN, CI_TWIST_TOL, CI_ACCEL_TOL = 0, 5, 11, 17, 23, 24, 25, 26
CI_POS, CI_QUAT, CI_FROM_POSE, CI_POSE_TOL, CI_LIMITS, CI_CHECK_LIMITS, CI_MASS = 27, 30, 34, 35, 36, 44, 45
CI_SIZE = CI_MASS + D_SIZE

# -- Inverse chain output. CX_STATUS: CHAIN_* below (the input checks first, in the order of the inputs).
(CX_STATUS, CX_TWIST_RES, CX_ACCEL_RES, CX_TWIST_PROJECTED, CX_ACCEL_PROJECTED, CX_DET, CX_RATIO,
 CX_COND) = range(8)
CX_R, CX_O, CX_E, CX_A, CX_LEGS, CX_DELTA, CX_LINE = 8, 17, 20, 29, 38, 41, 50
CX_J, CX_V, CX_ACC, CX_RATES, CX_AIN, CX_EFF, CX_ACT, CX_CWRENCH = 59, 95, 101, 107, 112, 118, 124, 129
CX_Q, CX_POSE_RES, CX_POSE_PROJECTED, CX_INSIDE = 135, 140, 141, 142
# CX_EFF is the total; its parts: static (Eq. 12b, the external wrench), gravity and inertial (kernels.dynamics).
CX_STATIC, CX_GRAVITY, CX_INERTIAL, CX_SIZE = 143, 149, 155, 161
CHAIN_OK, CHAIN_LEG, CHAIN_TWIST, CHAIN_ACCEL = 0, 1, 2, 3
CHAIN_NONFINITE_Q, CHAIN_DOMAIN, CHAIN_NONFINITE_V, CHAIN_NONFINITE_A, CHAIN_NONFINITE_W = 4, 5, 6, 7, 8
CHAIN_NONFINITE_POS, CHAIN_NONFINITE_QUAT, CHAIN_POSE, CHAIN_NONFINITE_RESULT = 9, 10, 11, 12

# -- Forward motion of one known assembly mode q (optional actuator rates and accelerations).
FM_STATUS, FM_COND, FM_DET, FM_POS, FM_TWIST, FM_ACCEL, FM_SIZE = 0, 1, 2, 3, 6, 12, 18
MOTION_OK, MOTION_SINGULAR_VELOCITY, MOTION_SINGULAR_ACCEL = 0, 1, 2

# -- Forward chain (one measurement of a tracking node): input and output. FX_STATUS holds the FK status codes
#    (constants.FK_*); FX_VALID holds the FC_* codes (whether the inputs were valid and the result finite).
FIN_ACT, FIN_RATES, FIN_ACCELS, FIN_PREV, FIN_HAS_RATES, FIN_HAS_ACCELS, FIN_LIMITS, FIN_SIZE = \
    0, 5, 10, 15, 20, 21, 22, 30
FX_VALID, FX_STATUS, FX_COUNT, FX_BEST, FX_JUMP, FX_MODES, FX_UPRIGHT, FX_MOTION, FX_QUAT, FX_INSIDE, FX_SIZE = \
    0, 1, 2, 3, 4, 5, 35, 41, 59, 63, 64
FC_INVALID_ACTUATORS, FC_VALID, FC_INVALID_RATES, FC_NONFINITE_RESULT = 0, 1, 2, 3

# -- Simulator (kernels.simulate). Parameters: drive gains kp, kd, effort limits, the stops (low, high), the step h
#    and the largest condition number.
SP_KP, SP_KD, SP_MAX, SP_LO, SP_HI, SP_H, SP_MAX_COND, SP_SIZE = 0, 5, 10, 15, 20, 25, 26, 27
# A command row (sampled at half steps): position reference (5), velocity reference (5), feed-forward effort (5).
SC_POS, SC_VEL, SC_EFF, SC_SIZE = 0, 5, 10, 15
# Output of simulate_steps: status, steps done, applied efforts at the last step (servo, saturated), contact per
# actuator during the call (-1 low stop, 1 high stop, 0 free) and the condition number at the last step's start.
SO_STATUS, SO_STEPS, SO_EFFORT, SO_CONTACT, SO_COND, SO_SIZE = 0, 1, 2, 7, 12, 13
SIM_OK, SIM_SINGULAR, SIM_NO_POSE, SIM_NONFINITE, SIM_ILL_CONDITIONED = 0, 1, 2, 3, 4

# -- Jogging (kernels.jog): bits of the kernel's return value, what bound the step.
JOG_VELOCITY, JOG_CONDITION, JOG_LIMIT, JOG_ACCELERATION = 1, 2, 4, 8

# -- Calibrated machine (kernels.calibrated; core.calibration builds it): the UPU chain's five joint screws in the
#    base frame at zero joint values (R1, R2, P, R3, R4: unit axes, then a point on each axis; the prismatic's point
#    is unused), the measured frame at zero joint values (rotation 3x3 row-major, then its origin), the SPS balls
#    (A_1, A_3 in the base frame, then a_1, a_3 at zero joint values) and the encoder zero offsets (r1 r2 r3 alpha
#    lambda: joint value = reading + offset).
CAL_AXES, CAL_POINTS, CAL_HOME_R, CAL_HOME_T, CAL_BASE_BALLS, CAL_HOME_BALLS, CAL_OFFSETS, CAL_SIZE = \
    0, 15, 30, 39, 42, 48, 54, 59
#: The chain's joint order: which actuator reading drives joints 0, 2 and 4 (joints 1 and 3 are passive).
CAL_ALPHA, CAL_THETA2, CAL_R2, CAL_THETA3, CAL_LAMBDA = range(5)
# -- Calibrated forward modes (kernels.calibrated.forward_modes), a row each: passive angles theta2, theta3, the
#    measured frame's position (3) and quaternion xyzw (4), the nominal mode's upright flag.
CF_THETA, CF_POS, CF_QUAT, CF_UPRIGHT, CF_SIZE = 0, 2, 5, 9, 10
# -- A target of the calibrated machine as its equivalent nominal pose (kernels.calibrated_ik.equivalent_pose):
#    readings (5), the pose reached (position 3, quaternion 4), the nominal q (5), its position (3) and quaternion
#    (4), the position and orientation residuals, the passive angles (2), the Gauss-Newton iterations, the
#    closure's determinant ratio at the solution (0: singular, no actuator Jacobian), and the status code (EQUIV_*).
#    kernels.calibrated_ik.inverse_pose fills the calibrated IK's part (all but EQ_Q, EQ_NOM_*, EQ_CODE).
#    EQUIV_OFF_SET: solved, but the target is off the calibrated 5-D pose set by more than the chain input's
#    CI_POSE_TOL (the constraint policy decides: core.calibration.solver).
EQ_ACT, EQ_POS, EQ_QUAT, EQ_Q, EQ_NOM_POS, EQ_NOM_QUAT, EQ_RES_POS, EQ_RES_ROT, EQ_THETA, EQ_ITERATIONS, \
    EQ_CLOSURE, EQ_CODE, EQ_SIZE = 0, 5, 8, 12, 17, 20, 24, 25, 26, 28, 29, 30, 31
EQUIV_OK, EQUIV_NO_IK, EQUIV_NO_NOMINAL, EQUIV_BAD_INPUT, EQUIV_SINGULAR, EQUIV_OFF_SET = 0, 1, 2, 3, 4, 5
