#!/usr/bin/env bash
# Create or reuse .venv, install forcespace, and run the whole test suite:
# every test including the slow physics checks, and every docstring example.
# Extra arguments go to pytest (e.g. -x, -k runner). CI runs exactly this script.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$REPO"
export MPLBACKEND=Agg
set +e
"$VENV/bin/python" -m pytest --timeout=900 --doctest-modules src/forcespace tests "$@"
status=$?
set -e
if [ "$status" -eq 5 ]; then
    echo "forcespace: error: pytest collected no tests" >&2
    exit 1
fi
exit "$status"
