#!/usr/bin/env bash
# The main job: the strip-theory study at the paper's construction point (U* = 7.0, chi = 0.2, r = 1.0):
# the flutter boundary for each mounting and the plunge-mounted limit cycle, printed as a table,
# with a PNG of the response in results/.  Sets up .venv first when it is missing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup_venv.sh"
cd "$ROOT"
unset RMW_IMPLEMENTATION
export MPLBACKEND=Agg
exec "$ROOT/.venv/bin/aeroharvest" study --ustar 7.0 --chi 0.2 --r 1.0 --out results "$@"
