# ros2_control set-up for the 2SPS+UPU (README "ros2_control"): controller_manager, joint_state_broadcaster and a
# joint_trajectory_controller on the five drives r1 r2 r3 (m) alpha lambda (rad), for the URDF of
# `upu5dof urdf --ros2-control mock|topic` (position and velocity command interfaces; position, velocity, effort
# states). Joint names must equal the nodes' joint_names (prefix them all for a prefixed machine).
controller_manager:
  ros__parameters:
    update_rate: 1000                  # Hz: the drives' servo period (matches the simulator's sim.rate default)
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController

joint_trajectory_controller:
  ros__parameters:
    joints: [r1, r2, r3, alpha, lambda]
    command_interfaces: [position]     # the URDF also offers velocity: see the velocity variant below
    state_interfaces: [position, velocity]
    # upu5dof_inverse streams one-point set-points (stamp 0, time_from_start = controller.time_from_start) that are
    # still moving: JTC's default refuses a last point with non-zero velocity when velocities are sent.
    allow_nonzero_velocity_at_trajectory_end: true
    open_loop_control: false
    interpolation_method: splines
    state_publish_rate: 100.0
    action_monitor_rate: 20.0
    constraints:
      stopped_velocity_tolerance: 0.01  # m/s, rad/s
      goal_time: 0.0                    # s: no limit on reaching the last point
    # Velocity command interface instead (a drive in speed mode): command_interfaces: [velocity] and
    #   gains: {r1: {p: 50.0, i: 0.0, d: 0.0, ff_velocity_scale: 1.0}, r2: ..., lambda: ...}
    # ff_velocity_scale: 1.0 feeds the trajectory's velocity forward (upu5dof_inverse sends it with
    # controller.fields: [positions, velocities]); without it JTC commands only p * (position error).
