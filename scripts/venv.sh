# Sourced by the other scripts: create or reuse .venv/ at the repository root, install what the project needs,
# and set the DDS isolation every run here must have. Python 3.10+ and git are all a fresh machine needs.
# What it installs: the runtime set (requirements.txt) always; the test set (requirements-test.txt) as well when
# UPU5DOF_TEST_DEPS=1 (scripts/test.sh sets it). Each set has its own stamp in .venv/, so a venv made by the demo
# is later topped up with the test set alone (docs/dependencies.md).
# Strict while it sets up; the caller's shell options are restored at the end (sourced from an interactive shell,
# a later failing command must not end that shell). The scripts that source it set -euo pipefail themselves.
# errexit is read from $- in this shell: a command substitution runs without it, so restoring what one reports would
# turn -e off in the scripts that set it (and let a failing test step pass).
_UPU5DOF_SHELL_OPTS="$(shopt -po nounset pipefail || true)"
case $- in
  *e*) _UPU5DOF_SHELL_OPTS+=$'\nset -o errexit' ;;
  *) _UPU5DOF_SHELL_OPTS+=$'\nset +o errexit' ;;
esac
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV" >&2
  "$PY" -m venv "$VENV"
fi
STAMP="$VENV/.requirements.sha"
WANT="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$WANT" ]; then
  echo "[setup] installing the runtime set, requirements.txt (about a minute the first time)" >&2
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.txt"
  echo "$WANT" > "$STAMP"
fi
# The test set goes to pip together with the runtime set (already installed: pip only checks it), so that no test
# package can move a runtime pin; its stamp covers both files.
if [ "${UPU5DOF_TEST_DEPS:-0}" = 1 ]; then
  TEST_STAMP="$VENV/.requirements-test.sha"
  TEST_WANT="$(cat "$ROOT/requirements.txt" "$ROOT/requirements-test.txt" | sha256sum | cut -d' ' -f1)"
  if [ "$(cat "$TEST_STAMP" 2>/dev/null || true)" != "$TEST_WANT" ]; then
    echo "[setup] installing the test set, requirements-test.txt (about a minute more the first time)" >&2
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.txt" \
      -r "$ROOT/requirements-test.txt"
    echo "$TEST_WANT" > "$TEST_STAMP"
  fi
fi
# The package itself, non-editable (an editable install drops data_files: see docs/dependencies.md), reinstalled
# only when its files changed; then its kernels are compiled once into the installed copy's numba cache (how long:
# docs/dynamics.md "Compiled kernels, and the same code without a compiler"), so that the first node start is not
# the one that pays for it.
PKG_WANT="$(cd "$ROOT" && cat setup.py setup.cfg package.xml requirements.txt requirements-test.txt \
  $(find upu5dof_ros msg_config resource -type f -not -path '*/__pycache__/*' | sort) | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$VENV/.package.sha" 2>/dev/null || true)" != "$PKG_WANT" ]; then
  echo "[setup] installing upu5dof_ros and compiling its kernels (about a minute, two on a busy machine)" >&2
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation "$ROOT" >/dev/null
  (cd "$VENV" && "$VENV/bin/python" -m upu5dof_ros.warm >/dev/null)
  echo "$PKG_WANT" > "$VENV/.package.sha"
fi
export PATH="$VENV/bin:$PATH"
# DDS isolation: discovery stays on loopback; a domain id of our own unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 90) + 5 ))}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d -t upu5dof-roslog-XXXXXX)}"
eval "$_UPU5DOF_SHELL_OPTS"
unset _UPU5DOF_SHELL_OPTS
