"""The ROS 2 shell, a folder per node (inverse/, forward/, sim/, demo/) and common/ for what they share. Math lives
in upu5dof_ros.core."""
