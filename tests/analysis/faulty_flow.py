"""flow_node with one corrupted answer, for the co-simulation's fault tests (test_cosim.py starts
it through launch(commands={"flow_node": ...}) in place of aeroharvest-flow).

    python tests/analysis/faulty_flow.py --fault KIND --at N [--seconds S] [--domain-id N] \
        --ros-args --params-file FILE.yaml

The answer to Motion(N, iteration 0) is corrupted: wrong-step (its Loads carry step N + 1),
wrong-iteration (iteration 1), duplicate (sent twice), nan (a NaN load), silent (no answer from
then on, and no silence limit of its own: the structure is the node that times out) or delay
(sent S seconds late, default 1; the run goes on unchanged while S is below the peer timeout).
"""
import copy
import math
import sys
import time
from functools import partial

import numpy as np

from aero_struct.nodes.runtime import ArgumentParser, node_main
from euler_flow.nodes.flow_node import NAME, FlowConfig, FlowNode

FAULTS = ("wrong-step", "wrong-iteration", "duplicate", "nan", "silent", "delay")


class FaultyFlow(FlowNode):
    def __init__(self, fault: str, at: int, seconds: float, cfg: FlowConfig, domain_id: int | None = None,
                 session=None, rt=None):
        super().__init__(cfg, domain_id, session, rt)
        self.fault, self.at, self.seconds = fault, at, seconds
        self.silent = False

    def reply(self, motion, f, iterations: int, update: float, jacobian=()) -> None:
        if (motion.step, motion.iteration) == (self.at, 0):
            if self.fault == "silent":
                self.silent = True
            elif self.fault in ("wrong-step", "wrong-iteration"):
                motion = copy.copy(motion)
                if self.fault == "wrong-step":
                    motion.step += 1
                else:
                    motion.iteration += 1
            elif self.fault == "nan":
                f = np.array(f, dtype=float)
                f[0] = math.nan
            elif self.fault == "duplicate":
                super().reply(motion, f, iterations, update, jacobian)
            elif self.fault == "delay":
                time.sleep(self.seconds)
        if not self.silent:
            super().reply(motion, f, iterations, update, jacobian)

    def silence_limit(self) -> float:
        return math.inf if self.silent else super().silence_limit()


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="faulty_flow", add_help=False)
    ap.add_argument("--fault", choices=FAULTS, required=True)
    ap.add_argument("--at", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=1.0)
    a, rest = ap.parse_known_args(argv)
    if a.at < 1:
        ap.error(f"--at must be a window >= 1, got {a.at}")
    return node_main("faulty_flow", NAME, __doc__, FlowConfig, partial(FaultyFlow, a.fault, a.at, a.seconds), rest)


if __name__ == "__main__":
    sys.exit(main())
