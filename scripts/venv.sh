#!/usr/bin/env bash
# Sourced by run_sim.sh / test.sh: creates (first use) and activates the project's
# virtual environment with pinned dependencies, builds the message package
# interfaces/oossim_interfaces into it (scripts/build_interfaces.sh), installs the package
# into it and makes the venv an ament prefix (share/ament_index marker,
# lib/oossim_ros/<executable>). Returns non-zero if any step fails (callers stop there).
OOSSIM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export OOSSIM_ROOT
_oossim_venv_setup() {
  local venv="${OOSSIM_VENV:-$OOSSIM_ROOT/.venv}" py="${OOSSIM_PYTHON:-python3}" h exe
  # one setup at a time (parallel runs share the venv)
  mkdir -p "$(dirname "$venv")" && exec 9>"$venv.lock" && flock 9 || return 1
  h="$(cat "$OOSSIM_ROOT/requirements.txt" "$OOSSIM_ROOT/constraints.txt" | sha256sum | cut -c1-16)"
  if [ ! -f "$venv/.deps-$h" ]; then
    echo "[venv] setting up $venv (first use or dependencies changed)" >&2
    "$py" -m venv "$venv" || return 1
    "$venv/bin/python" -m pip install -q --disable-pip-version-check \
      -r "$OOSSIM_ROOT/requirements.txt" -c "$OOSSIM_ROOT/constraints.txt" >&2 || return 1
    rm -f "$venv"/.deps-* "$venv"/.iface-* "$venv"/.pkg-* && touch "$venv/.deps-$h" || return 1
  fi
  # shellcheck disable=SC1091
  . "$venv/bin/activate" || return 1
  # (re)built after every pip install (.iface-* removed above) and when its sources change
  h="$(cd "$OOSSIM_ROOT" && { find interfaces -type f | sort; cat scripts/build_interfaces.sh \
       scripts/fix_ros_cmake_paths.py $(find interfaces -type f | sort); } | sha256sum | cut -c1-16)"
  if [ ! -f "$venv/.iface-$h" ] || [ ! -f "$venv/share/oossim_interfaces/install_manifest.txt" ]; then
    echo "[venv] building oossim_interfaces into $venv" >&2
    rm -f "$venv"/.iface-*
    bash "$OOSSIM_ROOT/scripts/build_interfaces.sh" "$venv" || return 1
    touch "$venv/.iface-$h" || return 1
  fi
  h="$(cd "$OOSSIM_ROOT" && cat setup.py setup.cfg package.xml \
       $(find oossim_ros config launch resource -type f -not -name '*.pyc' | sort) | sha256sum | cut -c1-16)"
  if [ ! -f "$venv/.pkg-$h" ]; then
    echo "[venv] installing oossim_ros into $venv" >&2
    (cd "$OOSSIM_ROOT" && python -m pip install -q --disable-pip-version-check --no-deps \
        --no-build-isolation . >&2) || return 1
    rm -rf "$OOSSIM_ROOT/build" "$OOSSIM_ROOT"/*.egg-info
    mkdir -p "$venv/lib/oossim_ros" || return 1
    for exe in ft_sensor satellite_dynamics delay_channel tdpa robot_plant recorder servicer_arm \
        composed analyze prepare_run shm_clean; do
      [ -x "$venv/bin/$exe" ] || { echo "[venv] $exe was not installed" >&2; return 1; }
      ln -sf "$venv/bin/$exe" "$venv/lib/oossim_ros/$exe" || return 1
    done
    rm -f "$venv"/.pkg-* && touch "$venv/.pkg-$h" || return 1
  fi
  export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  exec 9>&-
}
_oossim_venv_setup || { echo "[venv] setup failed" >&2; return 1 2>/dev/null || exit 1; }
