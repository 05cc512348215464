# Default configuration of upu5dof_ros: the paper's prototype (Lu et al. 2012) in SI units.
# ROS 2 parameter-file format: `--ros-args --params-file msg_config/upu5dof.yaml` for both nodes,
# `upu5dof ... --config msg_config/upu5dof.yaml` for the CLI. test_config checks it equals the built-in defaults.
/**:
  ros__parameters:
    geometry:
      base_side: 1.0        # L (m); E = L / sqrt(3)
      platform_side: 0.6    # l (m); e = l / sqrt(3)
    limits:
      leg_min: 1.0          # r_min (m)
      leg_max: 1.3          # r_max (m)
      alpha: [-0.6, 0.6]    # rad
      beta: [-0.6, 0.6]     # rad
      lambda: [-0.6, 0.6]   # rad
      max_condition: 1000.0 # unit-free condition number of J (docs/parameters.md)
      max_speed: 100.0      # m/s: largest |v| + e |omega| of a target twist (e = platform radius)
      max_acceleration: 1.0e+4  # m/s^2: largest |a| + e |omega_dot| of a target acceleration
      max_wrench: 1.0e+7    # N: largest |F| + |T| / e of a target wrench
      # The drives, r1 r2 r3 then alpha lambda (docs/planning.md "The limits"); 1e6 and up = no limit in practice.
      actuator_velocity: [0.2, 0.2, 0.2, 0.5, 0.5]        # m/s (electric cylinders), rad/s
      actuator_acceleration: [1.0, 1.0, 1.0, 2.0, 2.0]    # m/s^2, rad/s^2
      actuator_effort: [8.0e+5, 8.0e+5, 8.0e+5, 2.0e+5, 5.0e+5]   # N, N m: the demo with the paper's load fits
      actuator_jerk: [10.0, 10.0, 10.0, 20.0, 20.0]       # m/s^3, rad/s^3
      check_clearance: true       # refuse motion closer than min_clearance between two bodies (docs/clearance.md)
      min_clearance: 0.005        # m
      following_error: [0.005, 0.005, 0.005, 0.02, 0.02]  # m, rad: |actuator/setpoint - joint_states| -> ERROR
    bodies:                       # the clearance model's bodies (docs/clearance.md), m; also the URDF's shapes
      cylinder_radius: 0.03       # each SPS leg's cylinder: a capsule from A_i along the leg
      cylinder_length: 0.75
      rod_radius: 0.02            # each SPS leg's rod: a capsule from a_i back along the leg
      rod_length: 0.65
      upu_cylinder_radius: 0.0    # the UPU leg (r2); 0 = as the SPS legs
      upu_cylinder_length: 0.0
      upu_rod_radius: 0.0
      upu_rod_length: 0.0
      platform_thickness: 0.01    # the plates: the joints' triangle, rounded (platform above its joints, base below)
      base_thickness: 0.01
      spindle_radius: 0.04        # a capsule continuing from the tool's end along tool.axis
      spindle_length: 0.04        # m: on the platform (a spindle through it: its length; docs/clearance.md)
    tool:                         # the tool on the platform (platform frame)
      offset: [0.0, 0.0, 0.1]     # m: the tip (TCP), from o
      axis: [0.0, 0.0, -1.0]      # unit: from the tip toward the spindle (APT i, j, k)
      length: 0.05                # m: the cutter, from the tip along the axis
      radius: 0.005               # m
    workpiece:                    # the part frame in the base frame
      position: [0.0, 0.0, 1.2]   # m
      orientation: [1.0, 0.0, 0.0, 0.0]   # x, y, z, w: +z toward the spindle at the upright pose
      size: [0.0, 0.0, 0.0]       # m: the part as a box under z = 0; all zero = no part
    plan:
      rate: 1000.0                # Hz: points per second of a planned trajectory (upu5dof plan, target/path)
    motion:
      online_filter: none         # none | ruckig: streamed set-points through Ruckig within the drives' limits
      rate: 1000.0                # Hz: the online filter's command rate (and a stop's braking set-points)
      input_timeout: 0.0          # s: a target stream that stops this long brings a stop (until ~/reset); 0 = off
      stop_on_following_error: false   # forward node: beyond limits.following_error, publish emergency_stop true
    servo:                        # jogging by target/twist or target/actuator_jog (docs/jogging.md)
      enabled: false
      rate: 100.0                 # Hz: set-points while jogging
      timeout: 0.2                # s: a twist older than this stops the jog (within the acceleration limits)
      slowdown_condition: 200.0   # the jog slows down from this condition number to a stop at limits.max_condition
      clearance_slowdown: 0.05    # m: the jog slows down from this clearance to a stop before limits.min_clearance
    base_frame: base_link
    platform_frame: platform
    joint_names: [r1, r2, r3, alpha, lambda]
    description:
      prefix: ""                  # the URDF's passive joints and inner links (several machines: upu5dof urdf --prefix)
    constraint_policy: reject     # reject | project
    constraint_tolerance: 1.0e-6  # m (pose Xo), m/s (twist), m/s^2 (acceleration)
    input_timeout: 0.5            # s
    home: [0.15, 0.0, 0.2, 0.0, 1.1]   # alpha, beta, lambda (rad), Yo, Zo (m): regular, off the singular slice
    max_branch_jump: 0.2          # unit-free pose distance (rad; m / e)
    marker_rate: 20.0             # Hz, 0 disables the RViz markers
    tf:
      publish: true               # forward node: base_frame -> platform on /tf (false with robot_state_publisher)
    max_trajectory_points: 10000  # largest target/trajectory accepted
    controller:                   # outputs for ros2_control (docs/nodes.md "Driving ros2_control controllers")
      fields: [positions]         # controller/joint_trajectory: any of positions, velocities, accelerations, effort
      time_from_start: 0.02       # s, of a streamed set-point (header stamp 0 = start now)
      commands: positions         # controller/commands (Float64MultiArray): positions | velocities | effort
    dynamics:                     # mass model (docs/dynamics.md); all masses 0 = statics (Eq. 12b)
      gravity: [0.0, 0.0, -9.81]  # m/s^2, base frame
      platform:
        mass: 0.0                 # kg
        com: [0.0, 0.0, 0.0]      # m, platform frame, from o
        inertia: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # kg m^2 about the CoM: Ixx Iyy Izz Ixy Ixz Iyz
      legs:                       # the same for the three legs
        lower_mass: 0.0           # kg, the cylinder, hinged at A_i
        lower_com: 0.0            # m, from A_i along the leg
        lower_inertia: [0.0, 0.0] # kg m^2 about its CoM: transverse, axial
        upper_mass: 0.0           # kg, the piston rod, hinged at a_i
        upper_com: 0.0            # m, from a_i towards A_i
        upper_inertia: [0.0, 0.0] # kg m^2: transverse, axial
    sim:                          # the simulated machine, upu5dof_sim (docs/simulator.md)
      rate: 1000.0                # Hz, fixed-step RK4
      publish_rate: 100.0         # Hz (simulated time): joint_states, /clock, markers
      command_interface: position # position | velocity | effort
      kp: [1.3e+7, 1.3e+7, 1.3e+7, 2.05e+7, 1.8e+6]  # N/m, N m/rad (see docs/simulator.md)
      kd: [8000.0, 8000.0, 8000.0, 1.2e+4, 1200.0]   # N s/m, N m s/rad (RK4-stable at 1 kHz)
      # (the drives saturate at limits.actuator_effort)
      external_wrench: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]        # N, N m at o, until target/wrench arrives
      publish_clock: false        # /clock and stamps in simulated time (read-only); false: the node's clock
      real_time_factor: 1.0       # 0 = as fast as possible
    stiffness:                    # lumped springs (docs/stiffness.md; upu5dof stiffness)
      leg_axial: [1.0e+8, 1.0e+8, 1.0e+8]   # N/m: r1 r2 r3, drive and screw (roller-screw cylinders)
      rotary: [1.0e+7, 1.0e+7]              # N m/rad: the alpha and lambda drives (geared)
      constraint: 2.0e+8                    # N/m: the UPU leg along its constraint force line (Fc's line)
    calibration:                  # the built machine's geometric errors (docs/calibration.md); all zero = nominal
      r1_axis:                    # R1 (alpha motor), nominal Z through A_2
        tilt: [0.0, 0.0]          # rad, rotation vector components about x, y
        shift: [0.0, 0.0]         # m, along x, y
      r2_axis:                    # R2 (passive), nominal X
        tilt: [0.0, 0.0]          # rad, about y, z
        shift: [0.0, 0.0]         # m, along y, z
      prismatic:                  # P (r2), nominal Z
        tilt: [0.0, 0.0]          # rad, about x, y
      r3_axis:                    # R3 (passive), nominal X
        tilt: [0.0, 0.0]          # rad, about y, z
        shift: [0.0, 0.0]         # m, along y, z
      r4_axis:                    # R4 (lambda motor), nominal Y
        tilt: [0.0, 0.0]          # rad, about z, x
        shift: [0.0, 0.0]         # m, along z, x
      base_ball_1: [0.0, 0.0, 0.0]        # m, A_1 moved, base frame
      base_ball_3: [0.0, 0.0, 0.0]
      platform_ball_1: [0.0, 0.0, 0.0]    # m, a_1 moved, platform frame
      platform_ball_3: [0.0, 0.0, 0.0]
      offsets: [0.0, 0.0, 0.0, 0.0, 0.0]  # r1 r2 r3 (m), alpha lambda (rad): joint value = reading + offset
      frame:                      # the measured frame (what a tracker sees) in the platform frame
        position: [0.0, 0.0, 0.0] # m, from o
        rotation: [0.0, 0.0, 0.0] # rad, rotation vector
