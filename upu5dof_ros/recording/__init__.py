"""Recording and plotting runs without `ros2 bag` (a PyPI install has none): `upu5dof record` and `upu5dof plot`.

- `rosbag2.py`: what rosbag2 itself stores beside the bytes: complete message definitions (`ros2msg`, from the
  installed .msg files), offered QoS profiles (its YAML), type hashes; no bag library, no rclpy.
- `bag.py`: the MCAP writer and reader (the only module that imports the bag libraries, mcap and mcap-ros2-support).
- `recorder.py`: the rclpy recorder: raw (CDR) subscriptions, found in the graph and re-checked every second.
- `plots.py`: the figures of a recorded run (matplotlib, Agg).
"""

#: What `upu5dof record` records by default: the nodes' main inputs and outputs (README "ROS interface"; the demo
#: sends its targets as one-point target/trajectory messages), and /clock when a simulator publishes it.
DEFAULT_TOPICS = ("/target/pose", "/target/trajectory", "/target/wrench", "/actuator/command", "/actuator/setpoint",
                  "/joint_states", "/platform/pose", "/constraint/wrench", "/diagnostics", "/clock")
