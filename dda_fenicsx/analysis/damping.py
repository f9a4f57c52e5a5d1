"""Rayleigh damping of the bodies of a dynamic analysis: C = a_M M + a_K K per group."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx._checks import finite_number, positive_number

from .parts import DynamicParts


@dataclasses.dataclass(frozen=True)
class RayleighDamping:
    """Rayleigh damping C = a_M M + a_K K, given by a critical damping ratio.

    The damping ratio of a mode of angular frequency omega is
    zeta(omega) = a_M / (2 omega) + a_K omega / 2. ``kind`` chooses which part is used:

    * ``"stiffness"`` (default): a_K = 2 zeta / omega_1, a_M = 0; the ratio grows with the
      frequency, so the fast (e.g. contact rocking) modes are damped most;
    * ``"mass"``: a_M = 2 zeta omega_1, a_K = 0 (it also damps rigid-body motion);
    * ``"rayleigh"``: the ratio ``zeta`` at both ``frequency`` and ``upper_frequency``,
      a_M = 2 zeta omega_1 omega_2 / (omega_1 + omega_2), a_K = 2 zeta / (omega_1 + omega_2).

    Rigid bodies have no stiffness: only mass-proportional damping acts on them.

    Args:
        ratio: The critical damping ratio zeta at ``frequency`` (0.03 for 3 %), >= 0.
        frequency: The frequency f_1 (Hz, omega_1 = 2 pi f_1), > 0.
        kind: ``"stiffness"``, ``"mass"`` or ``"rayleigh"``.
        upper_frequency: f_2 > f_1 (Hz) for ``kind="rayleigh"``.
        bodies: Names of the damped bodies; None damps every body.

    Example::

        damping = dda.RayleighDamping(ratio=0.03, frequency=400.0)  # 3 % at 400 Hz
        run = dda.DynamicAnalysis(model, 1e-4, newmark="contact-stabilized", damping=damping)
    """

    ratio: float
    frequency: float
    kind: Literal["stiffness", "mass", "rayleigh"] = "stiffness"
    upper_frequency: float | None = None
    bodies: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        ratio = finite_number("damping ratio", self.ratio)
        if ratio < 0:
            raise ValueError(f"the damping ratio must be >= 0, got {self.ratio!r}")
        frequency = positive_number("damping frequency (Hz)", self.frequency)
        if self.kind not in ("stiffness", "mass", "rayleigh"):
            raise ValueError(
                f"damping kind must be 'stiffness', 'mass' or 'rayleigh', got {self.kind!r}"
            )
        if self.kind == "rayleigh":
            if self.upper_frequency is None:
                raise ValueError("kind='rayleigh' needs upper_frequency (Hz), > frequency")
            upper = positive_number("upper_frequency (Hz)", self.upper_frequency)
            if upper <= frequency:
                raise ValueError(
                    f"upper_frequency ({upper:g} Hz) must be above frequency ({frequency:g} Hz)"
                )
            object.__setattr__(self, "upper_frequency", upper)
        bodies = self.bodies
        if isinstance(bodies, str):
            bodies = (bodies,)
        object.__setattr__(self, "ratio", ratio)
        object.__setattr__(self, "frequency", frequency)
        object.__setattr__(self, "bodies", None if bodies is None else tuple(bodies))

    @property
    def coefficients(self) -> tuple[float, float]:
        """(a_M, a_K) of C = a_M M + a_K K."""
        omega = 2.0 * math.pi * self.frequency
        if self.kind == "stiffness":
            return 0.0, 2.0 * self.ratio / omega
        if self.kind == "mass":
            return 2.0 * self.ratio * omega, 0.0
        if self.upper_frequency is None:  # refused by __post_init__
            raise ValueError("kind='rayleigh' needs upper_frequency (Hz), > frequency")
        upper = 2.0 * math.pi * self.upper_frequency
        return (
            2.0 * self.ratio * omega * upper / (omega + upper),
            2.0 * self.ratio / (omega + upper),
        )


class Damping(DynamicParts):
    """The damping matrix of a dynamic analysis (a part of DynamicAnalysis)."""

    def _damped_dofs(self, damping) -> list[tuple[RayleighDamping, npt.NDArray[np.bool_]]]:
        """Each damping with the mask of the generalized dofs of the bodies it damps."""
        if damping is None:
            return []
        if isinstance(damping, RayleighDamping):
            entries = [damping]
        elif isinstance(damping, Sequence) and not isinstance(damping, str):
            entries = list(damping)
        else:
            raise TypeError(
                "damping must be a dda.RayleighDamping (e.g. RayleighDamping(ratio=0.05, "
                f"frequency=100.0)) or a list of them, got {damping!r}"
            )
        damped = []
        for entry in entries:
            if not isinstance(entry, RayleighDamping):
                raise TypeError(
                    f"damping must be a dda.RayleighDamping or a list of them, got {entry!r}"
                )
            names = list(self.model.bodies) if entry.bodies is None else list(entry.bodies)
            tags = [self.model.body_tag(name) for name in names]
            damped.append((entry, np.isin(self.generalized.body_of_dof, tags)))
        return damped

    def _damping_matrix(self, M, K):
        """Rayleigh damping C = a_M M_b + a_K K_b on the damped bodies' dofs.

        Without damping, one empty matrix of M's shape, the same object at every call.
        """
        if not self._damping:
            empty = self._no_damping
            if empty is None or empty.shape != M.shape:
                empty = self._no_damping = scipy.sparse.csr_matrix(M.shape)
            return empty
        C = scipy.sparse.csr_matrix(M.shape)
        for damping, mask in self._damping:
            restrict = scipy.sparse.diags(mask.astype(float))
            mass, stiffness = damping.coefficients
            C = C + restrict @ (mass * M + stiffness * K) @ restrict
        return C.tocsr()
