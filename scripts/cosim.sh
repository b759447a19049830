#!/usr/bin/env bash
# Thin launcher of the distributed co-simulation: structure_node, flow_node and the recorder as
# separate processes.  All arguments go to `aeroharvest cosim` (see README), e.g.
#   ./scripts/cosim.sh --ustar 7.0 --mount plunge --chi 0.2 --r 1.0 --bag results/run1
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup_venv.sh"
unset RMW_IMPLEMENTATION
exec "$ROOT/.venv/bin/aeroharvest" cosim "$@"
