# An example path for `upu5dof plan` (docs/planning.md): q = [alpha, beta, lambda, Yo, Zo] (rad, m) per waypoint.
waypoints:
  - [0.15, 0.0, 0.2, 0.0, 1.1]
  - [0.25, 0.05, 0.1, 0.05, 1.15]
  - [0.1, -0.1, 0.3, 0.02, 1.12]
  - [0.2, 0.1, 0.25, -0.05, 1.12]
  - [0.3, 0.0, 0.15, 0.0, 1.12]
  - [0.15, 0.05, 0.2, 0.03, 1.1]
wrench: [-20000.0, 30000.0, 60000.0, -300.0, -300.0, 1000.0]   # the paper's load at o (N, N m)
