"""Parameters of the Euler flow model (frozen dataclasses, defaults in one place).

Nondimensionalisation (docs/conventions.md): density by rho_inf, velocity by U, length by the
semichord b, so tau = U t / b is also the flow's time, the freestream is
(rho, u, v) = (1, 1, 0), p_inf = 1 / (gamma M^2) and the sound speed is c_inf = 1 / M.

Mesh label convention (the paper's; docs/euler_model.md, Mesh): ``NIxNJ`` means NI cells around
the aerofoil and NJ node rings outward, i.e. NJ - 1 cell layers.  ``96x32`` therefore has
96 x 31 = 2976 cells and the coupled system n = 6 + 4 * 2976 + 1 = 11 911 states.  Suffixes
``:radius=R`` (far-field radius in b, default 40), ``:first=H`` (first cell height at the wall in b,
default 0.1024 / NJ) and ``:far=H`` (last cell height at the far field in b, default square cells)
set the rest: ``96x44:radius=320:first=0.0032`` is the paper's mesh with the far field moved out
eight times and four rings added, the wall spacing held.
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass

from aero_struct.checks import InputError, check_finite

#: Lattice colouring (i + 3 j) mod 16 of the Jacobian needs NI to be a multiple of this.
NI_MULTIPLE = 16
#: The reference states of the far-field condition (farfield.py).
FAR_FIELDS = ("freestream", "vortex", "wake")
#: The paper's far-field radius: 20 chords.
DEFAULT_RADIUS = 40.0
#: The options of a mesh label ``NIxNJ:key=value...`` and the MeshParams field each sets.
LABEL_KEYS = {"radius": "radius", "first": "first_height", "far": "far_height"}


@dataclass(frozen=True)
class MeshParams:
    """Algebraic O-mesh around a NACA 00xx section with a closed trailing edge.

    ni            cells (= nodes) around the section, a multiple of 16
    nj            node rings from the wall (j = 0) to the far field (j = nj - 1)
    radius        far-field circle radius in semichords (40 b = 20 chords)
    thickness     thickness-to-chord ratio t/c (NACA 0012: 0.12)
    first_height  first cell height at the wall in b; None gives 0.1024 / nj (0.0032 b on 96x32)
    far_height    last cell height at the far field in b; None gives the spacing around the far-field
                  circle, 2 pi radius / ni (square outer cells: 2.62 b on 96x32)
    """

    ni: int = 96
    nj: int = 32
    radius: float = DEFAULT_RADIUS
    thickness: float = 0.12
    first_height: float | None = None
    far_height: float | None = None

    def __post_init__(self) -> None:
        for name in ("ni", "nj"):
            v = getattr(self, name)
            if int(v) != v:
                raise InputError(f"mesh {name} must be an integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.ni < NI_MULTIPLE or self.ni % NI_MULTIPLE:
            raise InputError(f"mesh NI must be a positive multiple of {NI_MULTIPLE}, got {self.ni}")
        if self.nj < 4:
            raise InputError(f"mesh NJ (node rings) must be >= 4, got {self.nj}")
        object.__setattr__(self, "radius", check_finite("radius", self.radius))
        object.__setattr__(self, "thickness", check_finite("thickness", self.thickness))
        if self.radius <= 2.0:
            raise InputError(f"far-field radius must exceed the chord (2 b), got {self.radius:g}")
        if not 0.0 < self.thickness < 0.5:
            raise InputError(f"thickness must lie in (0, 0.5), got {self.thickness:g}")
        if self.first_height is None:
            object.__setattr__(self, "first_height", 0.1024 / self.nj)
        h1 = check_finite("first_height", self.first_height)
        if not 0.0 < h1 < self.radius / (self.nj - 1):
            raise InputError(f"first_height must lie in (0, radius / (nj - 1)), got {h1:g}")
        object.__setattr__(self, "first_height", h1)
        if self.far_height is None:
            object.__setattr__(self, "far_height", 2.0 * math.pi * self.radius / self.ni)
        hf = check_finite("far_height", self.far_height)
        if not 0.0 < hf or (self.nj - 1) ** 2 * h1 * hf >= self.radius**2:
            raise InputError(f"far_height must be positive and, with first_height {h1:g}, finer than a uniform "
                             f"spacing of the radius on average ((nj - 1)^2 h1 h_far < R^2), got {hf:g}")
        object.__setattr__(self, "far_height", hf)

    @classmethod
    def from_label(cls, label: str, **kw) -> "MeshParams":
        """``'96x32'`` -> MeshParams(ni=96, nj=32) (NI cells around, NJ node rings), followed by any of
        ``:radius=R`` (far-field radius in b), ``:first=H`` (first cell height at the wall in b) and
        ``:far=H`` (last cell height at the far field in b), e.g. ``'96x44:radius=320:first=0.0032'``."""
        head, *opts = str(label).split(":")
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", head)
        if m is None:
            raise InputError(f"mesh label must look like NIxNJ[:radius=R][:first=H][:far=H] (e.g. 96x32), "
                             f"got {label!r}")
        kw = dict(kw)
        for opt in opts:
            key, eq, value = (part.strip() for part in opt.partition("="))
            if key not in LABEL_KEYS or not eq:
                raise InputError(f"mesh label option must be one of {', '.join(k + '=' for k in LABEL_KEYS)}, "
                                 f"got {opt.strip()!r} in {label!r}")
            field = LABEL_KEYS[key]
            if field in kw:
                raise InputError(f"mesh label option {key}= given twice in {label!r}")
            try:
                kw[field] = float(value)
            except ValueError:
                raise InputError(f"mesh label option {key}= must be a number, got {value!r}") from None
        return cls(ni=int(m.group(1)), nj=int(m.group(2)), **kw)

    @property
    def label(self) -> str:
        """NIxNJ, with :radius=R, :first=H and :far=H where they differ from their defaults;
        ``MeshParams.from_label(mp.label) == mp``."""
        defaults = {"radius": DEFAULT_RADIUS, "first_height": 0.1024 / self.nj,
                    "far_height": 2.0 * math.pi * self.radius / self.ni}
        opts = "".join(f":{key}={repr(getattr(self, field)).removesuffix('.0')}"
                       for key, field in LABEL_KEYS.items() if getattr(self, field) != defaults[field])
        return f"{self.ni}x{self.nj}{opts}"

    @property
    def ncj(self) -> int:
        """Cell layers in j (nj - 1)."""
        return self.nj - 1

    @property
    def n_cells(self) -> int:
        return self.ni * (self.nj - 1)


@dataclass(frozen=True)
class FlowParams:
    """Gas, freestream and smooth-JST constants (docs/euler_model.md: residual, far field).

    mach          freestream Mach number
    gamma         ratio of specific heats
    k2, k4        JST coefficients (second and fourth difference)
    smax_delta    delta of the smooth max of the two neighbouring pressure sensors
    lam_delta     delta of the smooth |V.S - v_g.S| in the face spectral radius (units of U)
    far_eps       epsilon of the smooth wave selector, as a fraction of c_inf
    far_field     reference state of the far-field condition (farfield.py): "wake" (the default:
                  the free stream plus the bound vortex and the wake it has shed, whose circulation
                  is a state; its answer does not depend on the far field's radius), "freestream"
                  or "vortex" (plus the compressible point vortex of the instantaneous circulation)
    """

    mach: float = 0.10
    gamma: float = 1.4
    k2: float = 0.5
    k4: float = 1.0 / 64.0
    smax_delta: float = 1e-6
    lam_delta: float = 1e-2
    far_eps: float = 0.05
    far_field: str = "wake"

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if name != "far_field":
                object.__setattr__(self, name, check_finite(name, v))
        if self.far_field not in FAR_FIELDS:
            raise InputError(f"far field must be one of {', '.join(FAR_FIELDS)}, got {self.far_field!r}")
        if not 0.0 < self.mach < 1.0:
            raise InputError(f"Mach number must lie in (0, 1) (subsonic far field), got {self.mach:g}")
        if self.gamma <= 1.0:
            raise InputError(f"gamma must be > 1, got {self.gamma:g}")
        for name in ("k2", "k4", "smax_delta", "lam_delta", "far_eps"):
            if getattr(self, name) <= 0.0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name):g}")

    @property
    def p_inf(self) -> float:
        """p_inf / (rho_inf U^2) = 1 / (gamma M^2)."""
        return 1.0 / (self.gamma * self.mach**2)

    @property
    def c_inf(self) -> float:
        return 1.0 / self.mach

    @property
    def w_inf(self) -> tuple[float, float, float, float]:
        """Conserved freestream (rho, rho u, rho v, E), E = p/(gamma - 1) + rho |u|^2 / 2."""
        return (1.0, 1.0, 0.0, self.p_inf / (self.gamma - 1.0) + 0.5)

    def prandtl_glauert(self) -> float:
        """beta = sqrt(1 - M^2)."""
        return math.sqrt(1.0 - self.mach**2)


@dataclass(frozen=True)
class MotionParams:
    """Mesh motion: rigid pitch about x_ea = (a_h, 0) and plunge of the whole mesh, plus the flap.

    a_h          elastic axis, semichords aft of mid-chord
    c_hinge      flap hinge, semichords aft of mid-chord
    blend_x      half-width (in b) of the smooth chordwise step of the flap weight at the hinge
    blend_r      distance (in b) from the wall over which the flap weight decays to zero
    """

    a_h: float = -0.5
    c_hinge: float = 0.5
    blend_x: float = 0.1
    blend_r: float = 1.0

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            object.__setattr__(self, name, check_finite(name, v))
        if self.blend_x <= 0.0 or self.blend_r <= 0.0:
            raise InputError("flap blend widths must be > 0")
