"""5-axis machining: CAM programs (program.py) and, on top of core.tool_kinematics, their tool paths."""
