# A design sweep around the paper's prototype for `upu5dof design` (docs/design.md): 3 x 3 x 3 = 27 designs.
#   .venv/bin/upu5dof design docs/design_example.yaml --out design_out/
variables:                       # float parameters of the table (docs/parameters.md), each [min, max]
  geometry.base_side: [0.9, 1.1]         # L (m); the prototype's 1.0
  geometry.platform_side: [0.5, 0.7]     # l (m); 0.6
  limits.leg_max: [1.25, 1.35]           # r_max (m); 1.3
objectives:
  volume: max                    # reachable workspace (m^3), as `upu5dof workspace` reports it
  usable_volume: max             # the part with condition number <= limits.max_condition
  mean_condition: min            # mean unit-free condition number over the workspace
  peak_effort: min               # largest |Fa_i| (N) under the paper's load along the demo trajectory
constraints:
  min_leg_distance: 0.05         # m between the leg axes (--min-leg-distance)
  angle_limit: 1.0472            # rad: each leg within 60 deg of the base normal (--angle-limit)
method: grid                     # or nsga2 (population, generations, seed)
grid: 3
resolution: [0.08, 0.04]         # coarse for the sweep; re-verify the winners at [0.04, 0.02]
