#!/usr/bin/env bash
# Create or reuse .venv, install forcespace, and run its built-in demo study
# (forcespace demo: a small grid through every stage that exists, with progress).
# Extra arguments go to `forcespace demo`.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
exec "$VENV/bin/forcespace" demo "$@"
