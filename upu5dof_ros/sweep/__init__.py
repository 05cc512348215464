"""`upu5dof design`: sweeps over the machine's dimensions, each design evaluated as a Dask task (docs/design.md).

One file per purpose:
  spec.py      SPEC.yaml: reading and validation (DesignSpec), the task poses read in the client
  evaluate.py  one design: a pure function of parameter values -> objectives, status, reason, seconds
  search.py    the designs to evaluate: the grid, or NSGA-II (pymoo) asked and told one generation at a time
  split.py     the same design as a plan of tasks: a head, then its workspace as one task or as slabs
  schedule.py  which designs are split into slabs, and into how many (the tail rule)
  runner.py    Dask: a LocalCluster (default) or a scheduler by address; tasks streamed back as they finish
  results.py   DIR/designs.csv streamed row by row, read back on --resume (a cut last line is dropped)
  pareto.py    the non-dominated feasible designs
  plots.py     DIR/pareto.png with the paper's prototype marked
  driver.py    the whole sweep: directory checks, cluster, search, files, the JSON summary

Nothing here is imported by the nodes; dask, distributed and pymoo are imported only when a sweep runs.
"""
