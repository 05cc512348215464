# EXAMPLE mass model for the paper's prototype (Lu et al. 2012): not measured, estimated from plain steel parts
# (density 7850 kg/m^3) of sizes that fit the prototype's geometry. Use it to try inverse dynamics; replace it with
# your machine's CAD or identified values. test_config recomputes every number below from these sizes.
#   platform: equilateral plate, side l = 0.6 m, 20 mm thick: m = 7850 * (sqrt(3)/4 * 0.6^2) * 0.02 = 24.47 kg;
#             CoM 10 mm above o; Ixx = Iyy = m l^2 / 24 + m t^2 / 12, Izz = m l^2 / 12 (triangle about its centroid).
#   leg lower body (cylinder): tube 0.75 m long from A_i, 80 mm outside / 60 mm inside diameter: m = 12.95 kg,
#             CoM 0.375 m from A_i; transverse m (3 (R^2 + r^2) + L^2) / 12, axial m (R^2 + r^2) / 2.
#   leg upper body (piston rod): solid bar 0.6 m long from a_i, 40 mm diameter: m = 5.92 kg, CoM 0.3 m from a_i;
#             transverse m (3 r^2 + L^2) / 12, axial m r^2 / 2.
#   (legs run from 1.0 m to 1.3 m between joint centres: the rod overlaps the cylinder by 0.35 m to 0.05 m.)
# Use: `upu5dof inverse --config msg_config/upu5dof_dynamics_example.yaml ...`, or with the nodes
# `--ros-args --params-file msg_config/upu5dof.yaml --params-file msg_config/upu5dof_dynamics_example.yaml`.
/**:
  ros__parameters:
    dynamics:
      gravity: [0.0, 0.0, -9.81]
      platform:
        mass: 24.474
        com: [0.0, 0.0, 0.01]
        inertia: [0.36792, 0.36792, 0.73422, 0.0, 0.0, 0.0]
      legs:
        lower_mass: 12.947
        lower_com: 0.375
        lower_inertia: [0.61500, 0.016184]
        upper_mass: 5.9188
        upper_com: 0.3
        upper_inertia: [0.17815, 0.0011838]
    # The drives of this light machine (what upu5dof_sim saturates at, and what a plan keeps to): about 25x its
    # own weight in each leg and motor, not the 60 kN-load sizing of the default table (msg_config/upu5dof.yaml).
    limits:
      actuator_effort: [5.0e+3, 5.0e+3, 5.0e+3, 2.0e+3, 2.0e+3]   # N (Fa1 Fa2 Fa3), N m (T_alpha T_lambda)
