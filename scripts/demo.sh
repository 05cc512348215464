#!/usr/bin/env bash
# Set up .venv/ (if needed) and run the main job: both nodes with the default configuration (msg_config/) and the
# demo target generator, printing a live summary once a second. Stops after DURATION s (default 20) or Ctrl-C;
# extra arguments go to upu5dof_launch (for example --duration 60, or --ros-args -r __ns:=/robot1).
# DEMO=sim closes the loop through the simulated machine instead (upu5dof_launch --sim: docs/simulator.md);
# DEMO=plan has the simulated machine execute time-optimal plans along a path (upu5dof_launch --plan: docs/planning.md).
# DEMO=machining has it run a CAM program, PROGRAM (default cone_frustum; a file, or freeform_finish), and stops
# when it is done (upu5dof_launch --machine: docs/machining.md "In the simulator"; DURATION, if set, caps it).
# The venv gets the runtime set only (requirements.txt); scripts/test.sh adds the test set.
set -euo pipefail
UPU5DOF_TEST_DEPS=0
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
case "${DEMO:-kinematics}" in
  sim) exec upu5dof_launch --sim --duration "${DURATION:-20}" "$@" ;;
  plan) exec upu5dof_launch --plan --duration "${DURATION:-20}" "$@" ;;
  machining) exec upu5dof_launch --machine "${PROGRAM:-cone_frustum}" ${DURATION:+--duration "$DURATION"} "$@" ;;
  kinematics) exec upu5dof_launch --demo --duration "${DURATION:-20}" "$@" ;;
  *) echo "DEMO must be 'kinematics' (default), 'sim', 'plan' or 'machining', got '${DEMO}'" >&2; exit 2 ;;
esac
