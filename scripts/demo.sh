#!/usr/bin/env bash
# The main job: the distributed co-simulation at the paper's construction point (strip theory,
# U* = 7.0, plunge mounting, chi = 0.2, r = 1.0, 3000 tau, implicit coupling by interface Newton) with the
# live twin: structure_node, flow_node, rom_node (the reduced model, free) and the recorder as
# separate ROS 2 processes, recorded to MCAP in results/demo_cosim/bag.  Then, from the recording
# alone, the report (cycle, power, coupling; results/demo_cosim/report.png) and the twin against
# the full model (results/demo_cosim/compare.png: the twin beside the full model).
# Sets up .venv first when it is missing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup_venv.sh"
cd "$ROOT"
unset RMW_IMPLEMENTATION
export MPLBACKEND=Agg
RUN=results/demo_cosim
rm -rf "$RUN"
.venv/bin/aeroharvest cosim --aero strip --ustar 7.0 --mount plunge --chi 0.2 --r 1.0 --t-end 3000 \
    --coupling implicit --accel newton --twin free --bag "$RUN"
echo
.venv/bin/aeroharvest report "$RUN"
echo
.venv/bin/aeroharvest compare "$RUN"
