#!/usr/bin/env bash
# Create or update the project virtual environment at <repo>/.venv.
#
# - Interpreter: $AEROHARVEST_PYTHON if set, else the first of python3.11, python3.12, python3.13
#   that actually runs and reports that version (pyenv shims for versions that are not active fail).
#   The ROS 2 kilted wheels exist for cp311-cp313 only.
# - Installs the pinned requirements.txt, then the two ament_python packages from ros_ws/src as
#   editable installs (setuptools "compat" mode: a .pth with the package source dirs; new modules
#   are picked up without reinstalling).
# - The stamp .venv/.aeroharvest-stamp holds the sha256 of requirements.txt + both setup.py files
#   (plus the repo path and interpreter version, since the venv hard-codes both). When the stamp
#   matches, this script does nothing and returns immediately.
# Works from any cwd. Needs only the chosen python and PyPI.
set -euo pipefail
unset RMW_IMPLEMENTATION

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
STAMP="$VENV/.aeroharvest-stamp"
SETUPS=(ros_ws/src/aero_struct/setup.py ros_ws/src/analysis/setup.py)

pick_python() {
    local c
    if [[ -n "${AEROHARVEST_PYTHON:-}" ]]; then
        echo "$AEROHARVEST_PYTHON"; return 0
    fi
    for c in python3.11 python3.12 python3.13; do
        if command -v "$c" >/dev/null 2>&1 && \
           "$c" -c "import sys; sys.exit(0 if sys.version_info[:2] == (3, ${c#python3.}) else 1)" >/dev/null 2>&1; then
            echo "$c"; return 0
        fi
    done
    return 1
}

compute_stamp() {  # $1: python version string (X.Y)
    { cat requirements.txt "${SETUPS[@]}"; printf 'root=%s\npython=%s\n' "$ROOT" "$1"; } \
        | sha256sum | cut -d' ' -f1
}

# Fast path: venv present and current (no interpreter start needed).
if [[ -x "$VENV/bin/python" && -f "$STAMP" ]]; then
    read -r stamp_py stamp_sum < "$STAMP" || true
    if [[ -n "${stamp_py:-}" && "$(compute_stamp "$stamp_py")" == "${stamp_sum:-}" ]]; then
        exit 0
    fi
fi

start=$(date +%s)
PY="$(pick_python)" || { echo "setup_venv: need python3.11, 3.12 or 3.13 on PATH (or set AEROHARVEST_PYTHON)" >&2; exit 1; }
PYVER="$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
echo "setting up .venv with $PY ($("$PY" -c 'import sys; print(sys.executable)'), Python $PYVER) ..."

# Recreate when the existing venv is missing, broken or made by another Python version.
if [[ -x "$VENV/bin/python" ]] && \
   [[ "$("$VENV/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)" == "$PYVER" ]]; then
    echo "  updating existing .venv"
else
    rm -rf "$VENV"
    "$PY" -m venv "$VENV"
fi
rm -f "$STAMP"

# pip, with one harmless machine-specific warning dropped from stderr (a pip.conf listing local
# index/find-links folders that do not exist); pip's exit status is kept (pipefail).
pip_q() {
    { "$VENV/bin/python" -m pip --disable-pip-version-check -q "$@" 2>&1 1>&3 \
        | { grep -vE "^WARNING: Location '[^']*' is ignored: it is neither a file nor a directory\.$" >&2 || true; }
    } 3>&1
}

pip_q install -r requirements.txt
pip_q install --no-deps --no-build-isolation \
    --config-settings editable_mode=compat \
    -e ros_ws/src/aero_struct -e ros_ws/src/analysis

printf '%s %s\n' "$PYVER" "$(compute_stamp "$PYVER")" > "$STAMP"
echo "done in $(( $(date +%s) - start )) s"
