"""Kinematic calibration of a built machine (docs/calibration.md): the error model (`parameters`), the
calibrated kinematics (`model`, on kernels.calibrated), identification from measured poses (`identify`) and the
choice of poses to measure (`suggest`). No ROS."""
