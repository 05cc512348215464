"""The simulated machine without ROS: the integrator and drive model (machine.py) and the controller-style
interpolation of joint trajectories (interpolation.py). nodes/sim_node.py is its ROS shell."""
