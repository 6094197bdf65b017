#!/usr/bin/env bash
# Run the test suite (sets up the virtual environment on first use).
#   scripts/test.sh [pytest args...]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=venv.sh
. "$here/venv.sh" || exit 1
set -euo pipefail
cd "$OOSSIM_ROOT"
exec python -m pytest -q -p no:cacheprovider "${@:-test}"
