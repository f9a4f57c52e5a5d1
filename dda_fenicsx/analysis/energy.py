"""The energy bookkeeping of a dynamic analysis, step by step (trapezoidal rule).

Kinetic and strain energy, the work of loads, contacts and supports, the plastic, viscous,
frictional and impact dissipation, and the balance error (see
:mod:`dda_fenicsx.analysis.dynamic` and docs/dynamics.md).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.errors import AnalysisError
from dda_fenicsx.sparse_products import matvec

from .outcomes import Assembly, Solution
from .parts import DynamicParts

ENERGY_KEYS = (
    "kinetic",
    "strain",
    "external_work",
    "contact_work",
    "support_work",
    "friction_dissipation",
    "plastic_dissipation",
    "impact_dissipation",
    "viscous_dissipation",
    "balance_error",
    "balance_error_absolute",
)


class EnergyBookkeeping(DynamicParts):
    """The energy bookkeeping of a dynamic analysis (a part of DynamicAnalysis)."""

    def _no_impact(self) -> npt.NDArray[np.float64]:
        """Impact bookkeeping of a step without impact: (dissipation, support work)."""
        return np.zeros(2)

    def _velocity_jump(
        self, M, before: npt.NDArray[np.float64], after: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Energy of a velocity jump by an impulse: (impact dissipation, support work).

        With delta = after - before, the kinetic energy changes by
        (before + after) / 2 . M delta. Its part on the free dofs is the work of the contact
        impulse (minus the impact dissipation); its part on the prescribed dofs is the work
        of the supports' impulse.
        """
        mean = 0.5 * (before + after)
        impulse = M @ (after - before)
        fixed = self.fixed
        on_supports = float(mean[fixed] @ impulse[fixed])
        return np.array([-(float(mean @ impulse) - on_supports), on_supports])

    def _book_impact(self, impact: npt.NDArray[np.float64]) -> None:
        self.energy["impact_dissipation"] += float(impact[0])
        self.energy["support_work"] += float(impact[1])

    def _bookkeeping(
        self,
        assembly: Assembly,
        solved: Solution,
        increment: npt.NDArray[np.float64],
        velocity: npt.NDArray[np.float64],
        start_velocity: npt.NDArray[np.float64],
        C: scipy.sparse.csr_matrix,
        mean_contact_force: npt.NDArray[np.float64],
        plastic_force: npt.NDArray[np.float64],
        dt: float,
    ) -> None:
        """Trapezoidal energy increments of the step (exact for linear elastic bodies).

        ``assembly`` holds the step's pairs, contact force elements, K, f_int(sigma_t) and
        F; ``solved`` its LCP's contact forces R, candidate planes and plastic
        multipliers; ``mean_contact_force`` the generalized contact force over the step,
        ``plastic_force`` C_p Delta lambda, ``C`` the damping matrix.

        The internal work of the step is (f_int(sigma_t) + f_int(sigma_t+dt)) / 2 . Delta U
        with f_int(sigma_t+dt) = f_int(sigma_t) + K Delta U - C_p Delta lambda. Its part
        sum_e |e| sigma_e(t + dt) . Delta eps^p_e is the plastic dissipation; the rest is
        the change of strain energy. The viscous dissipation is Delta U . C (v_t + v_t+dt) / 2
        (Delta U . C Delta U / dt with the contact-stabilized scheme, whose damping force
        is C Delta U / dt).
        """
        pairs, elements, K = assembly.pairs, assembly.elements, assembly.stiffness
        internal, external = assembly.internal, assembly.external
        R, planes, multipliers = solved.forces, solved.system.planes, solved.multipliers
        energy = self.energy
        work = internal @ increment + 0.5 * increment @ matvec(K, increment)
        if self.plastic is not None and planes.size:
            work -= 0.5 * increment @ plastic_force
            stress = self.plastic.stress_after(
                self.generalized.expand(increment), planes, multipliers
            )
            plastic_strain = self.plastic.plastic_strain_increment(planes, multipliers)
            dissipation = float(np.einsum("e,ej,ej->", self.plastic.weight, stress, plastic_strain))
            energy["plastic_dissipation"] += dissipation
            work -= dissipation
        energy["strain"] += float(work)
        if self._damping:
            mean_velocity = increment / dt if self.stabilized else 0.5 * (start_velocity + velocity)
            energy["viscous_dissipation"] += float(increment @ (C @ mean_velocity))
        previous_external = self.state.external_force
        if previous_external is None:  # set when the dynamic analysis starts
            raise AnalysisError("the external force at the start of the step is unknown")
        external_work = float(0.5 * (previous_external + external) @ increment)
        contact_work = float(mean_contact_force @ increment)
        if self.stabilized and len(pairs):
            # the normal force of a rigid pair works only on a pair that closes within the
            # step (R . J G dU, its normal part): the discrete impact, a dissipation
            rigid = pairs.normal_compliance == 0
            closing = 0.5 * R[0::2][rigid] @ matvec(elements.G, increment)[0::2][rigid]
            energy["impact_dissipation"] -= float(closing)
            contact_work -= float(closing)
        energy["external_work"] += external_work
        energy["contact_work"] += contact_work
        self.state.work_scale += abs(external_work) + abs(contact_work)
        if len(pairs):
            slip = matvec(elements.G, increment)[1::2]
            shear = R[1::2] * (0.5 if self.stabilized else 1.0)
            previous = self.state.shear_force.lookup(pairs.key, 0.0)
            mean = shear if self.stabilized else 0.5 * (previous + shear)
            # friction on the segment body acts along t; its work on the relative slip is
            # -tau slip (C_R = G^T J): dissipation is tau slip
            energy["friction_dissipation"] += float(mean @ slip)
            self.state.shear_force = PairTable(pairs.key, shear)

    def _update_balance(self) -> None:
        """The energy balance error, absolute and relative to a reference that cannot vanish.

        The reference is the largest of the work done so far (the sum of the magnitudes of
        each step's work of the loads, contacts and supports), the kinetic energy, the
        strain energy change and the dissipations, and m |g| L (the total mass, gravity,
        and the model size).
        """
        energy = self.energy
        dissipated = (
            energy["plastic_dissipation"]
            + energy["impact_dissipation"]
            + energy["viscous_dissipation"]
        )
        stored = energy["kinetic"] + energy["strain"] + dissipated
        supplied = energy["external_work"] + energy["contact_work"] + energy["support_work"]
        self.state.work_scale += abs(energy["support_work"] - self.state.support_work_booked)
        self.state.support_work_booked = energy["support_work"]
        reference = max(
            self.state.work_scale,
            energy["kinetic"],
            abs(energy["strain"]),
            abs(dissipated),
            self._gravity_scale,
            1e-300,
        )
        energy["balance_error_absolute"] = stored - supplied
        energy["balance_error"] = (stored - supplied) / reference
