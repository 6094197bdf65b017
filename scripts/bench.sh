#!/usr/bin/env bash
# Performance table of the node graph against the facility's goals.
#   scripts/bench.sh [--duration S]
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
. "$here/venv.sh" || exit 1
exec python -m oossim_ros.tools.bench "$@"
