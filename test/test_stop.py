"""The stop (docs/nodes.md "Stop and following error"). core.stop: the braking comes to rest, never exceeds the
acceleration and jerk limits (finite differences of its samples), and is the time-optimal stop (closed forms, and
Ruckig's velocity interface as an independent implementation). nodes.inverse.commanded: the state a stop brakes from,
read back
from actuator/command's bytes. The node in the simulator: test_stop_sim.py."""
import math

import numpy as np
import pytest
import ruckig
from builtin_interfaces.msg import Duration, Time
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from upu5dof_ros.core.errors import ConfigError, InputShapeError, NonFiniteInputError
from upu5dof_ros.core.stop import stop_profile, stop_time
from upu5dof_ros.nodes.common.cdr import CdrReader, CommandWriter, JointTrajectoryWriter
from upu5dof_ros.nodes.inverse.commanded import CommandedState, read_plan_samples

A5, J5 = np.array([1.0, 1.0, 1.0, 2.0, 2.0]), np.array([10.0, 10.0, 10.0, 20.0, 20.0])   # the default limits
DT = 0.001


def random_state(rng, n=5, over=1.0):
    """A commanded state within the limits (|a| <= over * A): position, velocity, acceleration."""
    return rng.uniform(1.0, 1.2, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-over, over, n) * A5[:n]


def ruckig_stop(v0, a0, A, J):
    """(duration, distance) of one axis' stop by Ruckig's velocity interface (its own time-optimal profile)."""
    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [a0]
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1e9], [A], [J]
    assert otg.calculate(inp, traj) == ruckig.Result.Working
    return traj.duration, traj.at_time(traj.duration)[0][0]


def with_start(profile, samples):
    """The samples with the start state in front (finite differences across the first period too)."""
    return [np.vstack([x0[None], x]) for x0, x in ((profile.position, samples.position),
                                                    (profile.velocity, samples.velocity),
                                                    (profile.acceleration, samples.acceleration))]


@pytest.mark.core
def test_the_braking_comes_to_rest_within_the_acceleration_and_jerk_limits():
    rng = np.random.default_rng(29)
    for _ in range(200):
        p0, v0, a0 = random_state(rng)
        profile = stop_profile(p0, v0, a0, A5, J5)
        samples = profile.sample(DT)
        p, v, a = with_start(profile, samples)
        assert np.all(v[-1] == 0.0) and np.all(a[-1] == 0.0)                  # at rest, exactly
        np.testing.assert_allclose(p[-1], profile.final_position, rtol=0, atol=1e-15)
        assert np.all(np.abs(a) <= A5 * (1 + 1e-12))
        assert np.all(np.abs(np.diff(a, axis=0)) / DT <= J5 * (1 + 1e-9))      # the jerk, by finite differences
        assert np.all(np.abs(np.diff(v, axis=0)) / DT <= A5 * (1 + 1e-9))      # the acceleration, likewise
        # jerk-limited motion is cubic per period: the trapezoid rule on v is exact to J dt^3 / 12
        trapezoid = np.abs(np.diff(p, axis=0) - (v[1:] + v[:-1]) / 2 * DT)
        assert np.all(trapezoid <= J5 * DT**3 / 12 * (1 + 1e-6) + 1e-15)
        assert len(samples) == max(1, math.ceil(profile.duration / DT - 1e-9))
        assert samples.times[-1] >= profile.duration


@pytest.mark.core
@pytest.mark.parametrize("v0", [0.3, -0.3, 0.05, -0.02, 1e-7])
def test_from_constant_velocity_the_stop_takes_the_closed_form_time_and_distance(v0):
    """a0 = 0: the acceleration ramps to the limit and back (trapezoid), or to a peak below it (triangle) when
    |v0| < A^2 / J; the velocity profile is symmetric, so the distance is v0 T / 2."""
    A, J = 1.0, 10.0
    T = abs(v0) / A + A / J if abs(v0) >= A * A / J else 2.0 * math.sqrt(abs(v0) / J)
    profile = stop_profile([0.0], [v0], [0.0], [A], [J])
    assert profile.duration == pytest.approx(T, rel=1e-12)
    assert profile.final_position[0] == pytest.approx(v0 * T / 2.0, rel=1e-9)


@pytest.mark.core
def test_the_stop_is_ruckigs_time_optimal_one():
    """Per axis against Ruckig (velocity interface to v = a = 0, its own time-optimal profile): the same duration
    and distance, for states within the limits and beyond them (|a0| up to 1.5 A, as an unfiltered stream may
    command)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        A, J = rng.uniform(0.2, 3.0), rng.uniform(1.0, 50.0)
        v0, a0 = rng.uniform(-0.5, 0.5), rng.uniform(-1.5, 1.5) * A
        duration, distance = ruckig_stop(v0, a0, A, J)
        profile = stop_profile([0.0], [v0], [a0], [A], [J])
        assert stop_time(v0, a0, A, J) == pytest.approx(duration, rel=1e-9, abs=1e-12)
        assert profile.final_position[0] == pytest.approx(distance, rel=1e-8, abs=1e-12)
        # and never faster than the bound every stop obeys: |v0| cannot be removed quicker than at |a| = A
        assert profile.duration >= (abs(v0) - a0 * a0 / (2 * J)) / A - 1e-12


@pytest.mark.core
def test_a_state_beyond_the_acceleration_limit_is_brought_back_without_exceeding_it_more():
    profile = stop_profile([0.0, 0.0], [0.2, -0.2], [-1.5, 1.5], [1.0, 1.0], [10.0, 10.0])   # braking, too hard
    _, v, a = with_start(profile, profile.sample(DT))
    assert np.all(np.abs(a) <= 1.5) and np.all(np.abs(a[DT * np.arange(len(a)) >= 0.05 + DT]) <= 1.0 + 1e-12)
    assert np.all(np.abs(np.diff(a, axis=0)) / DT <= 10.0 * (1 + 1e-9)) and np.all(v[-1] == 0.0)


@pytest.mark.core
def test_at_rest_the_stop_is_the_state_itself():
    samples = stop_profile([1.1, 0.2], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [10.0, 10.0]).sample(DT)
    assert len(samples) == 1 and samples.position.tolist() == [[1.1, 0.2]] and not samples.velocity.any()


@pytest.mark.core
@pytest.mark.parametrize("args, error, match", [
    (([1.0, np.nan], [0, 0], [0, 0], [1, 1], [1, 1]), NonFiniteInputError, "position contains NaN"),
    (([1.0, 1.0], [0, 0, 0], [0, 0], [1, 1], [1, 1]), InputShapeError, "velocity must have 2 values"),
    (([1.0], [0], [0], [0.0], [1]), ConfigError, "limits must be positive"),
    (([1.0], ["x"], [0], [1], [1]), InputShapeError, "velocity must be numbers"),
])
def test_bad_input_is_refused(args, error, match):
    with pytest.raises(error, match=match):
        stop_profile(*args)
    with pytest.raises(ConfigError, match="period must be a positive"):
        stop_profile([1.0], [0.1], [0.0], [1.0], [10.0]).sample(0.0)


# -- nodes.inverse.commanded: the state a stop brakes from
# ---------------------------------------------------------------
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]


def plan_bytes(stamp, times, values, frame="base_link", names=NAMES):
    w = JointTrajectoryWriter(stamp, frame, names, len(times), JointTrajectoryWriter.FIELDS)
    w.points(values, [(int(t), int(round((t % 1) * 1e9))) for t in times])
    return w.bytes()


def test_plan_samples_are_read_back_from_the_bytes_rclpy_writes():
    """Every alignment of the first point (the header's strings shift it by 4): rclpy's serialisation read back."""
    rng = np.random.default_rng(3)
    aligned = set()
    for frame in ("b", "ba", "bas", "base"):
        values = [rng.normal(size=(4, 5)) for _ in range(4)]
        msg = JointTrajectory(joint_names=NAMES)
        msg.header.frame_id, msg.header.stamp = frame, Time(sec=5, nanosec=6)
        msg.points = [JointTrajectoryPoint(positions=values[0][k].tolist(), velocities=values[1][k].tolist(),
                                           accelerations=values[2][k].tolist(), effort=values[3][k].tolist(),
                                           time_from_start=Duration(sec=k, nanosec=250_000_000)) for k in range(4)]
        data = serialize_message(msg)
        s = read_plan_samples(data)
        assert s.stamp == (5, 6) and s.times.tolist() == [k + 0.25 for k in range(4)]
        for got, want in zip((s.position, s.velocity, s.acceleration, s.effort), values):
            assert np.array_equal(got, want)
        assert read_plan_samples(plan_bytes((5, 6), s.times, values, frame)).position.tolist() == s.position.tolist()
        r = CdrReader(data)                                              # where the first point starts
        r.stamp(), r.string(), [r.string() for _ in range(r.u32())], r.u32()
        aligned.add((r.pos - 4) % 8)
    assert aligned == {0, 4}


def test_the_commanded_state_of_a_plan_is_its_sample_at_that_time():
    t = np.linspace(0.0, 1.0, 11)
    pos = np.outer(t, np.ones(5)) * 0.1 + 1.0
    vel, acc, eff = np.full((11, 5), 0.1), np.zeros((11, 5)), np.ones((11, 5))
    c = CommandedState()
    assert c.state(0.0, 0.02, 0.0) is None                              # nothing commanded
    c.record(plan_bytes((0, 0), t, [pos, vel, acc, eff]), now=10.0)      # stamp 0: starts when published
    (p, v, a, e), where = c.state(10.35, 0.02, 0.0)
    np.testing.assert_allclose(p, 1.035, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, 0.1)
    np.testing.assert_allclose(e, 1.0)
    assert "the plan at 0.350 s of 1.000 s" == where
    (p, v, _, _), where = c.state(12.0, 0.02, 0.0)                       # after its end: at rest at its last point
    np.testing.assert_allclose(p, 1.1)
    assert not v.any() and where == "the plan's end, at rest"
    c.record(plan_bytes((100, 0), t, [pos, vel, acc, eff]), now=10.0)    # stamped: starts at ROS time 100 s
    (p, _, _, _), _ = c.state(11.5, 0.02, ros_offset=100.0 - 11.0)       # 0.5 s into it
    np.testing.assert_allclose(p, 1.05, rtol=0, atol=1e-12)


def test_a_streamed_set_point_is_braked_from_while_it_is_being_reached_then_from_rest():
    writer = CommandWriter("base_link", NAMES)
    c = CommandedState()
    p0, p1 = np.full(5, 1.0), np.full(5, 1.001)
    c.record(writer.write((7, 0), [*p0, *[0.0] * 15]), now=5.000)           # a pose-only stream: rates 0
    c.record(writer.write((7, 10_000_000), [*p1, *[0.0] * 15]), now=5.010)
    (p, v, _, _), where = c.state(5.015, 0.02, 0.0)
    np.testing.assert_allclose(v, 0.1)                                   # 1 mm in 10 ms of the stamps
    np.testing.assert_allclose(p, p1)
    assert "moving as its positions did" in where
    (_, v, _, _), _ = c.state(5.015, 0.02, 0.0, estimate=False)          # the online filter's zero rates are true
    assert not v.any()
    (p, v, _, _), where = c.state(5.5, 0.02, 0.0)                        # reached long ago: at rest there
    assert not v.any() and "at rest at the last set-point" in where
    c.record(writer.write((7, 20_000_000), [*p1, *[0.2] * 5, *[0.5] * 5, *[3.0] * 5]), now=5.020)
    (p, v, a, e), where = c.state(5.021, 0.02, 0.0)                      # with rates: as commanded
    assert v.tolist() == [0.2] * 5 and a.tolist() == [0.5] * 5 and e.tolist() == [3.0] * 5
    assert where == "the last set-point"
