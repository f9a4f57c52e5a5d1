"""What an increment ends with, when it is not an accepted result: typed outcomes.

An accepted increment gives an :class:`~dda_fenicsx.IncrementResult`; a static increment
without equilibrium gives an :class:`IncrementFailure` (the evidence the limit search
reports), and a step to be retried a :class:`StepFailure` (its cause). An LCP that Lemke
cannot solve raises :class:`LCPFailure`; a static analysis that finds no equilibrium sets
:class:`LimitReached`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.condensation import CondensedSystem
from dda_fenicsx.contact import ContactForceElements, ContactPairs
from dda_fenicsx.errors import AnalysisError
from dda_fenicsx.lcp import LCPResult, LCPStatus


class LCPFailure(AnalysisError):
    """Lemke ended without a solution of an increment's LCP.

    Attributes:
        status: The :class:`~dda_fenicsx.LCPStatus` (secondary ray, pivot cap, ...).
        ray: For a secondary ray, the z-part of the unbounded edge (else None).
        system: The condensed system whose LCP failed (set by the analysis).
    """

    def __init__(
        self, message: str, status: LCPStatus, ray: npt.NDArray[np.float64] | None = None
    ) -> None:
        super().__init__(message)
        self.status = status
        self.ray = ray
        self.system: CondensedSystem | None = None


@dataclass(frozen=True)
class LimitReached:
    """No static equilibrium exists at a load factor.

    Attributes:
        load_factor: The load factor that could not be carried.
        last_accepted: The last load factor in equilibrium (None if none was).
        message: "equilibrium lost at load factor ...: interface ... slides".
        interfaces: (body name, body name, "slides" | "opens" | "hinges") of the failing
            interfaces ("hinges": some of its pairs open, the joint rotates).
        plastic_cells: Number of Mohr-Coulomb cells flowing plastically at the failed load
            factor (a collapse mechanism when > 0).
    """

    load_factor: float
    last_accepted: float | None
    message: str
    interfaces: tuple[tuple[str, str, str], ...]
    plastic_cells: int = 0


@dataclass(frozen=True, eq=False)
class IncrementFailure:
    """A static increment without equilibrium: the evidence of the limit search.

    Attributes:
        pairs: The increment's contact pairs.
        delta: Its contact flows (empty if its LCP had no solution).
        history: Its relative out-of-balance force per equilibrium iteration.
        flowing: Its number of plastically flowing cells.
        cause: Why it failed, if not the out-of-balance (e.g. a Lemke ray), or None.
        decided: True when the increment was judged to have no equilibrium (its
            equilibrium iteration stagnated, or its LCP had no solution); False when the
            plastic LCP without pseudo-inertia failed and the retry with pseudo-inertia
            that judges it ran out of its pivot budget: the limit search decides such a
            load factor only if the bracket closes on it
            (:meth:`~dda_fenicsx.StaticAnalysis.steps`).
    """

    pairs: ContactPairs
    delta: npt.NDArray[np.float64]
    history: list[float]
    flowing: int
    cause: str | None
    decided: bool = True


@dataclass(frozen=True)
class StepFailure:
    """A dynamic step that must be retried (halved), with its cause."""

    cause: str

    def __str__(self) -> str:
        return self.cause


@dataclass(frozen=True, eq=False)
class Assembly:
    """An increment's operators on the generalized dofs (paper steps 1-2).

    Attributes:
        pairs: The contact pairs of the increment's search.
        elements: Their contact force elements (G T, T^T C_R, H, strengths, compliance).
        stiffness: K = T^T K T on the configuration at the start of the increment.
        external: The external force T^T F at the increment's load factor (and time).
        internal: The internal force T^T f_int(sigma_t) of the stresses at the start.
        search_seconds: The time the contact search took (s).
    """

    pairs: ContactPairs
    elements: ContactForceElements
    stiffness: scipy.sparse.csr_matrix
    external: npt.NDArray[np.float64]
    internal: npt.NDArray[np.float64]
    search_seconds: float = 0.0


@dataclass(frozen=True, eq=False)
class Solution:
    """An LCP of the increment, solved and recovered (paper steps 3-4, eq. 17-18).

    Attributes:
        system: The condensed system that was solved (its candidate yield planes).
        correction: The displacement correction on the free dofs.
        forces: The contact forces R (normal, shear per pair).
        flows: The contact flows delta (3 per pair).
        multipliers: The plastic multipliers of the system's candidate planes.
        lcp: Lemke's result (None when the LCP was empty).
        pivots: The Lemke pivots spent (over the candidate-set rounds).
    """

    system: CondensedSystem
    correction: npt.NDArray[np.float64]
    forces: npt.NDArray[np.float64]
    flows: npt.NDArray[np.float64]
    multipliers: npt.NDArray[np.float64]
    lcp: LCPResult | None
    pivots: int = 0
