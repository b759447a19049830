"""What the benchmark scripts share: the median wall time of repeated calls, and the strip-theory
construction point (plunge, chi 0.2, r 1) as a U* -> CoupledSystem factory."""
import statistics
import time

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer


def timed(fn, repeats):
    """(median wall time over `repeats` calls, the last result)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def strip_case():
    """(section, transducer, aerodynamic model, U* -> CoupledSystem) at the paper's construction point."""
    sec = SectionParams()
    aero = StripTheory(sec)
    tr = Transducer("plunge", 0.2, 1.0)
    return sec, tr, aero, (lambda u: CoupledSystem(sec, tr, aero, u))
