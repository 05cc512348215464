"""ROS 2 shell: message conversion and validation, the inverse and forward nodes. Math lives in upu5dof_ros.core."""
