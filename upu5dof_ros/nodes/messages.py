"""ROS messages <-> numpy arrays, with validation. No kinematics here: the nodes call upu5dof_ros.core.

Every reader raises InputRejected with a reason that says what is wrong; every writer takes finite arrays.
"""
from __future__ import annotations

import array

from typing import Iterable, Optional, Sequence, Tuple

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Accel, Point, Pose, Quaternion, Transform, Twist, Vector3, Wrench
from numpy.typing import NDArray
from sensor_msgs.msg import JointState

#: A quaternion whose norm is within this of 1 is normalised; anything further off is rejected.
QUATERNION_NORM_TOLERANCE = 1e-6


class InputRejected(ValueError):
    """A message that cannot be used as given; str() is the reason published in diagnostics."""


def finite(values: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    if not np.all(np.isfinite(values)):
        raise InputRejected(f"{what} contains NaN or Inf")
    return values


def check_frame(frame_id: str, base_frame: str, what: str) -> None:
    """Accept the base frame or an empty frame_id (meaning the base frame)."""
    if frame_id not in ("", base_frame):
        raise InputRejected(f"{what} is in frame '{frame_id}', expected '{base_frame}' (no tf lookups are done)")


def xyz(v: Vector3 | Point) -> NDArray[np.float64]:
    return np.array([v.x, v.y, v.z], dtype=float)


def quaternion(q: Quaternion, what: str) -> NDArray[np.float64]:
    """Unit quaternion xyzw; normalised only within QUATERNION_NORM_TOLERANCE."""
    arr = finite(np.array([q.x, q.y, q.z, q.w], dtype=float), what)
    n = float(np.linalg.norm(arr))
    if abs(n - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InputRejected(f"{what} has norm {n:.9g}; a unit quaternion is required "
                            f"(normalised only within {QUATERNION_NORM_TOLERANCE:g})")
    return arr / n


def pose(p: Pose | Transform, what: str) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position, unit quaternion xyzw) of a Pose or a Transform."""
    pos = xyz(p.position if isinstance(p, Pose) else p.translation)
    return finite(pos, f"{what} position"), quaternion(p.orientation if isinstance(p, Pose) else p.rotation, what)


def twist(t: Twist | Accel, what: str) -> NDArray[np.float64]:
    """[linear; angular] of a Twist or an Accel."""
    return finite(np.concatenate([xyz(t.linear), xyz(t.angular)]), what)


def wrench(w: Wrench, what: str) -> NDArray[np.float64]:
    return finite(np.concatenate([xyz(w.force), xyz(w.torque)]), what)


def seconds(d: Duration) -> float:
    return d.sec + d.nanosec * 1e-9


def duration(t: float) -> Duration:
    sec = int(np.floor(t))
    return Duration(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def check_times(times: Sequence[float], what: str) -> None:
    """time_from_start must be strictly increasing."""
    for k in range(1, len(times)):
        if not times[k] > times[k - 1]:
            raise InputRejected(f"{what}: time_from_start of point {k} ({times[k]:.9g} s) is not after point "
                                f"{k - 1} ({times[k - 1]:.9g} s)")


def joint_vector(names: Sequence[str], values: Sequence[float], wanted: Sequence[str], what: str
                 ) -> NDArray[np.float64]:
    """The values of `wanted` joints in that order, matched by name (extra names ignored)."""
    if len(values) != len(names):
        raise InputRejected(f"{what} has {len(values)} values for {len(names)} names")
    index = {n: k for k, n in enumerate(names)}
    missing = [n for n in wanted if n not in index]
    if missing:
        raise InputRejected(f"{what} lacks joint(s) {', '.join(missing)}")
    return finite(np.array([values[index[n]] for n in wanted], dtype=float), what)


def joint_state(msg: JointState, wanted: Sequence[str]) -> Tuple[NDArray[np.float64], Optional[NDArray[np.float64]]]:
    """(positions, velocities or None) of the wanted joints; positions are required, velocities optional."""
    if len(msg.position) == 0:
        raise InputRejected("joint_states has no positions")
    pos = joint_vector(msg.name, msg.position, wanted, "joint_states position")
    vel = None
    if len(msg.velocity):
        vel = joint_vector(msg.name, msg.velocity, wanted, "joint_states velocity")
    return pos, vel


def fill_vector3(v: Vector3 | Point, values: Iterable[float]) -> None:
    v.x, v.y, v.z = (float(x) for x in values)


def fill_pose(p: Pose, position: NDArray[np.float64], quat: NDArray[np.float64]) -> Pose:
    fill_vector3(p.position, position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(x) for x in quat)
    return p


def fill_transform(t: Transform, position: NDArray[np.float64], quat: NDArray[np.float64]) -> Transform:
    fill_vector3(t.translation, position)
    t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = (float(x) for x in quat)
    return t


def fill_twist(t: Twist | Accel, values: NDArray[np.float64]) -> Twist | Accel:
    fill_vector3(t.linear, values[0:3])
    fill_vector3(t.angular, values[3:6])
    return t


def fill_wrench(w: Wrench, force: NDArray[np.float64], torque: NDArray[np.float64]) -> Wrench:
    fill_vector3(w.force, force)
    fill_vector3(w.torque, torque)
    return w


def floats(values: Iterable[float]) -> array.array:
    """A float64[] message field: array('d') skips rosidl's per-element type and range checks."""
    return array.array("d", values)
