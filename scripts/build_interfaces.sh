#!/usr/bin/env bash
# Builds interfaces/oossim_interfaces (rosidl_generate_interfaces, with the ROS 2 wheels'
# CMake packages in the venv) and installs it into the venv prefix itself:
#   scripts/build_interfaces.sh VENV
# Run by scripts/venv.sh when the interface sources change. Into the venv, the package is
# found with nothing set by hand: share/ is on AMENT_PREFIX_PATH (venv.sh), the Python
# package lands in the venv's site-packages, and its libraries in VENV/lib, which the
# wheels' ros_wheels_bootstrapper.pth puts on LD_LIBRARY_PATH of every venv interpreter
# (as it does for the wheels' own message libraries, which have no RPATH either).
# Builds in a temporary directory, quiet; on failure prints the log's tail, keeps the
# whole log at VENV/oossim_interfaces-build.log and exits non-zero.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(cd "${1:?usage: build_interfaces.sh VENV}" && pwd)"
src="$root/interfaces/oossim_interfaces"
py="$venv/bin/python"
pkg=oossim_interfaces
keep_log="$venv/$pkg-build.log"

for tool in cmake make cc c++; do
  command -v "$tool" >/dev/null 2>&1 || {
    echo "[venv] building $pkg needs '$tool' (cmake, make and a C/C++ compiler)" >&2; exit 1; }
done
# the wheels' CMake exports name their build machine's Python include dir: CMake refuses
# to generate until they name this interpreter's (idempotent; pip reinstalls undo it)
"$py" "$root/scripts/fix_ros_cmake_paths.py" "$venv"
site="$("$py" -c 'import sysconfig; print(sysconfig.get_path("platlib"))')"

work="$(mktemp -d "${TMPDIR:-/tmp}/oossim-iface.XXXXXX")"
trap 'rm -rf "$work"' EXIT
log="$work/build.log"
fail() {  # fail STEP: log tail, kept log, clear message
  echo "[venv] building $pkg failed at: $1. Last lines of the log:" >&2
  tail -n 40 "$log" | sed 's/^/  | /' >&2
  cp "$log" "$keep_log" 2>/dev/null && echo "[venv] full log: $keep_log" >&2
  exit 1
}

# the previous install goes first, so that a removed or renamed .msg leaves nothing behind
manifest="$venv/share/$pkg/install_manifest.txt"
if [ -f "$manifest" ]; then
  while IFS= read -r f; do
    case "$f" in "$venv"/*) rm -f "$f" ;; esac
  done <"$manifest"
fi
rm -rf "$venv/share/$pkg" "$venv/include/$pkg" "$site/$pkg" "$site/$pkg"-*.egg-info \
       "$venv"/lib/lib"$pkg"__*.so "$keep_log"

# Only the venv: the wheels' packages, whatever ROS the calling shell may have sourced.
export CMAKE_PREFIX_PATH="$venv" AMENT_PREFIX_PATH="$venv"
unset PYTHONPATH COLCON_PREFIX_PATH
t0=$(date +%s%N)
# RUNPATH VENV/lib on every installed library and extension: they find each other even in
# a process whose LD_LIBRARY_PATH was set by another venv (a `ros2` CLI of its own runs a
# node with the CLI's environment)
{ cmake -S "$src" -B "$work/build" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DCMAKE_INSTALL_RPATH="$venv/lib" \
    -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release; } \
  >"$log" 2>&1 || fail "cmake configure"
make -C "$work/build" -j2 >>"$log" 2>&1 || fail "make"
make -C "$work/build" install >>"$log" 2>&1 || fail "make install"
cp "$work/build/install_manifest.txt" "$manifest"
"$py" - >>"$log" 2>&1 <<'EOF' || fail "loading $pkg's type support from the venv"
import inspect
import oossim_interfaces.msg as msg
types = [c for c in vars(msg).values() if inspect.isclass(c)]
for c in types:
    type(c).__import_type_support__()   # loads the C extension and the libraries it links
    assert type(c)._TYPE_SUPPORT is not None, c
print('type support loaded:', ', '.join(c.__name__ for c in types))
EOF
echo "[venv] built $pkg in $(( ($(date +%s%N) - t0) / 1000000 )) ms" >&2
