"""ROS messages <-> numpy arrays, with validation. No kinematics here: the nodes call upu5dof_ros.core.

Every reader raises InputRejected with a reason that says what is wrong; every writer takes finite arrays.
"""
from __future__ import annotations

import array
import functools
import math
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Accel, Point, Pose, Quaternion, Transform, Twist, Vector3, Wrench
from numpy.typing import NDArray
from sensor_msgs.msg import JointState

from ...core.constants import QUATERNION_NORM_TOLERANCE
from ...core.errors import InputRejected
from ...core.rotations import is_unit



def finite(values: Sequence[float], what: str) -> Sequence[float]:
    """The values, or InputRejected when any is NaN or Inf (floats, tuples or arrays)."""
    for v in values:
        if not math.isfinite(v):
            raise InputRejected(f"{what} contains NaN or Inf")
    return values


def check_frame(frame_id: str, base_frame: str, what: str) -> None:
    """Accept the base frame or an empty frame_id (meaning the base frame)."""
    if frame_id not in ("", base_frame):
        raise InputRejected(f"{what} is in frame '{frame_id}', expected '{base_frame}' (no tf lookups are done)")


def xyz(v: Vector3 | Point) -> Tuple[float, float, float]:
    return v.x, v.y, v.z


def quaternion(q: Quaternion, what: str) -> Tuple[float, float, float, float]:
    """Unit quaternion xyzw; normalised only within QUATERNION_NORM_TOLERANCE."""
    return unit_quaternion(q.x, q.y, q.z, q.w, what)


def unit_quaternion(x: float, y: float, z: float, w: float, what: str) -> Tuple[float, float, float, float]:
    """quaternion() of four numbers: THE unit rule (core.rotations.is_unit), this layer's reason text."""
    x, y, z, w = finite((x, y, z, w), what)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not is_unit(n):
        raise InputRejected(f"{what} has norm {n:.9g}; a unit quaternion is required "
                            f"(normalised only within {QUATERNION_NORM_TOLERANCE:g})")
    return x / n, y / n, z / n, w / n


def pose(p: Pose | Transform, what: str) -> Tuple[Tuple[float, float, float], Tuple[float, float, float, float]]:
    """(position, unit quaternion xyzw) of a Pose or a Transform; `what` names the message part in reasons."""
    is_pose = isinstance(p, Pose)
    pos = finite(xyz(p.position if is_pose else p.translation), f"{what} position")
    return pos, quaternion(p.orientation if is_pose else p.rotation, f"{what} orientation")


def twist(t: Twist | Accel, what: str) -> Tuple[float, ...]:
    """[linear; angular] of a Twist or an Accel."""
    return finite((*xyz(t.linear), *xyz(t.angular)), what)


def wrench(w: Wrench, what: str) -> Tuple[float, ...]:
    return finite((*xyz(w.force), *xyz(w.torque)), what)


def seconds(d: Duration) -> float:
    return d.sec + d.nanosec * 1e-9


def duration(t: float) -> Duration:
    sec = int(np.floor(t))
    return Duration(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def check_times(times: Sequence[float], what: str, first: int = 0) -> None:
    """time_from_start must be strictly increasing (times[0] is point `first`)."""
    for k in range(1, len(times)):
        if not times[k] > times[k - 1]:
            raise InputRejected(f"{what}: time_from_start of point {k + first} ({times[k]:.9g} s) is not after "
                                f"point {k + first - 1} ({times[k - 1]:.9g} s)")


def joint_vector(names: Sequence[str], values: Sequence[float], wanted: Sequence[str], what: str
                 ) -> NDArray[np.float64]:
    """The values of `wanted` joints in that order, matched by name (extra names ignored)."""
    if len(values) != len(names):
        raise InputRejected(f"{what} has {len(values)} values for {len(names)} names")
    order = _order(tuple(names), tuple(wanted))
    if isinstance(order, str):
        raise InputRejected(f"{what} lacks joint(s) {order}")
    return np.array(finite([values[k] for k in order], what), dtype=float)


@functools.lru_cache(maxsize=64)
def _order(names: Tuple[str, ...], wanted: Tuple[str, ...]):
    """Indices of `wanted` in `names`, or the missing names joined by ', ' (cached: names rarely change)."""
    index = {n: k for k, n in enumerate(names)}
    missing = [n for n in wanted if n not in index]
    return ", ".join(missing) if missing else tuple(index[n] for n in wanted)


def joint_state(msg: JointState, wanted: Sequence[str]
                ) -> Tuple[NDArray[np.float64], Optional[NDArray[np.float64]], list[str]]:
    """(positions, velocities or None, notes) of the wanted joints. Positions are required and finite; velocities
    are optional, and a NaN velocity means "not measured" (joint_state_broadcaster fills missing interfaces with
    NaN): then the velocities count as not given, and the notes name those joints. Inf stays an error."""
    if len(msg.position) == 0:
        raise InputRejected("joint_states has no positions")
    pos = joint_vector(msg.name, msg.position, wanted, "joint_states position")
    if not len(msg.velocity):
        return pos, None, []
    if len(msg.velocity) != len(msg.name):
        raise InputRejected(f"joint_states velocity has {len(msg.velocity)} values for {len(msg.name)} names")
    order = _order(tuple(msg.name), tuple(wanted))              # names were checked with the positions
    raw = [msg.velocity[k] for k in order]
    missing = [n for n, v in zip(wanted, raw) if math.isnan(v)]
    if missing:
        return pos, None, [f"no velocity for {', '.join(missing)} (NaN): twist not published"]
    return pos, np.array(finite(raw, "joint_states velocity"), dtype=float), []


def _floats(values) -> list:
    return values.tolist() if isinstance(values, np.ndarray) else [float(x) for x in values]


def fill_vector3(v: Vector3 | Point, values: Iterable[float]) -> None:
    v.x, v.y, v.z = _floats(values)


def fill_pose(p: Pose, position: NDArray[np.float64], quat: NDArray[np.float64]) -> Pose:
    fill_vector3(p.position, position)
    o = p.orientation
    o.x, o.y, o.z, o.w = _floats(quat)
    return p


def fill_transform(t: Transform, position: NDArray[np.float64], quat: NDArray[np.float64]) -> Transform:
    fill_vector3(t.translation, position)
    r = t.rotation
    r.x, r.y, r.z, r.w = _floats(quat)
    return t


def fill_twist(t: Twist | Accel, values: NDArray[np.float64]) -> Twist | Accel:
    v = _floats(values)
    t.linear.x, t.linear.y, t.linear.z = v[0:3]
    t.angular.x, t.angular.y, t.angular.z = v[3:6]
    return t


def fill_wrench(w: Wrench, force: NDArray[np.float64], torque: NDArray[np.float64]) -> Wrench:
    fill_vector3(w.force, force)
    fill_vector3(w.torque, torque)
    return w


_F64 = np.dtype(np.float64)


def floats(values: Iterable[float]) -> array.array:
    """A float64[] message field: array('d') skips rosidl's per-element type and range checks."""
    if type(values) is np.ndarray and values.dtype == _F64:   # the core's results: one copy of the bytes
        return array.array("d", values.tobytes())
    return array.array("d", values)
