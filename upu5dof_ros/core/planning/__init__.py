"""Time-optimal motion along a path in pose parameters q, within every actuator's velocity, acceleration and
effort (TOPP-RA, Pham & Pham 2018; docs/planning.md). No ROS.

    from upu5dof_ros.core.planning.plan import plan_path

The modules: `path` (the cubic spline in q), `checks` (stroke, angles, conditioning along the whole path),
`coefficients` (the constraint rows over the grid, in one batch), `solver` (our wrapper over toppra), `retime`
(toppra's result re-timed with s_ddot linear per interval, so that the limits are reached between grid points),
`sampling` (s(t) and the samples at a rate) and `plan` (plan_path). Importing this package loads none of them: scipy and
toppra are imported only by the planner itself.
"""
