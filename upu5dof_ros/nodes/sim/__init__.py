"""upu5dof_sim: node.py (the simulated machine on the topics a real one uses) and inputs.py (its command messages)."""
