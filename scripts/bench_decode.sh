#!/usr/bin/env bash
# Benchmark bag decoding: synthesise a graph bag (BagWriter, real CDR) and time
# oossim_ros.wire.bag_reader against plain mcap_ros2 on it.
#   scripts/bench_decode.sh [--minutes 10] [--rate 1000] [--keep DIR]
#                           [--mcap-ros2-limit N] [--flush-steps K] [--seed N]
#                           [--bag EXISTING_BAG_DIR]   (time that bag instead)
# Exit status 0 if a 10-minute 1 kHz bag is analysed in under 30 s.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=venv.sh
. "$here/venv.sh" || exit 1
cd "$OOSSIM_ROOT"
exec python -m oossim_ros.tools.bench_decode "$@"
