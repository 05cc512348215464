#!/usr/bin/env bash
# Set up .venv/ (if needed) and run the main job: the offline CLI on the paper's example pose and load.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
echo "== upu5dof inverse: the errata's reference pose with the paper's example load (SI) =="
upu5dof inverse --q 0.31 -0.22 0.27 0.08 1.12 --wrench -20000 30000 60000 -300 -300 1000
echo
echo "== upu5dof forward: every assembly mode for the home pose's actuator values =="
upu5dof forward --actuators 1.0572171717 1.1253464810 1.2058314370 0.15 0.2
