<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>upu5dof_ros</name>
  <version>0.1.0</version>
  <description>Kinematics, statics and ROS 2 nodes for the 2SPS+UPU 5-DoF parallel manipulator (Lu et al., Robotica 2012), with the paper's errata corrected.</description>
  <maintainer email="upu5dof@example.com">upu5dof_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Only keys that rosdistro defines, and of those only the ones rosdep installs without pip: ROS Jazzy packages
       and Python keys that resolve to Ubuntu 24.04 packages (rosdep's pip keys run `sudo pip install`, which
       Ubuntu 24.04 refuses, PEP 668). The rest takes the pip route: pip install -r requirements.txt (toppra, ruckig,
       dask, distributed, pymoo, mcap, mcap-ros2-support), plus -r requirements-test.txt for the tests.
       docs/dependencies.md lists every key and why. -->
  <exec_depend>rclpy</exec_depend>
  <!-- launch/upu5dof.launch.py (ros2 launch): launch and launch_ros, in every ROS install, not on PyPI -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- numba compiles the kernels (without it they run interpreted, UPU5DOF_JIT=0 behaviour) -->
  <exec_depend>python3-numba</exec_depend>
  <!-- the progress bar of `upu5dof design` -->
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <!-- Pinocchio (the inverse-dynamics comparison) and coal (the clearance oracles): ROS Jazzy packages -->
  <test_depend>pinocchio</test_depend>
  <test_depend>coal</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
