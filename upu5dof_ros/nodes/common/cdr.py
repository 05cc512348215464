"""Plain-CDR (XCDR1, little endian: the encoding of ROS 2's DDS middlewares) for the messages on the hot paths:
reading a MultiDOFJointTrajectory a chunk of points at a time and writing a JointTrajectory point by point (plans),
reading PoseStamped and JointState (the nodes' streamed inputs) and writing actuator/command and platform/pose
(their streamed outputs).

Why: rclpy converts a 10 000-point message to Python objects (or back) in one call that holds the interpreter for
0.25 s (and 0.04 s per output), so a streamed set-point would wait behind it. A raw subscription (`raw=True`)
hands over the bytes at once; this module reads them in chunks between streamed messages, and a publisher takes
the written bytes as they are (`Publisher.publish(bytes)`). Tests hold both sides to rclpy's own
(de)serialisation. Alignment is counted from the end of the 4-byte encapsulation header, as CDR does.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import lru_cache
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

#: The encapsulation header of plain CDR, little endian (XCDR1 CDR_LE).
CDR_LE = b"\x00\x01\x00\x00"
_U32, _STAMP = struct.Struct("<I"), struct.Struct("<iI")


class CdrError(ValueError):
    """The bytes are not a message of the expected type in little-endian plain CDR."""


_POSE = struct.Struct("<7d")


def read_pose_stamped(data: bytes) -> Tuple[Tuple[int, int], str, Tuple[float, ...], Tuple[float, ...]]:
    """((sec, nanosec), frame_id, position xyz, orientation xyzw) of a serialised geometry_msgs/PoseStamped: the
    streamed target, read without building the six Python message objects rclpy would (about 20 us at 1 kHz)."""
    if bytes(data[:2]) != CDR_LE[:2] or len(data) < 16:
        raise CdrError("not a little-endian plain-CDR PoseStamped")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    (n,) = _U32.unpack_from(data, 12)
    at = 16 + n
    at += (-(at - 4)) % 8
    if n == 0 or at + 56 > len(data):
        raise CdrError("PoseStamped ends early")
    frame = bytes(data[16:16 + n - 1]).decode("utf-8", errors="replace")
    v = _POSE.unpack_from(data, at)
    return (sec, nanosec), frame, v[0:3], v[3:7]


@dataclass(frozen=True)
class JointStateData:
    """A sensor_msgs/JointState's fields as messages.joint_state reads them (no rclpy objects)."""

    stamp: Tuple[int, int]
    frame_id: str
    name: Tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


def read_joint_state(data: bytes) -> JointStateData:
    """A serialised sensor_msgs/JointState, read without building rclpy's message objects (the forward node's
    1 kHz input). The names, the same in every message of a stream, are decoded once per distinct byte string (of
    the names alone, not of the padding between them)."""
    size = len(data)
    if bytes(data[:2]) != CDR_LE[:2] or size < 20:
        raise CdrError("not a little-endian plain-CDR JointState")
    stamp = _STAMP.unpack_from(data, 4)
    (n,) = _U32.unpack_from(data, 12)
    at = 16 + n
    if n == 0 or at + 4 > size:
        raise CdrError("JointState ends early")
    frame = bytes(data[16:at - 1]).decode("utf-8", errors="replace")
    at += (-(at - 4)) % 4
    (count,) = _U32.unpack_from(data, at)
    at += 4
    pieces = []                  # each name with its length prefix, without the alignment padding between them
    for _ in range(count):
        if at + 4 > size:
            raise CdrError("JointState ends early")
        (k,) = _U32.unpack_from(data, at)
        pieces.append(data[at:at + 4 + k])
        at += 4 + k
        at += (-(at - 4)) % 4
    if at > size:
        raise CdrError("JointState ends early")
    names = _names(b"".join(pieces))
    arrays = []
    for _ in range(3):
        at += (-(at - 4)) % 4
        if at + 4 > size:
            raise CdrError("JointState ends early")
        (k,) = _U32.unpack_from(data, at)
        at += 4
        if k:
            at += (-(at - 4)) % 8
            if at + 8 * k > size:
                raise CdrError("JointState ends early")
            arrays.append(np.frombuffer(data, dtype="<f8", count=k, offset=at))
            at += 8 * k
        else:
            arrays.append(_EMPTY)
    return JointStateData(stamp, frame, names, *arrays)


_EMPTY = np.empty(0)


@lru_cache(maxsize=16)
def _names(pieces: bytes) -> Tuple[str, ...]:
    """The strings of a CDR string sequence given as its length-prefixed strings back to back (the padding left
    out: a serialiser need not zero it, and a cache keyed on it missed every other message)."""
    names, at = [], 0
    while at < len(pieces):
        (k,) = _U32.unpack_from(pieces, at)
        names.append(pieces[at + 4:at + 4 + max(k - 1, 0)].decode("utf-8", errors="replace"))
        at += 4 + k
    return tuple(names)


class CdrReader:
    """Sequential reader over one serialised message (alignment relative to the encapsulation's end)."""

    def __init__(self, data: bytes) -> None:
        if bytes(data[:2]) != CDR_LE[:2]:
            raise CdrError(f"not little-endian plain CDR (encapsulation {bytes(data[:4]).hex()})")
        self.data, self.pos = memoryview(data), 4

    def _align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def _need(self, n: int) -> None:
        if self.pos + n > len(self.data):
            raise CdrError("message ends early")

    def u32(self) -> int:
        self._align(4)
        self._need(4)
        (v,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def stamp(self) -> Tuple[int, int]:
        """A builtin_interfaces Time or Duration: (sec, nanosec)."""
        self._align(4)
        self._need(8)
        v = _STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return v

    def string(self) -> str:
        n = self.u32()
        self._need(n)
        text = bytes(self.data[self.pos:self.pos + max(n - 1, 0)]).decode("utf-8", errors="replace")
        self.pos += n
        return text

    def doubles(self, n: int) -> NDArray[np.float64]:
        self._align(8)
        self._need(8 * n)
        out = np.frombuffer(self.data, dtype="<f8", count=n, offset=self.pos)
        self.pos += 8 * n
        return out

    def first_of_sequence(self, width: int) -> Optional[NDArray[np.float64]]:
        """A sequence of structs of `width` doubles: the first one (None if the sequence is empty)."""
        count = self.u32()
        if count == 0:
            return None
        first = self.doubles(width)
        self._need(8 * width * (count - 1))
        self.pos += 8 * width * (count - 1)
        return first


class MultiDofPlanReader:
    """A serialised trajectory_msgs/MultiDOFJointTrajectory: the header at once, the points in chunks as arrays."""

    def __init__(self, data: bytes) -> None:
        self.r = CdrReader(data)
        self.stamp = self.r.stamp()
        self.frame_id = self.r.string()
        self.joint_names = [self.r.string() for _ in range(self.r.u32())]
        self.count = self.r.u32()
        self.read = 0

    def points(self, n: int) -> "PlanChunk":
        """The next n points (fewer at the end)."""
        n = min(n, self.count - self.read)
        c = PlanChunk(np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 6)), np.zeros((n, 6)), np.empty(n),
                      [], np.zeros(n, dtype=bool), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
        r = self.r
        for i in range(n):
            t = r.first_of_sequence(7)
            if t is not None:
                c.has_transform[i] = True
                c.position[i], c.quaternion[i] = t[:3], t[3:]
            v = r.first_of_sequence(6)
            if v is not None:
                c.has_twist[i] = True
                c.twist[i] = v
            a = r.first_of_sequence(6)
            if a is not None:
                c.has_accel[i] = True
                c.accel[i] = a
            sec, nsec = r.stamp()
            c.stamps.append((sec, nsec))
            c.times[i] = sec + nsec * 1e-9
        self.read += n
        return c


@dataclass
class PlanChunk:
    """Points of a MultiDOFJointTrajectory as arrays: the first transform (position, quaternion xyzw), the first
    velocity and acceleration (zero where none: see the has_* masks), time_from_start in s and as (sec, nanosec)."""

    position: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    twist: NDArray[np.float64]
    accel: NDArray[np.float64]
    times: NDArray[np.float64]
    stamps: List[Tuple[int, int]]
    has_transform: NDArray[np.bool_]
    has_twist: NDArray[np.bool_]
    has_accel: NDArray[np.bool_]


@lru_cache(maxsize=64)
def _point_struct(mask: Tuple[bool, ...], start: int) -> struct.Struct:
    """The layout of one JointTrajectoryPoint: for each of its four float64[] fields a count and (if present) 5
    doubles aligned to 8, then time_from_start; `start` is the point's offset mod 8 (0 or 4)."""
    fmt, pos = "<", start
    for present in mask:
        fmt, pos = fmt + "I", pos + 4
        if present:
            pad = (-pos) % 8
            fmt, pos = fmt + "x" * pad + "5d", pos + pad + 40
    return struct.Struct(fmt + "iI")


class JointTrajectoryWriter:
    """Writes a trajectory_msgs/JointTrajectory whose points all carry the same fields, 5 values each."""

    FIELDS = ("positions", "velocities", "accelerations", "effort")

    def __init__(self, stamp: Tuple[int, int], frame_id: str, joint_names: Sequence[str], count: int,
                 fields: Sequence[str]) -> None:
        self.buf = bytearray(CDR_LE)
        self.mask = tuple(f in fields for f in self.FIELDS)
        self._stamp(stamp)
        self._string(frame_id)
        self._u32(len(joint_names))
        for name in joint_names:
            self._string(name)
        self._u32(count)

    def _align(self, n: int) -> None:
        self.buf += b"\0" * ((-(len(self.buf) - 4)) % n)

    def _u32(self, v: int) -> None:
        self._align(4)
        self.buf += _U32.pack(v)

    def _stamp(self, stamp: Tuple[int, int]) -> None:
        self._align(4)
        self.buf += _STAMP.pack(*stamp)

    def _string(self, text: str) -> None:
        raw = text.encode("utf-8") + b"\0"
        self._u32(len(raw))
        self.buf += raw

    def points(self, values: Sequence[Optional[NDArray[np.float64]]], times: Sequence[Tuple[int, int]]) -> None:
        """Append len(times) points; values = the four fields' (n, 5) arrays in FIELDS order (None if absent)."""
        self._align(4)
        cols = [v.tolist() if present else None for v, present in zip(values, self.mask)]
        for i, (sec, nsec) in enumerate(times):
            args = []
            for col in cols:
                if col is None:
                    args.append(0)                   # an absent field: an empty sequence
                else:
                    args.append(5)
                    args.extend(col[i])
            st = _point_struct(self.mask, (len(self.buf) - 4) % 8)
            self.buf += st.pack(*args, sec, nsec)

    def bytes(self) -> bytes:
        return bytes(self.buf)


class CommandWriter:
    """actuator/command as bytes: a one-point JointTrajectory carrying all four fields, time_from_start 0; per
    message only the stamp and the 20 numbers change (rclpy's conversion of the message object costs more than
    the rest of the inverse node's callback)."""

    def __init__(self, frame_id: str, joint_names: Sequence[str]) -> None:
        w = JointTrajectoryWriter((0, 0), frame_id, joint_names, 1, JointTrajectoryWriter.FIELDS)
        w._align(4)
        self.tail = bytes(w.buf[12:])                  # everything after the stamp, up to the point
        self.point = _point_struct((True,) * 4, (len(w.buf) - 4) % 8)

    def write(self, stamp: Tuple[int, int], values: Sequence[float]) -> bytes:
        """values: positions, velocities, accelerations, effort (5 each, 20 in all)."""
        v = values
        return b"".join((CDR_LE, _STAMP.pack(*stamp), self.tail,
                         self.point.pack(5, *v[0:5], 5, *v[5:10], 5, *v[10:15], 5, *v[15:20], 0, 0)))


class PoseStampedWriter:
    """geometry_msgs/PoseStamped as bytes for one frame_id: the forward node's platform/pose."""

    def __init__(self, frame_id: str) -> None:
        raw = frame_id.encode("utf-8") + b"\0"
        self.tail = _U32.pack(len(raw)) + raw + b"\0" * ((-(12 + len(raw))) % 8)

    def write(self, stamp: Tuple[int, int], position: Sequence[float], quaternion: Sequence[float]) -> bytes:
        return b"".join((CDR_LE, _STAMP.pack(*stamp), self.tail, _POSE.pack(*position, *quaternion)))
