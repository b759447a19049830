"""The flow model's factor library: the kept factorisation nearest to the motion, with hysteresis."""
import numpy as np

from euler_flow.factors import FactorLibrary, motion_key


class _Newton:
    """What the library reads and sets of integrate.Newton: the factor, its gamma and eta."""

    def __init__(self, lu, gamma, eta=0.1):
        self.lu, self.gamma, self.eta = lu, gamma, eta


def _motion(alpha, delta, xi_dot, alpha_dot):
    """(q, q') with the key's four entries set; the plunge and the flap rate are not in the key."""
    return np.array([0.3, alpha, delta]), np.array([xi_dot, alpha_dot, 0.7])


def test_the_key_is_pitch_flap_plunge_rate_and_pitch_rate():
    q, qd = _motion(0.01, 0.02, 0.03, 0.04)
    assert np.array_equal(motion_key(q, qd), [0.01, 0.02, 0.03, 0.04])


def test_factor_library_takes_the_nearest_kept_factor():
    lib = FactorLibrary(capacity=3)
    x_J = np.zeros(12)
    nw = _Newton("A", 0.1, eta=0.2)
    lib.add(x_J, *_motion(0.05, 0, 0, 0), nw)
    nw.lu, nw.eta = "B", 0.3
    lib.add(x_J, *_motion(-0.05, 0, 0, 0), nw)
    assert lib.current == 1
    lib.select(*_motion(0.045, 0, 0, 0), nw)  # A is 0.005 away, B 0.095: switch, with A's own eta
    assert nw.lu == "A" and nw.eta == 0.2 and lib.kept[1].eta == 0.3
    lib.select(*_motion(0.0, 0, 0, 0.001), nw)  # equidistant: no switch (hysteresis)
    assert nw.lu == "A"
    nw.gamma = 0.2  # another step size: no kept factor applies
    lib.select(*_motion(-0.05, 0, 0, 0), nw)
    assert nw.lu == "A"
    nw.gamma = 0.1
    for name in ("C", "D"):
        nw.lu = name
        lib.add(x_J, *_motion(0.0, 0.01, 0, 0), nw)
    assert [k.lu for k in lib.kept] == ["B", "C", "D"]  # capacity 3: the oldest dropped


def test_the_held_point_is_the_kept_factor_s_or_the_last_linearisation():
    lib = FactorLibrary()
    nw = _Newton("A", 0.1)
    lib.add(np.full(5, 1.0), *_motion(0.01, 0, 0, 0), nw)
    last = np.full(5, 2.0)
    assert np.array_equal(lib.held_point(nw, last), np.full(5, 1.0))
    nw.lu = "made since"
    assert np.array_equal(lib.held_point(nw, last), last)
