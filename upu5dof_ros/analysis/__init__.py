"""Design analysis without ROS: reachable and usable workspace, singularity maps, figures and a report."""
