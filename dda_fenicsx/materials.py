"""Bulk materials of the bodies (docs/method.md, section 3).

Sign convention, kept throughout the package: stresses and strains are
tension-positive (as in DOLFINx code); shear strain in Voigt vectors is the
engineering shear strain gamma_xy = 2 eps_xy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import ufl

from dda_fenicsx._checks import finite_number, warn_if_radians

PlaneCondition = Literal["strain", "stress"]


@dataclass(frozen=True)
class Elastic:
    """Isotropic linear elastic material in plane strain (default) or plane stress.

    Args:
        E: Young's modulus (Pa), > 0.
        nu: Poisson's ratio; -1 < nu < 0.5 in plane strain, -1 < nu <= 0.5 in plane stress.
        density: Mass density (kg/m^3), >= 0; used by gravity and inertia.
        plane: ``"strain"`` (default, as in the paper) or ``"stress"``.

    Raises:
        ValueError: For a constant outside its admissible range; the message
            names the constant and the fix.
    """

    E: float
    nu: float
    density: float = 0.0
    plane: PlaneCondition = "strain"

    def __post_init__(self) -> None:
        E = finite_number("Young's modulus E", self.E)
        nu = finite_number("Poisson's ratio nu", self.nu)
        density = finite_number("density", self.density)
        if E <= 0.0:
            raise ValueError(f"Young's modulus E must be > 0, got E = {self.E!r}")
        if self.plane not in ("strain", "stress"):
            raise ValueError(f"plane must be 'strain' or 'stress', got {self.plane!r}")
        if nu <= -1.0:
            raise ValueError(f"Poisson's ratio must be > -1, got nu = {self.nu!r}")
        if self.plane == "strain" and nu >= 0.5:
            raise ValueError(
                f"Poisson's ratio nu = {self.nu!r} >= 0.5 makes the plane-strain elasticity "
                "matrix singular (incompressible); use nu < 0.5 (e.g. 0.499) or plane='stress'"
            )
        if self.plane == "stress" and nu > 0.5:
            raise ValueError(f"Poisson's ratio must be <= 0.5, got nu = {self.nu!r}")
        if density < 0.0:
            raise ValueError(f"density must be >= 0, got {self.density!r}")
        object.__setattr__(self, "E", E)
        object.__setattr__(self, "nu", nu)
        object.__setattr__(self, "density", density)

    @property
    def shear_modulus(self) -> float:
        """Shear modulus mu = E / (2 (1 + nu))."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def lame_lambda(self) -> float:
        """First Lame parameter of the 2D law.

        Plane strain: lambda = E nu / ((1 + nu)(1 - 2 nu)); plane stress uses
        the reduced lambda* = E nu / (1 - nu^2).
        """
        if self.plane == "strain":
            return self.E * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))
        return self.E * self.nu / (1.0 - self.nu**2)

    @property
    def constrained_modulus(self) -> float:
        """Modulus of uniaxial strain in the plane, lambda + 2 mu."""
        return self.lame_lambda + 2.0 * self.shear_modulus

    def stress(self, strain: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
        """Return the UFL stress sigma = 2 mu eps + lambda tr(eps) I (Hooke's law).

        Args:
            strain: A 2x2 UFL strain tensor.
        """
        dimension = ufl.shape(strain)[0]
        return 2.0 * self.shear_modulus * strain + self.lame_lambda * ufl.tr(strain) * ufl.Identity(
            dimension
        )

    def matrix(self) -> npt.NDArray[np.float64]:
        """Return the 3x3 elasticity matrix D with sigma = D eps, Voigt (xx, yy, xy).

        The shear entry acts on the engineering shear strain gamma_xy.
        """
        mu, lam = self.shear_modulus, self.lame_lambda
        return np.array(
            [[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]], dtype=float
        )


@dataclass(frozen=True, kw_only=True)
class MohrCoulomb(Elastic):
    """Elastic-perfectly plastic Mohr-Coulomb material in plane strain (docs/method.md, section 3).

    With s = (sigma_x - sigma_y) / 2, t = tau_xy and m = (sigma_x + sigma_y) / 2
    (tension positive), the yield condition sqrt(s^2 + t^2) <= R(m) = c cos(phi) - m sin(phi)
    is linearized by the N-sided polygon inscribed in the circle, planes (paper eq. 10)::

        f_k = s cos(theta_k) + t sin(theta_k) - cos(pi / N) R(m) <= 0,  theta_k = (2k - 1) pi / N

    N = 6 is the paper's inscribed hexagon. The plastic potential g_k is f_k with
    sin(phi) replaced by ``dilatancy * sin(phi)`` (the paper's psi: 1 associated flow,
    0 no plastic volume change, < 0 contraction).

    Args:
        E: Young's modulus (Pa), > 0.
        nu: Poisson's ratio, -1 < nu < 0.5.
        density: Mass density (kg/m^3), >= 0.
        cohesion: c (Pa), >= 0.
        friction_angle: phi in degrees, 0 <= phi < 90 (a value in (0, 1.6), almost always
            radians by mistake, warns).
        dilatancy: The paper's dilatancy factor psi, 1 (associated) by default;
            admissible from the value where the plastic modulus mu + (lambda + mu)
            cos^2(pi/N) psi sin^2(phi) vanishes (flow ill-posed) up to 1.
        planes: Number N of linearization planes, >= 3 (default 6, the paper's hexagon).
        plane: Only ``"strain"``: the paper's Mohr-Coulomb bodies are in plane strain.

    Raises:
        ValueError: For a constant outside its admissible range; the message names it.

    Warns:
        UserWarning: For a friction angle in (0, 1.6) degrees, almost always an angle in
            radians given by mistake (once, when the material is made).
    """

    cohesion: float
    friction_angle: float
    dilatancy: float = 1.0
    planes: int = 6

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.plane != "strain":
            raise ValueError(
                "MohrCoulomb bodies are in plane strain (docs/method.md, section 3); remove "
                f"plane={self.plane!r}"
            )
        c = finite_number("cohesion", self.cohesion)
        phi = finite_number("friction_angle", self.friction_angle)
        psi = finite_number("dilatancy", self.dilatancy)
        if c < 0.0:
            raise ValueError(f"cohesion must be >= 0, got c = {self.cohesion!r}")
        if not 0.0 <= phi < 90.0:
            raise ValueError(
                f"friction_angle must be in [0, 90) degrees, got phi = {self.friction_angle!r}"
            )
        if c == 0.0 and phi == 0.0:
            raise ValueError(
                "cohesion = 0 and friction_angle = 0 give no strength at all: give c > 0 or phi > 0"
            )
        if isinstance(self.planes, bool) or not isinstance(self.planes, int | np.integer):
            raise ValueError(f"planes must be an integer >= 3, got {self.planes!r}")
        if self.planes < 3:
            raise ValueError(
                f"planes must be >= 3 (a polygon around the Mohr-Coulomb circle), got "
                f"{self.planes!r}; the paper uses 6"
            )
        if psi > 1.0:
            raise ValueError(
                f"dilatancy = {self.dilatancy!r} > 1 dilates more than associated flow: the "
                "plastic dissipation can become negative; use -1 <= dilatancy <= 1 "
                "(1 associated, 0 no dilatancy)"
            )
        kappa = math.cos(math.pi / self.planes)
        sin_phi = math.sin(math.radians(phi))
        mu, lam = self.shear_modulus, self.lame_lambda
        if mu + (lam + mu) * kappa**2 * psi * sin_phi**2 <= 1e-3 * mu:
            bound = -mu / ((lam + mu) * kappa**2 * sin_phi**2)
            raise ValueError(
                f"dilatancy = {self.dilatancy!r} contracts so much that the plastic modulus "
                f"mu + (lambda + mu) cos^2(pi/N) psi sin^2(phi) is not positive: the flow is "
                f"ill-posed; use dilatancy > {bound:.4g}"
            )
        object.__setattr__(self, "cohesion", c)
        object.__setattr__(self, "friction_angle", phi)
        object.__setattr__(self, "dilatancy", psi)
        object.__setattr__(self, "planes", int(self.planes))
        warn_if_radians("MohrCoulomb", "friction_angle", phi)

    def yield_planes(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return the linearized yield surface and flow directions in Voigt form.

        With sigma = (sigma_x, sigma_y, tau_xy), plane k reads f_k = a_k . sigma - r_k
        and its flow direction is b_k = dg_k / dsigma, the plastic strain rate
        (eps_x, eps_y, gamma_xy) with the engineering shear strain (docs/method.md, section 3)::

            a_k = (cos(theta_k) / 2 + kappa sin(phi) / 2,
                   -cos(theta_k) / 2 + kappa sin(phi) / 2,  sin(theta_k)),
            r_k = kappa c cos(phi),  kappa = cos(pi / N),

        and b_k the same as a_k with sin(phi) replaced by psi sin(phi).

        Returns:
            (a, b, r): arrays of shapes (N, 3), (N, 3) and (N,).
        """
        n = self.planes
        theta = (2.0 * np.arange(1, n + 1) - 1.0) * np.pi / n
        kappa = math.cos(math.pi / n)
        sin_phi = math.sin(math.radians(self.friction_angle))
        cos_phi = math.cos(math.radians(self.friction_angle))

        def directions(friction: float) -> npt.NDArray[np.float64]:
            mean = 0.5 * kappa * friction
            return np.column_stack(
                [0.5 * np.cos(theta) + mean, -0.5 * np.cos(theta) + mean, np.sin(theta)]
            )

        a = directions(sin_phi)
        b = directions(self.dilatancy * sin_phi)
        r = np.full(n, kappa * self.cohesion * cos_phi)
        return a, b, r


@dataclass(frozen=True)
class Joint:
    """Mohr-Coulomb interface between two bodies (docs/method.md, sections 4.3-4.5; eq. 16b-d).

    Strength of a contact pair carrying compression p (compression-positive)
    and shear tau, per unit contact length::

        F1 = tau - p tan(phi) - c <= 0,  F2 = -tau - p tan(phi) - c <= 0,  F3 = -p - T <= 0

    Flow directions h1 = (tan psi, 1), h2 = (tan psi, -1), h3 = (1, 0)
    (normal, tangential) give slip with dilation and opening.

    Args:
        friction_angle: phi in degrees, 0 <= phi < 90 (a value in (0, 1.6), almost always
            radians by mistake, warns).
        cohesion: Peak cohesion c (Pa), >= 0.
        tensile_strength: Peak tensile strength T (Pa), >= 0.
        dilation_angle: psi in degrees, 0 <= psi <= phi (0: no dilation; a value in
            (0, 1.6) warns).
        residual_cohesion: Cohesion once the pair has slipped or opened (default 0).
        residual_tensile_strength: Tensile strength once the pair has slipped or opened
            (default 0).
        normal_stiffness: Optional finite normal stiffness kn (Pa/m); None is rigid, as
            in the paper.
        shear_stiffness: Optional finite shear stiffness ks (Pa/m); None is rigid.

    Raises:
        ValueError: For a constant outside its admissible range.

    Warns:
        UserWarning: For a friction or dilation angle in (0, 1.6) degrees, almost always an
            angle in radians given by mistake (once, when the joint is made).
    """

    friction_angle: float = 0.0
    cohesion: float = 0.0
    tensile_strength: float = 0.0
    dilation_angle: float = 0.0
    residual_cohesion: float = 0.0
    residual_tensile_strength: float = 0.0
    normal_stiffness: float | None = None
    shear_stiffness: float | None = None

    def __post_init__(self) -> None:
        phi = finite_number("friction_angle", self.friction_angle)
        psi = finite_number("dilation_angle", self.dilation_angle)
        if not 0.0 <= phi < 90.0:
            raise ValueError(
                f"friction_angle must be in [0, 90) degrees, got {self.friction_angle!r}"
            )
        if not 0.0 <= psi <= phi:
            raise ValueError(
                f"dilation_angle must be in [0, friction_angle] = [0, {phi}] degrees, "
                f"got {self.dilation_angle!r}"
            )
        for name in (
            "cohesion",
            "tensile_strength",
            "residual_cohesion",
            "residual_tensile_strength",
        ):
            value = finite_number(name, getattr(self, name))
            if value < 0.0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        if self.residual_cohesion > self.cohesion:
            raise ValueError("residual_cohesion must not exceed the peak cohesion")
        if self.residual_tensile_strength > self.tensile_strength:
            raise ValueError("residual_tensile_strength must not exceed the peak tensile_strength")
        for name in ("normal_stiffness", "shear_stiffness"):
            value = getattr(self, name)
            if value is not None and not finite_number(name, value) > 0.0:
                raise ValueError(f"{name} must be > 0 (or None for a rigid joint), got {value!r}")
        object.__setattr__(self, "friction_angle", phi)
        object.__setattr__(self, "dilation_angle", psi)
        warn_if_radians("Joint", "friction_angle", phi)
        warn_if_radians("Joint", "dilation_angle", psi)

    @property
    def friction_coefficient(self) -> float:
        """tan(phi)."""
        return math.tan(math.radians(self.friction_angle))

    @property
    def dilation_coefficient(self) -> float:
        """tan(psi)."""
        return math.tan(math.radians(self.dilation_angle))
