"""upu5dof_forward: node.py (joint states -> the platform pose, twist and accelerations, modes), tracking.py (the
assembly-mode tracker), following.py (the following-error watch)."""
