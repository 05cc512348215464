"""What the simulated drives are told (sim/drive.py), without ROS: the command rows of each command interface, of a
trajectory plan, and what replaces what. The expected rows are written here from the definitions (a held
position, the integral of a piecewise-constant velocity, a linear interpolation), not from the code under test."""
import numpy as np
import pytest

from upu5dof_ros.sim.drive import Drives
from upu5dof_ros.sim.interpolation import TrajectorySpline

H = 0.001                                            # the simulator's step (1 kHz)


def half_steps(t0: float, n: int) -> np.ndarray:
    """The 2 n + 1 times of n steps' command rows: t0, t0 + h/2, ..., t0 + n h."""
    return np.array([t0 + k * H / 2 for k in range(2 * n + 1)])


def random_positions(rng) -> np.ndarray:
    return np.concatenate([rng.uniform(1.0, 1.3, 3), rng.uniform(-0.5, 0.5, 2)])


@pytest.mark.parametrize("interface", ["position", "velocity", "effort"])
def test_no_command_holds_where_the_machine_was_put(interface):
    x0 = np.array([1.1, 1.15, 1.2, 0.1, -0.2])
    rows = Drives(interface, x0).rows(2.5, H, 7)
    assert rows.steps == 7 and rows.array.shape == (15, 15)
    np.testing.assert_array_equal(rows.positions, np.tile(x0, (15, 1)))
    np.testing.assert_array_equal(rows.velocities, 0.0)
    np.testing.assert_array_equal(rows.efforts, 0.0)


def test_the_held_positions_are_a_copy():
    x = np.array([1.1, 1.15, 1.2, 0.1, -0.2])
    drives = Drives("position", x)
    x[:] = 0.0                                       # the machine moves on (its positions are a view of its state)
    np.testing.assert_array_equal(drives.rows(0.0, H, 1).positions[0], [1.1, 1.15, 1.2, 0.1, -0.2])


def test_position_mode_holds_the_command():
    rng = np.random.default_rng(11)
    drives = Drives("position", random_positions(rng))
    for _ in range(20):
        command, t_cmd = random_positions(rng), rng.uniform(0.0, 10.0)
        drives.command(command, t_cmd)
        n = int(rng.integers(1, 40))
        rows = drives.rows(t_cmd + rng.uniform(0.0, 2.0), H, n)
        assert rows.array.shape == (2 * n + 1, 15)
        for k in range(2 * n + 1):
            assert rows.positions[k].tolist() == command.tolist()
        assert not rows.velocities.any() and not rows.efforts.any()


def test_velocity_mode_integrates_the_reference_from_the_command_time():
    """Commands v_1 at t_1, v_2 at t_2, ...: the position reference is x0 + the integral of the piecewise-constant
    velocity since t_1, continuous at each new command; the velocity reference is the last command."""
    rng = np.random.default_rng(12)
    x0 = random_positions(rng)
    drives = Drives("velocity", x0)
    history = []                                     # (time, velocity) of every command so far

    def integral(t):
        """x0 + sum of v_i (min(t, t_{i+1}) - t_i) over the commands before t (the last one open-ended)."""
        x = x0.copy()
        for i, (ti, vi) in enumerate(history):
            end = history[i + 1][0] if i + 1 < len(history) else t
            x += vi * (min(t, end) - ti)
        return x

    t = 0.3
    for _ in range(8):
        t += rng.uniform(0.05, 1.5)
        v = rng.normal(scale=0.02, size=5)
        drives.command(v, t)
        history.append((t, v))
        start = t + rng.uniform(0.0, 0.5)
        rows = drives.rows(start, H, 25)
        times = half_steps(start, 25)
        for k in (0, 1, 17, 50):
            np.testing.assert_allclose(rows.positions[k], integral(times[k]), rtol=0, atol=1e-13)
            np.testing.assert_array_equal(rows.velocities[k], v)
        assert not rows.efforts.any()
    # a few times by hand: 1 cm/s on r2 for 2 s, then -0.5 cm/s
    drives = Drives("velocity", np.zeros(5))
    drives.command([0.0, 0.01, 0.0, 0.0, 0.0], 1.0)
    drives.command([0.0, -0.005, 0.0, 0.0, 0.0], 3.0)
    rows = drives.rows(4.0, H, 1000)                 # 4.0 .. 5.0 s
    assert rows.positions[0, 1] == pytest.approx(0.02 - 0.005, abs=1e-15)
    assert rows.positions[-1, 1] == pytest.approx(0.02 - 0.010, abs=1e-15)
    assert not np.delete(rows.positions, 1, axis=1).any()


def test_effort_mode_puts_the_command_in_the_effort_column_only():
    rng = np.random.default_rng(13)
    drives = Drives("effort", random_positions(rng))
    for _ in range(10):
        tau = rng.normal(scale=500.0, size=5)
        drives.command(tau, rng.uniform(0.0, 5.0))
        rows = drives.rows(rng.uniform(0.0, 5.0), H, 9)
        np.testing.assert_array_equal(rows.efforts, np.tile(tau, (19, 1)))
        assert not rows.positions.any() and not rows.velocities.any()


def linear_plan(x0, x1, e1, start, duration):
    """Positions only (a linear segment), efforts e1 at both knots' end: JTC's degree-1 spline."""
    return TrajectorySpline.build(start, x0, np.zeros(5), [start + duration], [x1], efforts=[e1])


def test_a_plan_fills_the_three_columns():
    """A linear plan from x0 at t_s to x1 at t_s + T with feed-forward e: the position reference is the line, its
    velocity (x1 - x0) / T, the effort e; held at x1, at rest, after the end."""
    rng = np.random.default_rng(14)
    for _ in range(10):
        x0, x1, e = random_positions(rng), random_positions(rng), rng.normal(scale=100.0, size=5)
        ts, T = rng.uniform(0.0, 3.0), rng.uniform(0.05, 0.2)
        drives = Drives(str(rng.choice(["position", "velocity", "effort"])), x0)
        drives.command(random_positions(rng), ts - 0.1)
        drives.follow(linear_plan(x0, x1, e, ts, T))
        assert drives.direct is None
        n = round(1.5 * T / H)
        rows = drives.rows(ts, H, n)
        for k, t in enumerate(half_steps(ts, n)):
            if t < ts + T - 1e-12:
                np.testing.assert_allclose(rows.positions[k], x0 + (x1 - x0) * (t - ts) / T, rtol=0, atol=1e-12)
                np.testing.assert_allclose(rows.velocities[k], (x1 - x0) / T, rtol=1e-12)
            elif t > ts + T + 1e-12:
                np.testing.assert_allclose(rows.positions[k], x1, rtol=0, atol=1e-15)
                np.testing.assert_array_equal(rows.velocities[k], 0.0)
            np.testing.assert_allclose(rows.efforts[k], e, rtol=1e-12)


def test_a_new_direct_command_drops_the_plan():
    x0 = np.array([1.1, 1.15, 1.2, 0.1, -0.2])
    drives = Drives("position", x0)
    drives.follow(linear_plan(x0, x0 + 0.05, np.ones(5), 0.0, 1.0))
    command = x0 - 0.02
    drives.command(command, 0.5)
    assert drives.spline is None
    rows = drives.rows(0.5, H, 10)
    np.testing.assert_array_equal(rows.positions, np.tile(command, (21, 1)))
    assert not rows.velocities.any() and not rows.efforts.any()


def test_a_trajectory_starts_from_the_plan_it_replaces_or_from_the_machine():
    x0, v_measured = np.array([1.1, 1.15, 1.2, 0.1, -0.2]), np.full(5, 0.003)
    drives = Drives("position", x0)
    x, v = drives.start_state(0.4, x0 + 0.01, v_measured)          # no plan: the measured state
    np.testing.assert_array_equal(x, x0 + 0.01)
    np.testing.assert_array_equal(v, v_measured)
    drives.follow(linear_plan(x0, x0 + 0.1, np.zeros(5), 0.0, 1.0))
    x, v = drives.start_state(0.4, x0 + 0.01, v_measured)          # a plan: its reference there
    np.testing.assert_allclose(x, x0 + 0.04, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, np.full(5, 0.1), rtol=1e-12)


def test_switching_the_interface_drops_the_command_and_holds_where_the_machine_is():
    rng = np.random.default_rng(15)
    modes = ["position", "velocity", "effort"]
    for _ in range(12):
        old, new = rng.choice(modes, 2, replace=False)
        drives = Drives(str(old), random_positions(rng))
        drives.command(rng.normal(size=5), 1.0)
        if rng.random() < 0.5:
            drives.follow(linear_plan(np.zeros(5), np.ones(5), np.ones(5), 1.0, 1.0))
        here = random_positions(rng)
        assert drives.set_interface(str(new), here)
        assert drives.direct is None and drives.spline is None and drives.interface == new
        rows = drives.rows(2.0, H, 5)
        np.testing.assert_array_equal(rows.positions, np.tile(here, (11, 1)))
        assert not rows.velocities.any() and not rows.efforts.any()
    drives = Drives("velocity", np.zeros(5))
    drives.command(np.full(5, 0.01), 0.0)
    assert not drives.set_interface("velocity", np.ones(5))        # the same interface: nothing changes
    np.testing.assert_allclose(drives.rows(1.0, H, 1).positions[0], np.full(5, 0.01), rtol=1e-12)


def test_hold_after_a_state_is_set():
    """sim/set_state: the command and the plan are dropped and the drives hold the new state."""
    drives = Drives("velocity", np.zeros(5))
    drives.command(np.full(5, 0.02), 0.0)
    drives.hold(np.full(5, 1.05))
    rows = drives.rows(3.0, H, 2)
    np.testing.assert_array_equal(rows.positions, np.full((5, 5), 1.05))
    assert not rows.velocities.any()


def test_command_rows_are_views_of_one_buffer():
    """core.simulation.CommandRows: positions, velocities and efforts write the rows the kernel reads; a window of
    steps is a view of its rows; a buffer that is not 2 n + 1 rows of commands is refused."""
    from upu5dof_ros.core.errors import InputShapeError
    from upu5dof_ros.core.simulation import CommandRows
    x = np.array([1.1, 1.15, 1.2, 0.1, -0.2])
    rows = CommandRows.holding(4, x)
    rows.velocities[2] = 7.0
    rows.efforts[:, 3] = -1.5
    assert rows.steps == 4 and rows.array.shape == (9, 15)
    np.testing.assert_array_equal(rows.array[:, :5], np.tile(x, (9, 1)))
    np.testing.assert_array_equal(rows.array[2, 5:10], 7.0)
    np.testing.assert_array_equal(rows.array[:, 13], -1.5)
    assert not rows.array[:, [10, 11, 12, 14]].any() and not np.delete(rows.array[:, 5:10], 2, axis=0).any()
    window = rows.window(1, 2)                       # steps 1 and 2: rows 2 .. 6
    assert window.steps == 2
    window.positions[0, 0] = 9.0
    assert rows.array[2, 0] == 9.0
    for shape in ((8, 15), (9, 14), (15,)):
        with pytest.raises(InputShapeError):
            CommandRows(np.zeros(shape))
