"""The contact-stabilized scheme's projections: the predictor and the plastic impact.

The predicted position u_t + dt v_t is projected onto the admissible set in the mass norm
(Deuflhard, Krause & Ertel 2008), and the pairs that closed within a step and still approach
get a perfectly plastic impact, a frictionless velocity projection (docs/dynamics.md).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact import ContactPairs
from dda_fenicsx.errors import AnalysisError
from dda_fenicsx.lcp import LCPBasis

from .outcomes import LCPFailure
from .parts import DynamicParts

_IMPACT_ROUNDS = 8
"""Largest number of active-set rounds of the end-of-step impact projection."""


def frictionless(pairs: ContactPairs) -> ContactPairs:
    """The same pairs as pure non-penetration constraints (no friction, cohesion, stiffness).

    Used by the contact-stabilized predictor, a projection onto the admissible set.
    """
    zero = np.zeros(len(pairs))
    return dataclasses.replace(
        pairs,
        friction=zero,
        dilation=zero,
        cohesion=zero,
        tension=zero,
        residual_cohesion=zero,
        residual_tension=zero,
        normal_compliance=zero,
        shear_compliance=zero,
    )


def _select_pairs(pairs: ContactPairs, mask: npt.NDArray[np.bool_]) -> ContactPairs:
    """The pairs where ``mask`` is True (every per-pair array restricted)."""
    return dataclasses.replace(
        pairs,
        **{item.name: getattr(pairs, item.name)[mask] for item in dataclasses.fields(pairs)},
    )


class ContactStabilized(DynamicParts):
    """The predictor and impact projections of a dynamic analysis (a part of DynamicAnalysis)."""

    def _predict(self, pairs, M, increment, dt, where, timings):
        """The contact-stabilized predictor: u_t + dt v_t projected in the mass norm.

        The projection is the LCP of the normal forces alone
        (:class:`~dda_fenicsx.condensation.NormalForceCondensedSystem`), warm-started from
        the last step's; where Lemke does not solve it to tolerance (a degenerate LCP of
        many redundant pairs), the full force-based LCP of the same frictionless pairs is
        solved instead.

        Returns:
            (the projection's condensed system, the projected increment).
        """
        projection, predicted, basis = self._frictionless_projection(
            pairs, M, dt * self.velocity, increment, dt, where, timings
        )
        self.state.predictor_basis = self._basis_table(pairs, projection, basis)
        return projection, predicted

    def _frictionless_projection(
        self, pairs, M, guess, increment, dt, where, timings=None, factor=None, warm=True
    ):
        """Project ``guess`` in the mass norm onto the frictionless constraints of ``pairs``.

        The normal-force LCP first
        (:class:`~dda_fenicsx.condensation.NormalForceCondensedSystem`, warm-started from
        the predictor's last basis if ``warm``); where Lemke does not solve that
        degenerate LCP to tolerance, the full force-based LCP of the same pairs.

        Returns:
            (the condensed system, the projected increment, the LCP's basis or None).

        Raises:
            LCPFailure: If the full LCP fails too.
        """
        elements = self._contact_elements(frictionless(pairs))
        for normal_only in (True, False):
            system = self._condense(
                M / dt**2,
                elements,
                np.zeros(0, int),
                factor=factor,
                pairs=pairs,
                frictionless=normal_only,
            )
            start = time.perf_counter()
            basis = self._warm_basis(pairs, system, self.state.predictor_basis) if warm else None
            try:
                projected, solved = self._project(
                    system, elements, M, guess, increment, dt, where, basis
                )
            except LCPFailure:
                if not normal_only:
                    raise
                continue
            finally:
                if timings is not None:
                    self._add_timings(timings, system)
                    timings["lcp"] += time.perf_counter() - start
            return system, projected, solved
        raise AssertionError("unreachable: the full LCP raises its failure")

    def _project(
        self, system, elements, M, guess, increment, dt, where, basis: LCPBasis | None = None
    ) -> tuple[npt.NDArray[np.float64], LCPBasis | None]:
        """Project a displacement increment onto the admissible set in the mass norm.

        Returns the increment closest to ``guess`` in the norm of M among those that satisfy
        the frictionless non-penetration constraints of ``elements`` (prescribed dofs take
        their values from ``increment``): the Deuflhard-Krause-Ertel predictor; and the
        basis of its LCP (None without pairs), which warm-starts the next step's
        projection from ``basis``.
        """
        solved = self._solve_lcp(
            system,
            elements,
            (M @ (guess - increment))[self.free] / dt**2,
            increment,
            basis,
            where + ", contact-stabilized predictor",
        )
        projected = increment.copy()
        projected[self.free] += solved.correction
        return projected, solved.lcp.basis if solved.lcp is not None else None

    def _stop_approach(self, projection, pairs, elements, M, increment, velocity, dt, where):
        """Remove the approach velocity at the pairs that closed within the step.

        A pair that closed within the step (open at t, its gap within the state tolerance
        at t + dt, rigid joint) whose normal relative velocity still points into the contact
        gets a perfectly plastic impact:
        the velocity is projected, in the mass norm and without friction, onto the
        velocities that do not approach at the closed pairs (with the predictor's
        factorization of the mass). The projection is solved on the approaching pairs
        first; closed pairs that the projected velocity makes approach join, and it is
        solved again (an active set: pairs left out carry no impulse and do not
        approach). This keeps each LCP small and its q away from zero (a wall of resting
        blocks has hundreds of closed pairs, a few of them approaching). Without it, the
        velocity of a block that landed within the step would keep its approach until the
        next step's predictor.

        Returns:
            (the corrected velocity, the impact bookkeeping of the projection).

        Raises:
            AnalysisError: If a projection's LCP fails, or the active set does not settle.
        """
        if not len(pairs):
            return velocity, self._no_impact()
        gap = pairs.gap + (elements.G @ increment)[0::2]
        closed = (gap <= self.state_tolerance) & (pairs.normal_compliance == 0)
        fixed_part = np.zeros(self.num_dofs)
        fixed_part[self.fixed] = dt * velocity[self.fixed]
        corrected = velocity
        active = np.zeros(len(pairs), dtype=bool)
        # the impacts: pairs that closed within the step (the approach left at pairs closed
        # since the start is removed by the next step's predictor); the pairs closed before
        # join if the projection makes them approach
        candidates = closed & (pairs.gap > self.state_tolerance)
        for _ in range(_IMPACT_ROUNDS):
            moving_in = (elements.G @ corrected)[0::2] * dt < -self.state_tolerance
            approaching = moving_in & (candidates if not active.any() else closed)
            if not (approaching & ~active).any():
                return corrected, self._velocity_jump(M, velocity, corrected)
            active |= approaching
            subset = _select_pairs(pairs, active)
            subset = dataclasses.replace(subset, gap=np.zeros(int(active.sum())))
            _, projected, _ = self._frictionless_projection(
                subset,
                M,
                dt * velocity,
                fixed_part,
                dt,
                where + ", impact",
                factor=projection.factor,
                warm=False,
            )
            corrected = projected / dt
        raise AnalysisError(
            f"{where}: the impact projection found no stable set of approaching pairs in "
            f"{_IMPACT_ROUNDS} rounds"
        )
