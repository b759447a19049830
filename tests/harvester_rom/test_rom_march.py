"""Rung 6 (ROM) on strip theory, plunge mounting, chi 0.2, r 1.0, beta 100: the reduced march
against the full march, the limit cycle at U* = 7.0 on the paper basis taken at 7.0, decay below
the flutter boundary, and the projection of the full cycle onto the basis (paper 4.7).

Marches use BDF2 at dt 0.2 for both models (the Heun dt 0.05 march is checked against it once):
halving dt changes the full cycle by < 1e-4 (tests/analysis/test_lco_strip.py).  The full marches
here are aero_struct.integrate's, keeping every state; analysis.run_lco's compiled march takes
the same steps (test_lco_strip.py: within 1e-12 of the largest state)."""
import numpy as np
import pytest

from aero_struct import SectionParams, Transducer
from aero_struct.cycles import measure_cycle
from aero_struct.integrate import march_bdf2
from analysis.runs import system_factory
from harvester_rom import build_rom, orbit_shape, project_history

SEC, TR = SectionParams(), Transducer("plunge", 0.2, 1.0)
AT = system_factory("strip", SEC, TR)
CF = TR.common_factor(SEC)


def measure(run):
    return measure_cycle(run.t, run.q[:, 1], run.q[:, 0], run.q[:, 2], run.v, run.power, 1000.0, CF)


def rel(a, b):
    return a / b - 1.0


@pytest.mark.parametrize("ustar", [6.6, 7.0])
def test_at_small_amplitude_the_reduced_march_follows_the_full_march(ustar):
    """Eigenvectors at the march velocity, alpha(0) = 1e-6 rad, 400 tau (the cycle grows to at
    most 1e-3 rad, where the cubic is a 1e-4 correction): after tau = 200 the modes left out
    (slowest: the flap pair at -0.012, a factor e^-2.5 by then, and carrying 0.3 % of the pitch)
    have faded and the reduced march reproduces the full one."""
    rom = build_rom(AT, ustar, "paper")
    s = rom.system
    a0, n = 1e-6, 2000
    full = march_bdf2(s.F, s.jacobian, s.initial_state(a0), 0.2, n)
    red = rom.march(n * 0.2, 0.2, "bdf2", alpha0=a0)
    late = red.t >= 200.0
    pairs = ((red.q[:, 1], full.y[:, 1]), (red.q[:, 0], full.y[:, 0]), (red.v, full.y[:, s.iv]))
    for k, (mine, ref) in enumerate(pairs):
        err = np.abs(mine[late] - ref[late]).max() / np.abs(ref[late]).max()
        assert err < 1e-3, (ustar, k, err)  # measured <= 1.8e-4
    assert np.abs(full.y[:, 1]).max() < 2e-3  # still small


@pytest.fixture(scope="module")
def cycle7():
    """The full march keeping all 15 states (for the projection), its cycle, and the ROM's."""
    rom = build_rom(AT, 7.0, "paper", 7.0)
    s = rom.system
    full = march_bdf2(s.F, s.jacobian, s.initial_state(), 0.2, 15000)
    x = full.y
    f = measure_cycle(full.t, x[:, 1], x[:, 0], x[:, 2], x[:, s.iv], s.power(x[:, s.iv]), 1000.0, CF)
    return full, f, rom, rom.march(3000.0, 0.2, "bdf2")


def test_strip_rom_at_7_reproduces_pitch_and_plunge_and_loses_a_fifth_of_the_voltage(cycle7):
    """The companion paper's finding (paper 4.6): pitch and plunge to a percent, a fifth of the
    voltage lost because the transducer pole is not retained.  Measured (Heun dt 0.05, same to
    3 digits): alpha +0.1 %, xi +0.8 %, v -21.9 %, <p> -27.9 %, period -2.0 %, delta -71 %."""
    _, f, _, red = cycle7
    r = measure(red)
    assert f.status == r.status == "settled"
    assert abs(rel(r.alpha, f.alpha)) < 0.01
    assert abs(rel(r.xi, f.xi)) < 0.02
    assert -0.25 < rel(r.v, f.v) < -0.18
    assert -0.35 < rel(r.power, f.power) < -0.2
    assert abs(rel(r.period, f.period)) < 0.03
    assert r.delta < 0.5 * f.delta  # no retained mode carries the flap
    # the reconstructed v carries a third harmonic: <p> exceeds chi v_max^2 / (2 r) by about 16 %
    assert 0.10 < rel(r.power, TR.chi * r.v ** 2 / (2 * TR.r)) < 0.25


def test_heun_and_bdf2_give_the_same_reduced_cycle():
    """Heun at dt 0.05 and BDF2 at dt 0.2: the reduced cycle has settled by tau = 500 (its four
    last cycles agree to 1e-4), so 1000 tau measured over the last 500 compare the schemes."""
    rom = build_rom(AT, 7.0, "paper", 7.0)
    a, b = (measure_cycle(r.t, r.q[:, 1], r.q[:, 0], r.q[:, 2], r.v, r.power, 500.0, CF)
            for r in (rom.march(1000.0, 0.05, "heun"), rom.march(1000.0, 0.2, "bdf2")))
    assert a.status == b.status == "settled"
    for key in ("alpha", "xi", "v", "power", "period"):
        assert abs(rel(getattr(a, key), getattr(b, key))) < 5e-4, key  # measured <= 1e-4: O(dt^2)


@pytest.mark.parametrize("ustar,status", [(6.2, "decayed"), (6.3, "decayed")])
def test_below_the_flutter_boundary_the_reduced_model_decays(ustar, status):
    rom = build_rom(AT, ustar, "paper", 7.0)
    assert measure(rom.march(3000.0, 0.2, "bdf2")).status == status


def test_projection_of_the_full_cycle_onto_the_basis(cycle7):
    """What two pairs can represent of the true cycle at 7.0 (paper 4.7): the projection is a
    pointwise map (period unchanged, idempotent); the pitch-plunge motion is spanned within a
    few percent, the voltage is not (the transducer pole is left out)."""
    full, f, rom, red = cycle7
    s = rom.system
    p = project_history(s, rom.basis, full.t, full.y)
    X = rom.basis.project(full.y)
    assert np.abs(rom.basis.project(X) - X).max() < 1e-12 * np.abs(X).max()
    m = measure(p)
    assert m.period == pytest.approx(f.period, rel=1e-6)
    assert abs(rel(m.alpha, f.alpha)) < 0.05 and abs(rel(m.xi, f.xi)) < 0.10
    assert rel(m.v, f.v) < -0.1
    # a reduced march lies in the span of the basis: projecting its states returns them
    Xr = rom.basis.states(red.y)
    assert np.abs(rom.basis.project(Xr) - Xr).max() < 1e-12 * np.abs(Xr).max()
    print(f"\nprojection at 7.0: alpha {100 * rel(m.alpha, f.alpha):+.1f} %, xi {100 * rel(m.xi, f.xi):+.1f} %, "
          f"v {100 * rel(m.v, f.v):+.1f} %, power {100 * rel(m.power, f.power):+.1f} %, "
          f"shape FOM {orbit_shape(full.t, full.y[:, 1], full.y[:, 0], 1000.0)} "
          f"projected {orbit_shape(p.t, p.q[:, 1], p.q[:, 0], 1000.0)}")
