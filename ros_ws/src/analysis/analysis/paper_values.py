"""The values the paper prints in its results (section 4), as printed, for `aeroharvest reproduce`
to set beside its own.  Values the paper withholds are absent, never guessed.  Percentages are
the paper's differences of the reduced from the full model; phases in degrees, positive where the
plunge xi = h/b (positive down) leads the pitch in our convention (the paper's "plunge lags the
pitch by 6.0 degrees" is our +6.0, as its eigenvector phase +47.3 is ours).  Nothing here is
used to compute a result."""
from __future__ import annotations

#: Table 1 (tab:modes): the flow model at U* 7, plunge, chi 0.2, r 1, M 0.1: eigenvalue (real,
#: imaginary), type, shares of plunge, pitch, flap (None for the transducer pole), retained.
MODES = (
    (0.02162, 0.07490, "pair", (0.91, 0.09, 0.00), True),
    (-0.00717, 0.56697, "pair", (0.00, 0.00, 1.00), False),
    (-0.02904, 0.0, "real", (1.00, 0.00, 0.00), False),
    (-0.03969, 0.08788, "pair", (0.75, 0.24, 0.00), True),
    (-0.06270, 0.14394, "pair", (0.20, 0.75, 0.04), False),
    (-0.08959, 0.09722, "pair", (0.64, 0.36, 0.01), False),
    (-0.09712, 0.18910, "pair", (0.25, 0.65, 0.10), False),
    (-0.11458, 0.13155, "pair", (0.47, 0.50, 0.03), False),
    (-0.14344, 0.0, "real", None, False),
)

#: Table 2 (tab:baseline): (aero, Mach, mesh) -> (U*_F, omega_F); strip theory has neither.
BASELINE = {
    ("strip", None, None): (6.3246, 0.0846),
    ("euler", 0.1, "96x32"): (6.2889, 0.0835),
    ("euler", 0.2, "96x32"): (6.2659, 0.0842),
    ("euler", 0.3, "96x32"): (6.1932, 0.0843),
    ("euler", 0.1, "64x24"): (6.2835, 0.0838),
    ("euler", 0.1, "128x48"): (6.2939, 0.0833),
}

#: Table 3 (tab:flutter) prints no value (all withheld); its grid:
FLUTTER_CHI = (0.05, 0.1, 0.2, 0.5)
FLUTTER_R = (0.01, 0.1, 1.0, 10.0, 100.0)

#: Table 4 (tab:lco), the flow model: U* -> {model: (alpha, xi, v, <p> on the mounting's own
#: reference)}.  Strip theory's rows are withheld; its velocities are these ten.
LCO_USTAR_STRIP = (6.2, 6.3, 6.4, 6.6, 6.8, 7.0, 7.25, 7.5, 7.75, 8.0)
LCO = {
    6.4: {"fom": (0.0209, 0.0594, 0.0285, 8.15e-05), "rom": (0.0213, 0.0613, 0.0290, 8.42e-05)},
    6.6: {"fom": (0.0347, 0.0992, 0.0484, 2.35e-04), "rom": (0.0359, 0.1085, 0.0497, 2.47e-04)},
    7.0: {"fom": (0.0534, 0.1546, 0.0778, 6.08e-04), "rom": (0.0563, 0.1974, 0.0802, 6.44e-04)},
    7.5: {"fom": (0.0716, 0.2121, 0.1101, 1.22e-03), "rom": (0.0763, 0.3299, 0.1145, 1.33e-03)},
    8.0: {"fom": (0.0873, 0.2673, 0.1420, 2.04e-03), "rom": (0.0934, 0.4914, 0.1496, 2.31e-03)},
}
LCO_KEYS = ("alpha", "xi", "v", "power")

#: Table 5 (tab:nrom): the two-pair reduced model from the full flow model, percent: U* ->
#: (alpha, xi, delta, v, <p>, period).
NROM_KEYS = ("alpha", "xi", "delta", "v", "power", "period")
NROM = {
    6.4: (+1.9, +3.3, -7.5, +1.7, +3.3, +0.1),
    6.6: (+3.4, +9.5, -20.4, +2.5, +4.9, +0.1),
    7.0: (+5.4, +27.7, -40.9, +3.0, +6.0, -0.2),
    7.5: (+6.6, +55.5, -60.9, +4.0, +8.9, -0.8),
    8.0: (+7.1, +83.9, -74.7, +5.3, +13.0, -1.8),
}

#: Table 6 (tab:variants): (our basis name, U*) -> (the paper's words, modes, the NROM_KEYS in percent).
VARIANTS = {
    ("paper", 7.0): ("flutter pair and second pair", 2, (+5.4, +27.7, -40.9, +3.0, +6.0, -0.2)),
    ("paper", 8.0): ("flutter pair and second pair (U* = 8)", 2, (+7.1, +83.9, -74.7, +5.3, +13.0, -1.8)),
    ("+flap", 7.0): ("and the flap pair", 3, (+5.4, +28.4, +29.6, +3.6, +7.3, -0.2)),
    ("+electrical", 7.0): ("and the electrical mode", 3, (+5.4, +27.8, -40.7, +0.3, +1.5, -0.2)),
    ("+lag", 7.0): ("and the plunge lag mode", 3, (+6.1, +29.6, -39.1, +30.3, +75.8, +1.8)),
    ("+all", 7.0): ("and all three", 5, (+6.0, +30.6, +38.1, +28.2, +67.3, +1.8)),
    ("pairs:4", 7.0): ("four structural pairs", 4, (+1.8, +10.4, -48.3, -11.6, -22.9, -0.8)),
    ("pairs:4", 8.0): ("four structural pairs (U* = 8)", 4, (+2.6, +47.0, -83.2, -18.3, -35.1, -3.3)),
    ("pairs:6", 8.0): ("six structural pairs (U* = 8)", 6, (+2.3, +44.4, -82.3, -19.9, -37.7, -3.6)),
}

#: Section 4.7 (sec:span), U* 7: basis -> {"projected" | "rom": {quantity: percent}}.
SPAN = {
    "paper": {"projected": {"alpha": -11.9, "xi": +7.0, "v": -13.4}, "rom": {"alpha": +5.4, "xi": +27.7, "v": +3.0}},
    "pairs:4": {"projected": {"alpha": -3.2, "xi": +6.4}},
}

#: Section 4.8 (sec:shape), U* 7: the orbit shape (plunge-to-pitch ratio, phase in degrees).
SHAPE = {"fom": (2.893, 6.0), "rom": (3.507, 35.9), "eigenvector": (3.173, 47.3)}
#: the cubic spring changed to make the cycle four times larger: the full model's ratio, and the
#: range of the reduced model's plunge error over it (percent)
SHAPE_BETA = (100.0, 25.0, 6.25)
SHAPE_FOM_RATIO = (2.892, 2.893, 2.899)
SHAPE_ROM_XI_ERROR = (26.8, 31.3)

#: Table 7 (tab:power), U* 7, x 1e-5 on the common reference: (mount, chi, k) with r = 10^(k/4)
#: (the paper's 0.316, 1.78, 10, 0.562, 1) -> (flow reduced, flow full, the reduced from the full in
#: percent); the strip column and its differences are withheld.
POWER = {
    ("plunge", 1.0, -2): (4.76, 4.50, +5.8),
    ("plunge", 1.0, 1): (15.18, 11.44, +32.7),
    ("plunge", 1.0, 4): (7.83, 5.63, +39.1),
    ("plunge", 0.05, 1): (0.80, 0.75, +7.5),
    ("pitch", 1.0, -1): (3.21, 2.96, +8.2),
    ("pitch", 0.2, 0): (1.27, 1.09, +16.4),
}
#: the flap row: the reduced map's optimum at chi 1, r 1 (x 1e-5); no full-model anchor
POWER_FLAP = (1.0, 1.0, 0.0151)
#: the optimum cells, the same in both aerodynamic models: mount -> (chi, r as printed)
OPTIMUM = {"plunge": (1.0, 1.78), "pitch": (1.0, 0.562), "flap": (1.0, 1.0)}
#: pitch mounting: linearly unstable cells of the flow model's 104 at U* 7
PITCH_UNSTABLE_CELLS = 83
