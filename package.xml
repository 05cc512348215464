<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>upu5dof_ros</name>
  <version>0.1.0</version>
  <description>Kinematics, statics and ROS 2 nodes for the 2SPS+UPU 5-DoF parallel manipulator (Lu et al., Robotica 2012), with the paper's errata corrected.</description>
  <maintainer email="upu5dof@example.com">upu5dof_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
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
  <!-- toppra has no distribution package: the rosdep pip key (pip install toppra==0.6.10) -->
  <exec_depend>python3-toppra-pip</exec_depend>
  <!-- ruckig: the rosdep pip key (pip install ruckig==0.19.4) -->
  <exec_depend>python3-ruckig-pip</exec_depend>
  <!-- `upu5dof design` (upu5dof_ros.sweep): the rosdep pip keys (pip install dask==2026.8.0 distributed==2026.8.0
       pymoo==0.6.2 tqdm==4.70.1): Dask's tasks and scheduler, NSGA-II, the progress bar -->
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-pymoo-pip</exec_depend>
  <exec_depend>python3-tqdm-pip</exec_depend>
  <!-- mcap, mcap-ros2-support: `upu5dof record` and `upu5dof plot` (rosdep pip keys: pip install mcap==1.6.0
       mcap-ros2-support==0.6.0) -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>pinocchio</test_depend>
  <!-- rosbags: the independent bag reader of test/test_record.py (pip install rosbags==0.11.9) -->
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
