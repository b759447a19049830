"""The twin without ROS: window by window it is the reduced march; assimilation tracks."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.integrate import march_bdf2
from harvester_rom import build_rom
from harvester_rom.twin import Twin

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)
AERO = StripTheory(SEC)
AT = lambda u: CoupledSystem(SEC, TR, AERO, u)  # noqa: E731
N = 2000  # 400 tau


@pytest.fixture(scope="module")
def fom():
    s = AT(7.0)
    res = march_bdf2(s.F, s.jacobian, s.initial_state(), 0.2, N)
    return res.t, res.y[:, s.structure_indices()]


def drive(twin, fom):
    t, S = fom
    out = [twin.start(t[0], S[0])]
    out += [twin.advance(n, t[n], S[n]) for n in range(1, N + 1)]
    return out


def test_a_free_twin_is_the_reduced_march_window_by_window(fom):
    rom = build_rom(AT, 7.0, basis_at=7.0)
    steps = drive(Twin(rom, 0.2, 0.01, "free"), fom)
    run = rom.march(t_end=400.0, dt=0.2, scheme="bdf2")
    twin_s = np.array([ts.s for ts in steps])
    np.testing.assert_allclose(twin_s[:, 0:3], run.q, rtol=0, atol=1e-15)  # the same stepper, the same numbers
    np.testing.assert_allclose(twin_s[:, 6], run.v, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.array([ts.error_q for ts in steps]), run.q - fom[1][:, 0:3], atol=1e-15)
    cycles = [ts.cycle for ts in steps if ts.cycle is not None]
    assert len(cycles) >= 3
    last = cycles[-1]  # the strip ROM holds pitch to a few percent and loses about a fifth of the voltage
    assert last["rom_alpha"] == pytest.approx(last["fom_alpha"], rel=0.05)


def test_an_assimilating_twin_tracks_the_full_model(fom):
    rom = build_rom(AT, 7.0, basis_at=7.0)
    free = drive(Twin(rom, 0.2, 0.01, "free"), fom)
    assim = drive(Twin(rom, 0.2, 0.01, "assimilate", every=5), fom)
    err = lambda steps: np.abs([ts.error_q[1] for ts in steps[-500:]]).max()  # noqa: E731
    # the free twin drifts in phase (periods differ by 2 %); re-projection every tau bounds the drift
    # (measured: pitch error 0.0025 against 0.020 free, on a pitch amplitude of 0.052)
    assert err(assim) < 0.25 * err(free)


def test_a_missing_window_is_refused(fom):
    twin = Twin(build_rom(AT, 7.0), 0.2, 0.01)
    twin.start(0.0, fom[1][0])
    with pytest.raises(ValueError, match="missing"):
        twin.advance(2, 0.4, fom[1][2])
