#!/usr/bin/env bash
# Structural Deformation Ratio experiment: run the graph with the sdr scenario, print the
# SDR table (per axis and pulse duration, deformation ellipsoids) and write the plots.
#   scripts/sdr.sh [--delay-ms MS] [--rate HZ] [--set node.param=value ...] [--out DIR]
#                  [--settle-steps N] [--plots DIR] [--json FILE]
#   scripts/sdr.sh --bag DIR [--plots DIR]      (analyse a recorded run)
#   scripts/sdr.sh --print-schedule             (the push lines of config/sdr.yaml)
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
. "$here/venv.sh" || exit 1
exec python -m oossim_ros.tools.sdr_experiment "$@"
