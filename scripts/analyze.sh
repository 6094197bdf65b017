#!/usr/bin/env bash
# Analyse bags (oossim-analyze in the project's venv; sets it up on first use).
#   scripts/analyze.sh BAG [BAG ...] [--json FILE] [--plots DIR] [--compare]
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
. "$here/venv.sh" || exit 1
exec oossim-analyze "$@"
