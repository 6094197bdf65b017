#!/usr/bin/env bash
# Run one simulation of the OOS-SIM node graph and record it to a bag.
#   scripts/run_sim.sh [--scenario NAME] [--duration S] [--delay-ms MS]
#                      [--pc off|standard|optimal] [--integrator euler|passive|reference]
#                      [--delay-variation-ms MS] [--jitter-ms MS] [--loss P]
#                      [--measurement-delay-ms MS] [--timing lockstep|realtime] [--rate HZ]
#                      [--playout-periods A] [--seed N] [--set node.param=value ...] [--composed]
#                      [--restart-on-failure] [--namespace NS] [--out DIR]
# Starts the six nodes as separate processes on a private ROS_DOMAIN_ID (the executables
# `ros2 run oossim_ros NODE` runs, <prefix>/lib/oossim_ros/NODE, started directly; with
# --composed all of them in one process), waits for the simulated duration, stops them by
# PID and prints a summary; the last line of stdout is the bag directory.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=venv.sh
. "$here/venv.sh" || exit 1
set -euo pipefail

usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
scenario=contact out="" prep_args=() composed=0 restart=0 ns=""
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --composed) composed=1; shift ;;
    --namespace)
      [ $# -ge 2 ] || { echo "run_sim: error: $1 needs a value" >&2; exit 2; }
      prep_args+=("$1" "$2"); ns="${2#/}"; ns="${ns%/}"; shift 2 ;;
    --restart-on-failure) restart=1; shift ;;
    --duration|--delay-ms|--pc|--integrator|--delay-variation-ms|--jitter-ms|--loss|\
    --measurement-delay-ms|--timing|--rate|--playout-periods|--seed|--set)
      [ $# -ge 2 ] || { echo "run_sim: error: $1 needs a value" >&2; exit 2; }
      prep_args+=("$1" "$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "run_sim: error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
if [ -z "$out" ]; then
  out="$OOSSIM_ROOT/runs/$scenario-$(date -u +%Y%m%dT%H%M%SZ)"
fi
if [ -e "$out" ]; then echo "run_sim: error: --out $out already exists" >&2; exit 2; fi
mkdir -p "$(dirname "$out")"
out="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"

work="$(mktemp -d "${TMPDIR:-/tmp}/oossim-run.XXXXXX")"
params="$work/run_parameters.yaml"
python -m oossim_ros.tools.prepare_run --config-dir "$OOSSIM_ROOT/config" \
  --scenario "$scenario" --bag-dir "$out" --output "$params" --nodes-file "$work/nodes" \
  "${prep_args[@]}" || { rm -rf "$work"; exit 2; }
mapfile -t graph_nodes <"$work/nodes"   # recorder, then the loop's (servicer/tdpa: under servicer/)

run_epoch=$(( $(date +%s) - 1 ))   # shared-memory files from here on are this run's
export ROS_DOMAIN_ID="${OOSSIM_DOMAIN_ID:-$(( (RANDOM % 99) + 1 ))}"   # tests use 215-232
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RCUTILS_COLORIZED_OUTPUT=0
mkdir -p "$work/logs"

declare -A pid_of=() failed_rc=() restarts=() cpu_ticks=()
sample_cpu() {  # CPU time (utime + stime, clock ticks) of every running node
  local n f
  for n in "${!pid_of[@]}"; do
    f=$(cut -d' ' -f14,15 "/proc/${pid_of[$n]}/stat" 2>/dev/null) || continue
    cpu_ticks[$n]=$(( ${f% *} + ${f#* } ))
  done
}
# The executable `ros2 run oossim_ros NAME` would start (the first prefix on
# AMENT_PREFIX_PATH that has the package), started directly: a signal to its PID then
# reaches the node itself (`ros2 run` does not pass SIGINT on to its child).
prefix=""
IFS=: read -r -a _prefixes <<< "${AMENT_PREFIX_PATH:-}"
for p in "${_prefixes[@]}"; do
  if [ -e "$p/share/ament_index/resource_index/packages/oossim_ros" ]; then prefix="$p"; break; fi
done
[ -n "$prefix" ] || { echo "run_sim: error: oossim_ros not found on AMENT_PREFIX_PATH" >&2; exit 1; }
start_node() {  # start_node NAME: one node, its own process, log in $work/logs
  local name="$1" exe="${1##*/}" node_ns="${ns:+/$ns}" ns_args=()
  [ "$exe" = "$name" ] || node_ns="$node_ns/${name%/*}"
  [ -z "$node_ns" ] || ns_args=(-r "__ns:=$node_ns")
  "$prefix/lib/oossim_ros/$exe" --ros-args "${ns_args[@]}" --params-file "$params" \
    >>"$work/logs/${name//\//_}.log" 2>&1 &
  pid_of[$name]=$!
}

# stop PIDS...: SIGINT, then SIGTERM after 5 s, SIGKILL after 10 s if still running; a
# node still alive at 5 s first gets SIGUSR1, which writes its threads' stacks to its log
stop_pids() {
  local p t
  for p in "$@"; do kill -INT "$p" 2>/dev/null || true; done
  for t in $(seq 1 100); do
    local alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && return 0
    if [ "$t" = 50 ]; then
      for p in "$@"; do kill -0 "$p" 2>/dev/null && kill -USR1 "$p" 2>/dev/null || true; done
      sleep 0.2
      for p in "$@"; do kill -TERM "$p" 2>/dev/null || true; done
    fi
    sleep 0.1
  done
  for p in "$@"; do
    if kill -0 "$p" 2>/dev/null; then echo "run_sim: pid $p hung; killing" >&2; kill -KILL "$p" 2>/dev/null || true; fi
  done
}

# the plant (or the composed process) ends the run; the others are stopped after it
if [ "$composed" = 1 ] && [ -n "$ns" ] && grep -q / "$work/nodes"; then
  echo "run_sim: error: --composed with --namespace runs the one-robot graph only, not scenario $scenario's servicer side" >&2
  rm -rf "$work"; exit 2
fi
if [ "$composed" = 1 ]; then main_node=composed nodes_first=()
else main_node=robot_plant nodes_first=("${graph_nodes[@]}"); fi
cleanup() {
  trap - INT TERM EXIT
  local pids=() n
  for n in "$main_node" "${nodes_first[@]}"; do
    [ "$n" != recorder ] && [ -n "${pid_of[$n]:-}" ] && pids+=("${pid_of[$n]}")
  done
  [ ${#pids[@]} -gt 0 ] && stop_pids "${pids[@]}"
  [ -n "${pid_of[recorder]:-}" ] && stop_pids "${pid_of[recorder]}"
  return 0
}
on_signal() { echo "run_sim: interrupted; stopping the graph" >&2; cleanup; finish 130; }

status=0
finish() {  # collect exit codes and logs, print the summary and the bag directory
  local code="${1:-0}" n rc
  for n in "${nodes_first[@]}" "$main_node"; do
    [ -n "${pid_of[$n]:-}${failed_rc[$n]:-}" ] || continue
    rc="${failed_rc[$n]:-0}"; [ "$rc" = 0 ] && { wait "${pid_of[$n]}" 2>/dev/null || rc=$?; }
    # 130/143: stopped by our own SIGINT/SIGTERM is a clean stop only with exit code 0
    if [ "$rc" != 0 ]; then echo "run_sim: node $n exited with status $rc (log: $out/logs/${n//\//_}.log)" >&2; code=1; fi
  done
  if [ -d "$out" ]; then
    mkdir -p "$out/logs" && cp "$work"/logs/*.log "$out/logs/" 2>/dev/null || true
    python -m oossim_ros.tools.summary "$out" || code=1
    if [ "${wall_ms:-0}" -gt 0 ]; then   # CPU per node over the run (includes start-up)
      local hz line=""; hz=$(getconf CLK_TCK)
      for n in "${!cpu_ticks[@]}"; do
        line+="$n $(( cpu_ticks[$n] * 100000 / hz / wall_ms ))%  "
      done
      echo "cpu (share of one core over ${wall_ms} ms): $line"
    fi
  else
    echo "run_sim: error: no bag was written" >&2; code=1
  fi
  for n in "${nodes_first[@]}" "$main_node"; do
    [ -f "$work/logs/${n//\//_}.log" ] && grep -h -E "error|Traceback" "$work/logs/${n//\//_}.log" >&2 || true
  done
  rm -rf "$work"
  python -m oossim_ros.ros.middleware.shm_clean --since "$run_epoch" >&2 || true
  echo "$out"
  exit "$code"
}
trap on_signal INT TERM

for n in "${nodes_first[@]}"; do start_node "$n"; done
start_node "$main_node"
# The plant exits by itself after the simulated duration (or with an error).
# A node that dies is reported; the plant's watchdog brings the mock-up to a protective
# stop and the recorder keeps recording. --restart-on-failure starts it again.
t_start=$(date +%s%N)
while kill -0 "${pid_of[$main_node]}" 2>/dev/null; do
  sample_cpu
  for n in "${nodes_first[@]}"; do
    [ -n "${pid_of[$n]:-}" ] || continue
    if ! kill -0 "${pid_of[$n]}" 2>/dev/null; then
      rc=0; wait "${pid_of[$n]}" 2>/dev/null || rc=$?
      echo "run_sim: node $n died during the run (status $rc)" >&2; status=1
      if [ "$restart" = 1 ] && [ "$n" != recorder ]; then
        restarts[$n]=$(( ${restarts[$n]:-0} + 1 ))
        echo "run_sim: restarting $n (restart ${restarts[$n]})" >&2
        start_node "$n"
      else
        failed_rc[$n]=$rc; unset "pid_of[$n]"
      fi
    fi
  done
  sleep 0.2
done
sleep 0.3   # let the last messages reach the recorder
sample_cpu
wall_ms=$(( ($(date +%s%N) - t_start) / 1000000 ))
cleanup
finish "$status"
