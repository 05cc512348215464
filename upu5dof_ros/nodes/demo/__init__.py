"""The demo drivers: targets.py (upu5dof_demo: streamed targets), plan.py (upu5dof_demo_plan: planned paths on the
simulator), machine.py (upu5dof_demo_machine: a CAM program on the simulator), with what they share (sim.py,
sim_start.py: putting the simulator at the start) and the shipped programs (programs.py)."""
