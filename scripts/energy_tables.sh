#!/usr/bin/env bash
# Print the README's energy tables from real runs of the graph.
#   scripts/energy_tables.sh [--out-dir DIR] [--delays 0,5,10,20,50] [--modes off,standard,optimal]
#                            [--periods-ms 1,4,10] [--duration S] [--set node.param=value ...]
#   (an empty list skips a table)
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
. "$here/venv.sh" || exit 1
args=("$@")
case " $* " in *" --out-dir "*) ;; *) args+=(--out-dir "$OOSSIM_ROOT/runs/energy-tables-$(date -u +%Y%m%dT%H%M%SZ)") ;; esac
exec python -m oossim_ros.tools.energy_tables "${args[@]}"
