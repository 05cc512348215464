"""The simulated machine without ROS: its state and integrator (machine.py, over core.simulation), what the drives
are told (drive.py: the direct command of sim.command_interface or a trajectory plan, as command rows) and the
controller-style interpolation of joint trajectories (interpolation.py). nodes/sim/node.py is its ROS shell."""
