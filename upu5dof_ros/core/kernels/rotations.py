"""The compiled twins of core.rotations that the kernels call, per rotation, in plain arithmetic: the same formulas,
conventions (quaternions xyzw, w >= 0 from a matrix) and unit rule; test/test_rotations.py holds each equal to its
numpy face.
"""
from __future__ import annotations

import math

from ..constants import QUATERNION_NORM_TOLERANCE
from .jit import kernel


@kernel
def is_unit(n):
    """THE unit rule (core.rotations.is_unit): |n - 1| <= QUATERNION_NORM_TOLERANCE, False for NaN and Inf."""
    return abs(n - 1.0) <= QUATERNION_NORM_TOLERANCE


@kernel
def unit_quaternion_into(q):
    """A quaternion q (4,) divided by its norm in place when it is unit (is_unit); returns whether it was (q is
    left as it is when not)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not is_unit(n):
        return False
    for a in range(4):
        q[a] /= n
    return True


@kernel
def quaternion_from_matrix(R, out):
    """Unit quaternion xyzw (w >= 0) of the rotation matrix R into out (4,): Shepperd's method, the form with the
    largest of trace, R00, R11, R22 (core.rotations.quaternion_from_matrix)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k, big = 0, tr
    if R[0, 0] > big:
        k, big = 1, R[0, 0]
    if R[1, 1] > big:
        k, big = 2, R[1, 1]
    if R[2, 2] > big:
        k = 3
    if k == 0:
        x, y, z, w = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], 1 + tr
    elif k == 1:
        x, y, z, w = 1 + 2 * R[0, 0] - tr, R[0, 1] + R[1, 0], R[0, 2] + R[2, 0], R[2, 1] - R[1, 2]
    elif k == 2:
        x, y, z, w = R[0, 1] + R[1, 0], 1 + 2 * R[1, 1] - tr, R[1, 2] + R[2, 1], R[0, 2] - R[2, 0]
    else:
        x, y, z, w = R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], 1 + 2 * R[2, 2] - tr, R[1, 0] - R[0, 1]
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    out[0], out[1], out[2], out[3] = x, y, z, w


@kernel
def rotvec_from_matrix(M, out):
    """log: the rotation vector (angle in [0, pi]) of the rotation matrix M into out (3,); at a half turn the axis
    from the symmetric part, M = 2 u u^T - I (core.rotations.rotvec_from_matrix)."""
    v0, v1, v2 = 0.5 * (M[2, 1] - M[1, 2]), 0.5 * (M[0, 2] - M[2, 0]), 0.5 * (M[1, 0] - M[0, 1])
    sn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    cs = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    angle = math.atan2(sn, cs)
    if sn > 1e-9 or cs > 0.0:
        f = angle / sn if sn > 1e-300 else 1.0
        out[0], out[1], out[2] = v0 * f, v1 * f, v2 * f
        return
    # a half turn (sin ~ 0, cos ~ -1): the axis from the symmetric part, M = 2 u u^T - I
    k = 0
    for a in range(1, 3):
        if M[a, a] > M[k, k]:
            k = a
    uk = math.sqrt(max(0.5 * (M[k, k] + 1.0), 0.0))
    for a in range(3):
        if a == k:
            out[a] = angle * uk
        else:
            out[a] = angle * 0.5 * (M[a, k] + M[k, a]) / (2.0 * uk) if uk > 0.0 else 0.0


@kernel
def matrix_from_axis_angle(wx, wy, wz, angle, R):
    """exp: Rodrigues' matrix of a turn by `angle` about the unit axis (wx, wy, wz), into R (3, 3)
    (core.rotations.matrix_from_rotvec of angle x axis)."""
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + wx * wx * v, wx * wy * v - wz * s, wx * wz * v + wy * s
    R[1, 0], R[1, 1], R[1, 2] = wy * wx * v + wz * s, c + wy * wy * v, wy * wz * v - wx * s
    R[2, 0], R[2, 1], R[2, 2] = wz * wx * v - wy * s, wz * wy * v + wx * s, c + wz * wz * v
