#!/usr/bin/env bash
# Republish a recording with /clock in sim time: ./scripts/replay.sh DIR [--rate R] [--topics T ...]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup_venv.sh"
unset RMW_IMPLEMENTATION
exec "$ROOT/.venv/bin/aeroharvest" replay "$@"
