"""Time-optimal planning (core.planning, docs/planning.md), measured side by side in one run.

1. Planning time of a 6-waypoint path under velocity, acceleration and effort limits on the accuracy grid
   (GRID_PER_SEGMENT intervals per segment): plan_path (coefficients in one batch) against toppra driven through its
   generic per-point callbacks (toppra.constraint.JointTorqueConstraint for the efforts and for the actuator
   accelerations, our inverse chain per grid point) on the same grid and discretisation. Goal: <= 100 ms, >= 5x.
2. Duration against the naive alternative: the fastest constant path speed that keeps every limit (ends ignored).
3. Duration against 4x the grid points (goal: within 0.2 %).

Run: .venv/bin/python benchmarks/bench_planning.py [--quick]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.actuator_limits import ActuatorLimits  # noqa: E402
from upu5dof_ros.core.planning.coefficients import path_coefficients  # noqa: E402
from upu5dof_ros.core.planning.plan import GRID_PER_SEGMENT, plan_path  # noqa: E402
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse  # noqa: E402

EXAMPLE = ROOT / "msg_config" / "upu5dof_dynamics_example.yaml"
WAYPOINTS = np.array([[0.15, 0.0, 0.2, 0.0, 1.1], [0.25, 0.05, 0.1, 0.05, 1.15], [0.1, -0.1, 0.3, 0.02, 1.12],
                      [0.2, 0.1, 0.25, -0.05, 1.12], [0.3, 0.0, 0.15, 0.0, 1.12], [0.15, 0.05, 0.2, 0.03, 1.1]])
#: Limits under which all three kinds bind along WAYPOINTS with the example mass model and no load.
LIMITS = ActuatorLimits(velocity=[0.2, 0.2, 0.2, 0.5, 0.5], acceleration=[3.0, 3.0, 3.0, 6.0, 6.0],
                        effort=[700.0, 300.0, 700.0, 150.0, 400.0], jerk=[10.0] * 5)


def callback_route(settings, limits: ActuatorLimits, grid: np.ndarray) -> float:
    """The same problem through toppra's generic callbacks, one inverse-chain call per grid point and motion state;
    returns the duration."""
    import toppra
    from toppra.constraint import DiscretizationType, JointTorqueConstraint, LinearConstraint
    geom, mass = settings.geometry, settings.mass
    path = toppra.SplineInterpolator(np.arange(len(WAYPOINTS), dtype=float), WAYPOINTS)   # not-a-knot

    def chain(q, qd, qdd):
        return solve_inverse(geom, q, twist_from_rates(geom, q, qd), accel_from_rates(geom, q, qd, qdd),
                             mass=mass, twist_tolerance=1e-6, accel_tolerance=1e-6)

    class ActuatorVelocity(LinearConstraint):
        """x <= min_j (v_j / |A_j(s)|)^2, A from the chain's actuator rates at s_dot = 1, point by point."""

        def compute_constraint_params(self, p, gridpoints, *args, **kwargs):
            A = np.array([chain(p(s), p(s, 1), np.zeros(5)).velocity for s in gridpoints])
            with np.errstate(divide="ignore"):
                xmax = np.minimum(np.min((limits.array("velocity") / np.abs(A)) ** 2, axis=1),
                                  toppra.constants.MAXX)
            return None, None, None, None, None, None, np.column_stack([np.zeros(len(gridpoints)), xmax])

    def bounds(name):
        lim = limits.array(name)
        return np.column_stack([-lim, lim])
    constraints = [ActuatorVelocity(),
                   JointTorqueConstraint(lambda q, qd, qdd: chain(q, qd, qdd).acceleration, bounds("acceleration"),
                                         np.zeros(5), DiscretizationType.Interpolation),
                   JointTorqueConstraint(lambda q, qd, qdd: chain(q, qd, qdd).efforts[:5], bounds("effort"),
                                         np.zeros(5), DiscretizationType.Interpolation)]
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    ds = np.diff(grid)
    return float(np.sum(2.0 * ds / (sd[:-1] + sd[1:])))


def naive_duration(settings, limits: ActuatorLimits, grid: np.ndarray) -> float:
    """Path length / the fastest constant path speed sd (s_ddot = 0) with |A| sd <= v, |B| sd^2 <= a and
    |b sd^2 + c| <= effort everywhere on the grid (the ends, where it would have to start and stop, ignored)."""
    from upu5dof_ros.core.planning.path import spline_path
    co = path_coefficients(settings.geometry, settings.mass, spline_path(WAYPOINTS), grid)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = min(np.min((limits.array("velocity") / np.abs(co.A)) ** 2),
                np.min(limits.array("acceleration") / np.abs(co.B)))
        b, c, e = co.effort_b[:, :5], co.effort_c[:, :5], limits.array("effort")
        room = np.where(b > 0, (e - c) / b, np.where(b < 0, (-e - c) / b, np.inf))
    return float((len(WAYPOINTS) - 1) / np.sqrt(min(x, np.min(room))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    settings = load_settings(EXAMPLE)
    g, lim, mass = settings.geometry, settings.limits, settings.mass
    repeat = 3 if args.quick else 7
    plan = plan_path(g, lim, LIMITS, mass, WAYPOINTS)
    grid = plan.timing.s
    t_ours = median_time(lambda: plan_path(g, lim, LIMITS, mass, WAYPOINTS), repeat=repeat)
    t_callback = median_time(lambda: callback_route(settings, LIMITS, grid), repeat=1 if args.quick else 3)
    T_callback = callback_route(settings, LIMITS, grid)
    print_table(f"Planning time, 6 waypoints, {len(grid)} grid points (velocity, acceleration, effort)",
                ["route", "ms", "duration (s)"],
                [["plan_path (batch coefficients)", t_ours * 1e3, plan.duration],
                 ["toppra per-point callbacks", t_callback * 1e3, T_callback],
                 ["speed-up", t_callback / t_ours, ""]])
    T_naive = naive_duration(settings, LIMITS, grid)
    fine = plan_path(g, lim, LIMITS, mass, WAYPOINTS, grid_per_segment=4 * GRID_PER_SEGMENT)
    print_table("Durations", ["plan", "duration (s)", "ratio"],
                [["time-optimal (accuracy grid)", plan.duration, 1.0],
                 ["naive constant path speed", T_naive, T_naive / plan.duration],
                 [f"4x grid ({fine.grid_points} points)", fine.duration, fine.duration / plan.duration]])
    write_json("planning", {"grid_points": len(grid), "plan_ms": t_ours * 1e3, "callback_ms": t_callback * 1e3,
                            "speedup": t_callback / t_ours, "duration_s": plan.duration,
                            "callback_duration_s": T_callback, "naive_duration_s": T_naive,
                            "gain": T_naive / plan.duration, "fine_grid_points": fine.grid_points,
                            "fine_duration_s": fine.duration,
                            "grid_change": fine.duration / plan.duration - 1.0})


if __name__ == "__main__":
    main()
