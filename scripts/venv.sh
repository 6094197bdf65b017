#!/usr/bin/env bash
# Sourced by run_sim.sh / test.sh: creates (first use) and activates the project's
# virtual environment with pinned dependencies, installs the package into it and makes
# the venv an ament prefix (share/ament_index marker, lib/oossim_ros/<executable>).
set -euo pipefail
OOSSIM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${OOSSIM_VENV:-$OOSSIM_ROOT/.venv}"
PY="${OOSSIM_PYTHON:-python3}"
req_hash="$(cat "$OOSSIM_ROOT/requirements.txt" "$OOSSIM_ROOT/constraints.txt" | sha256sum | cut -c1-16)"
if [ ! -f "$VENV/.deps-$req_hash" ]; then
  echo "[venv] setting up $VENV (first use or dependencies changed)" >&2
  "$PY" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check \
      -r "$OOSSIM_ROOT/requirements.txt" -c "$OOSSIM_ROOT/constraints.txt" >&2
  rm -f "$VENV"/.deps-*
  touch "$VENV/.deps-$req_hash"
fi
# shellcheck disable=SC1091
. "$VENV/bin/activate"
src_hash="$(cd "$OOSSIM_ROOT" && cat setup.py setup.cfg package.xml $(find oossim_ros config resource -type f -not -name '*.pyc' | sort) | sha256sum | cut -c1-16)"
if [ ! -f "$VENV/.pkg-$src_hash" ]; then
  echo "[venv] installing oossim_ros into $VENV" >&2
  (cd "$OOSSIM_ROOT" && python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation . >&2)
  rm -rf "$OOSSIM_ROOT/build" "$OOSSIM_ROOT"/*.egg-info
  mkdir -p "$VENV/lib/oossim_ros"
  for exe in ft_sensor satellite_dynamics delay_channel tdpa robot_plant recorder; do
    ln -sf "$VENV/bin/$exe" "$VENV/lib/oossim_ros/$exe"
  done
  rm -f "$VENV"/.pkg-*
  touch "$VENV/.pkg-$src_hash"
fi
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export OOSSIM_ROOT
set +euo pipefail
