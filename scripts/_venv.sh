# Sourced by scripts/demo.sh and scripts/test.sh: create or reuse .venv and install
# forcespace into it (editable, with the test extras). Re-installs only when
# pyproject.toml changed since the last install. scikit-sparse (the fast CHOLMOD
# back-end) is tried only where libsuitesparse-dev is present; qdldl is the fallback.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"

find_python() {
    local candidate
    for candidate in "${PYTHON:-}" python3.11 python3.12 python3 python; do
        [ -n "$candidate" ] || continue
        if command -v "$candidate" >/dev/null 2>&1 &&
            "$candidate" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
            echo "$candidate"
            return 0
        fi
    done
    echo "forcespace: error: Python >= 3.11 is needed (set PYTHON=/path/to/python3.11)" >&2
    return 1
}

if [ ! -x "$VENV/bin/python" ]; then
    PY="$(find_python)"
    echo "forcespace: creating $VENV with $("$PY" --version)" >&2
    "$PY" -m venv "$VENV"
fi

STAMP="$VENV/.forcespace-installed"
WANT="$(cd "$REPO" && sha256sum pyproject.toml | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ] ||
    ! "$VENV/bin/python" -c 'import forcespace' 2>/dev/null; then
    echo "forcespace: installing into $VENV" >&2
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -e "$REPO[test]"
    if [ -f /usr/include/suitesparse/cholmod.h ]; then
        "$VENV/bin/python" -m pip install --quiet "scikit-sparse==0.4.16" ||
            echo "forcespace: warning: scikit-sparse did not build; using qdldl" >&2
    else
        echo "forcespace: libsuitesparse-dev not found; sparse solves use qdldl" >&2
    fi
    echo "$WANT" >"$STAMP"
fi
