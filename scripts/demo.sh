#!/usr/bin/env bash
# Set up .venv/ (if needed) and run the main job: both nodes with the default configuration (msg_config/) and the
# demo target generator, printing a live summary once a second. Stops after DURATION s (default 20) or Ctrl-C;
# extra arguments go to upu5dof_launch (for example --duration 60, or --ros-args -r __ns:=/robot1).
# DEMO=sim closes the loop through the simulated machine instead (upu5dof_launch --sim: README "Simulator");
# DEMO=plan has the simulated machine execute time-optimal plans along a path (upu5dof_launch --plan: docs/planning.md).
# The venv gets the runtime set only (requirements.txt); scripts/test.sh adds the test set.
set -euo pipefail
UPU5DOF_TEST_DEPS=0
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
case "${DEMO:-kinematics}" in
  sim) exec upu5dof_launch --sim --duration "${DURATION:-20}" "$@" ;;
  plan) exec upu5dof_launch --plan --duration "${DURATION:-20}" "$@" ;;
  kinematics) exec upu5dof_launch --demo --duration "${DURATION:-20}" "$@" ;;
  *) echo "DEMO must be 'kinematics' (default), 'sim' or 'plan', got '${DEMO}'" >&2; exit 2 ;;
esac
