"""The `aeroharvest` command line.

  aeroharvest flutter  the linear flutter boundary (strip theory or the Euler flow model)
  aeroharvest modes    the eigenvalues of the coupled Jacobian with their mechanism
  aeroharvest lco      march the full or the reduced model onto its limit cycle and measure it
  aeroharvest rom      build the reduced model: its modes, tensors and first-harmonic cycle
  aeroharvest project  project the full model's cycle onto a basis (what it can represent)
  aeroharvest cosim    the distributed co-simulation over ROS 2, recorded (with the live twin)
  aeroharvest status   where a co-simulation stands (progress, expected end, processes)
  aeroharvest stop     end a running co-simulation cleanly
  aeroharvest report   the limit cycle, power and coupling statistics from a recording
  aeroharvest compare  the twin against the full model from a recording
  aeroharvest replay   republish a recording with /clock in sim time
  aeroharvest repair   a finalised copy of a recording whose recorder was killed
  aeroharvest sweep    a campaign: every case of a SPEC, cached, on a local process pool or Dask
  aeroharvest powermap the mean power over the coupling-resistance plane (the paper's Figure B)
  aeroharvest reproduce every table and figure of the paper's results, as campaigns
  aeroharvest study    the strip-theory study at the construction point

parser.py holds the options, case.py turns them into a case (the one place a model is chosen),
model_commands.py and run_commands.py hold one function per command, output.py the text tables.
Bad input exits with code 2 and one line on stderr; a march that fails exits 1.  Tables and JSON
go to stdout, progress lines to stderr.
"""
from __future__ import annotations

import sys

from aero_struct import InputError
from aero_struct.integrate import MarchError

from .model_commands import (
    cmd_bifurcation,
    cmd_flutter,
    cmd_flutter_test,
    cmd_lco,
    cmd_modes,
    cmd_powermap,
    cmd_project,
    cmd_reproduce,
    cmd_rom,
    cmd_study,
    cmd_sweep,
)
from .parser import build_parser
from .run_commands import cmd_compare, cmd_cosim, cmd_identify, cmd_repair, cmd_replay, cmd_report, cmd_status, cmd_stop

COMMANDS = {"flutter": cmd_flutter, "lco": cmd_lco, "modes": cmd_modes, "rom": cmd_rom, "project": cmd_project,
            "cosim": cmd_cosim, "compare": cmd_compare, "report": cmd_report, "replay": cmd_replay,
            "repair": cmd_repair, "study": cmd_study, "status": cmd_status, "stop": cmd_stop, "sweep": cmd_sweep,
            "powermap": cmd_powermap, "reproduce": cmd_reproduce, "identify": cmd_identify,
            "flutter-test": cmd_flutter_test, "bifurcation": cmd_bifurcation}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except InputError as err:
        print(f"aeroharvest: error: {err}", file=sys.stderr)
        return 2
    except MarchError as err:
        print(f"aeroharvest: march failed: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("aeroharvest: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
