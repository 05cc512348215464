"""Recording and plotting runs without `ros2 bag` (a PyPI install has none): `upu5dof record` and `upu5dof plot`.

- `rosbag2.py`: what rosbag2 itself stores beside the bytes: complete message definitions (`ros2msg`, from the
  installed .msg files), offered QoS profiles (its YAML), type hashes, a folder's metadata.yaml; no bag library,
  no rclpy.
- `bag.py`: the MCAP writer and readers, of a file or a rosbag2 folder (the only module that imports the bag
  libraries, mcap and mcap-ros2-support).
- `recorder.py`: the rclpy recorder: raw (CDR) subscriptions made as the topics' publishers appear in the graph,
  with per-topic times (subscribed, matched, first message).
- `run.py`: a recorded run read into arrays (commanded and measured actuators, following error, efforts in kN).
- `plots.py`: the figures of a recorded run (matplotlib, Agg).
"""

#: What `upu5dof record` records by default: the nodes' main inputs and outputs (docs/nodes.md; the demo
#: sends its targets as one-point target/trajectory messages), the measured joint_states (the simulator's or the
#: machine's), /clock when a simulator publishes it, and what Foxglove or RViz needs to show the robot in 3D: /tf,
#: the latched /tf_static and robot_description (robot_state_publisher's), and the nodes' markers (the forward
#: node's `markers`, the inverse node's `setpoint/markers` and the simulator's `sim/markers`, as upu5dof_launch
#: remaps them).
DEFAULT_TOPICS = ("/target/pose", "/target/trajectory", "/target/wrench", "/actuator/command", "/actuator/setpoint",
                  "/joint_states", "/platform/pose", "/constraint/wrench", "/diagnostics", "/clock",
                  "/tf", "/tf_static", "/robot_description", "/markers", "/setpoint/markers", "/sim/markers")
#: Topics whose publishers are latched (transient local): subscribed transient local, so that the one message they
#: sent before the recording started is recorded.
LATCHED_TOPICS = ("/tf_static", "/robot_description")
