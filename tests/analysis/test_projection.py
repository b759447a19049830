"""The projection study (paper section 4.7, analysis.runs.project_cycle) on the flow model, 16x6."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, Transducer
from analysis.runs import project_cycle, run_lco
from euler_flow import EulerFlow
from euler_flow.march import march
from harvester_rom import build_rom, outputs, project_history

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)


def test_projection_recorded_during_the_march_equals_projecting_every_state():
    """project_cycle keeps only the coordinates W (x - x_e) of each level of the flow march; they
    give what projecting the whole recorded state history gives (on 16x6 the flutter pair is still
    stable at U* = 7: the response decays, which is enough to compare the two paths; the default
    far field, the wake, with the flutter pair alone: on 16x6 the forced pair is refused)."""
    flow = EulerFlow(SEC, mach=0.10, mesh="16x6")
    system_at = lambda u: CoupledSystem(SEC, TR, flow, u)  # noqa: E731
    rom = build_rom(system_at, 7.0, basis="pairs:1")
    s = system_at(7.0)
    whole = march(s, 0.2, 750, record=lambda x: x.copy())
    run = run_lco(s, "bdf2", 0.2, 150.0, 75.0, extra=rom.basis.coordinates)
    assert np.array_equal(run.t, whole.t)
    full = project_history(s, rom.basis, whole.t, whole.y)
    on_the_fly = outputs(s, run.t, run.extra, rom.basis)
    assert np.abs(on_the_fly.q - full.q).max() <= 1e-12 * np.abs(full.q).max()
    assert np.abs(on_the_fly.v - full.v).max() <= 1e-12 * np.abs(full.v).max()
    out = project_cycle(rom, 0.2, 150.0, 75.0)
    assert out["fom"]["alpha"] == pytest.approx(run.measure.alpha, rel=1e-12)
