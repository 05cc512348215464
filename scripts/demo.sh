#!/usr/bin/env bash
# Set up .venv/ (if needed) and run the main job: both nodes with the default configuration (msg_config/) and the
# demo target generator, printing a live summary once a second. Stops after DURATION s (default 20) or Ctrl-C;
# extra arguments go to upu5dof_launch (for example --duration 60, or --ros-args -r __ns:=/robot1).
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
exec upu5dof_launch --demo --duration "${DURATION:-20}" "$@"
