"""The compiled reduced right-hand side, Jacobian and marches (harvester_rom.compiled) against
their definitions: the tensor form of the reduced model and aero_struct.integrate's steppers."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.integrate import MarchError
from aero_struct.integrate import march_bdf2 as reference_bdf2
from aero_struct.integrate import march_heun as reference_heun
from harvester_rom import build_rom, compiled

SEC = SectionParams()


@pytest.fixture(scope="module")
def rom():
    tr, aero = Transducer("plunge", 0.2, 1.0), StripTheory(SEC)
    return build_rom(lambda u: CoupledSystem(SEC, tr, aero, u), 7.0, basis_at=7.0)


def test_the_power_sum_form_is_the_tensor_form(rom):
    """G [y; z^2; z^3] = L y + B_r(y, y)/2 + C_r(y, y, y)/6 and its Jacobian L + B_r y + C_r y y/2,
    to round-off (relative 1e-12 of the largest term) at a state of limit-cycle size."""
    y = np.random.default_rng(1).standard_normal(rom.m) * 0.05
    f = rom.L @ y + 0.5 * np.einsum("ijk,j,k->i", rom.B_r, y, y) + np.einsum("ijkl,j,k,l->i", rom.C_r, y, y, y) / 6
    J = rom.L + rom.B_r @ y + 0.5 * (rom.C_r @ y) @ y
    np.testing.assert_allclose(rom.rhs(y), f, rtol=0, atol=1e-12 * np.abs(rom.L @ y).max())
    np.testing.assert_allclose(rom.jacobian(y), J, rtol=0, atol=1e-12 * np.abs(rom.L).max())


def test_the_compiled_bdf2_takes_the_reference_steps(rom):
    """2000 steps of dt 0.2 from the paper's initial state: the states of integrate.march_bdf2 on
    the same right-hand side to 1e-9 of the amplitude (Newton's tolerance 1e-10 relative, carried
    along the cycle), with the same Newton iterations and factorisations."""
    y0 = rom.initial_coordinates()
    ref = reference_bdf2(rom.rhs, rom.jacobian, y0, 0.2, 2000)
    res = compiled.march_bdf2(rom.G, rom.Q, y0, 0.2, 2000)
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-9 * np.abs(ref.y).max())
    for key in ("newton_iterations", "factorisations", "split_steps"):
        assert res.stats[key] == ref.stats[key], key
    np.testing.assert_allclose(res.x_prev, ref.x_prev, rtol=0, atol=1e-9 * np.abs(ref.y).max())
    assert len(res.older) == len(ref.older) == 2


def test_a_step_newton_fails_on_is_split_as_the_reference_splits_it():
    """y' = -5 y^3 from y = 2 at dt 0.2: modified Newton fails on the first steps, which are retaken
    in substeps; both implementations split the same steps and agree to 1e-12."""
    G, Q = np.array([[0.0, 0.0, -5.0]]), np.ones((1, 1))
    F = lambda y, t: G[:, 2] * y**3  # noqa: E731
    jac = lambda y: np.array([[-15.0 * y[0] ** 2]])  # noqa: E731
    ref = reference_bdf2(F, jac, np.array([2.0]), 0.2, 50)
    res = compiled.march_bdf2(G, Q, np.array([2.0]), 0.2, 50)
    assert ref.stats["split_steps"] >= 1
    assert res.stats == {**ref.stats, "wall_s": res.stats["wall_s"]}
    np.testing.assert_allclose(res.y, ref.y, rtol=1e-12, atol=1e-15)


def test_heun_is_the_reference_heun(rom):
    y0 = rom.initial_coordinates()
    ref = reference_heun(rom.rhs, y0, 0.05, 4000)
    res = compiled.march_heun(rom.G, rom.Q, y0, 0.05, 4000)
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-13 * np.abs(ref.y).max())


def test_a_march_that_blows_up_stops_with_the_step():
    """y' = y^3 from y = 1 leaves every bound before tau 0.5: Newton fails even in 64 substeps."""
    G, Q = np.array([[0.0, 0.0, 1.0]]), np.ones((1, 1))
    with pytest.raises(MarchError, match=r"at tau = "):
        compiled.march_bdf2(G, Q, np.array([1.0]), 0.2, 20)
    with pytest.raises(MarchError, match="non-finite"):
        compiled.march_heun(G, Q, np.array([1.0]), 0.2, 50)
