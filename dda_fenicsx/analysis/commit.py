"""Step 5 of an increment: the accepted increment updates the state, and its result.

Stress, plastic state, geometry, displacement, contact forces and pair states are updated
on the trial state (:meth:`~dda_fenicsx.analysis.pipeline.IncrementalAnalysis._transaction`
commits it), and the increment's :class:`~dda_fenicsx.IncrementResult` is built.
"""

from __future__ import annotations

import functools
from time import perf_counter

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact import (
    ContactPairs,
    PairState,
)
from dda_fenicsx.plasticity import PlasticResults
from dda_fenicsx.results import (
    ContactResults,
    DeferredValue,
    FieldValues,
    IncrementResult,
    deferred_array,
    deferred_function,
)
from dda_fenicsx.sparse_products import matvec

from .outcomes import Assembly, Solution
from .parts import AnalysisParts


class Commit(AnalysisParts):
    """The update of the state by an accepted increment (a part of IncrementalAnalysis)."""

    @functools.cached_property
    def _vertex_dofs(self) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.integer]]:
        """The geometry nodes that carry a displacement dof block, and their blocks."""
        nodes = np.flatnonzero(self.topology.dof_of_node >= 0)
        return nodes, self.topology.dof_of_node[nodes]

    def _publish(self, result: IncrementResult, line: str | None) -> None:
        """Publish an accepted increment's result once its state is committed."""
        self._pending.append((result, line))

    def _write(self, result: IncrementResult, line: str | None) -> None:
        """Write the result, keep it, and print its progress line."""
        if self._writer is not None and result.increment % self.output_every == 0:
            start = perf_counter()
            self._writer.write(result)
            result.timings["output"] = perf_counter() - start
        self.results.append(result)
        if self.verbose and line:
            print(line, flush=True)

    def _debond(self, pairs, elements, delta, bonded_now) -> bool:
        """Pairs that slipped or opened lose their cohesion and tensile strength.

        Updates ``bonded_now`` and the strengths K^fc in place.

        Returns:
            True if some pair debonded now.
        """
        if not len(pairs):
            return False
        failed = (delta.reshape(-1, 3) > self.state_tolerance).any(axis=1)
        newly = failed & bonded_now
        if newly.any():
            bonded_now &= ~failed
            elements.K_fc.reshape(-1, 3)[newly] = np.column_stack(
                [pairs.residual_cohesion, pairs.residual_cohesion, pairs.residual_tension]
            )[newly]
        return bool(newly.any())

    def _result(self, contacts, reaction, **fields) -> IncrementResult:
        """The accepted increment's result, with copies of the current fields' values."""
        return IncrementResult(
            increment=self.increment,
            load_factor=self.load_factor,
            displacement=deferred_function(FieldValues.of(self.displacement, "displacement")),
            stress=deferred_function(FieldValues.of(self.stress, "stress")),
            contacts=contacts,
            reaction=deferred_array(DeferredValue(self.generalized.distribution(reaction))),
            coordinates=self.state.coordinates.copy() if self.update_geometry else None,
            **self._body_fields,
            **fields,
        )

    def _update_state(
        self,
        load_factor: float,
        assembly: Assembly,
        increment: npt.NDArray[np.float64],
        solution: Solution,
        bonded_now: npt.NDArray[np.bool_],
        *,
        equilibrium: bool = False,
        deformation: npt.NDArray[np.float64] | None = None,
        contact_force: npt.NDArray[np.float64] | None = None,
    ) -> tuple[ContactResults, npt.NDArray[np.float64], PlasticResults | None]:
        """Accept the increment: update stress, plastic state, geometry and pairs (step 5).

        The arrays are on the generalized dofs: ``increment`` is the increment's
        displacement; ``assembly`` holds its pairs, contact force elements, stiffness and
        forces; ``solution`` the pair forces R and flows delta (as reported: the dynamic
        contact-stabilized scheme reports the step's mean force) and the plastic unknowns
        of the final LCP (its system's candidate planes and their multipliers);
        ``bonded_now`` the pairs that keep their bond. With ``equilibrium=True`` (statics) the
        imbalance of the accepted state, f_int(sigma_new) - F - C_R R with f_int assembled
        from the updated stresses on the configuration at t, is kept in
        ``self._imbalance`` (generalized dofs; nonzero at the prescribed dofs: the
        reactions). ``deformation``, if given, is ``increment`` less rigid motions that K
        annihilates (:meth:`StaticAnalysis._deformation`): the reactions and the strains
        are taken from it, free of their round-off. ``contact_force``, if the caller has
        formed it, is C_R R of the solution's forces R (else it is formed here).

        Returns:
            The contact results, the generalized reactions at the prescribed dofs, and
            the plastic results (None without plasticity).
        """
        pairs, elements = assembly.pairs, assembly.elements
        K, internal, external = assembly.stiffness, assembly.internal, assembly.external
        R, delta = solution.forces, solution.flows
        planes, multipliers = solution.system.planes, solution.multipliers
        state = self.state
        state.increment += 1
        state.load_factor = load_factor
        generalized = self.generalized
        reaction = np.zeros(self.num_dofs)
        strained = increment if deformation is None else deformation
        if contact_force is None:
            contact_force = elements.contact_force(R) if len(R) else np.zeros(self.num_dofs)
        residual = internal + matvec(K, strained) - external - contact_force
        plastic_results = None
        if self.plastic is not None:
            residual -= generalized.reduce_vector(self.plastic.internal_force(planes, multipliers))
        reaction[self.fixed] = residual[self.fixed]
        # stress: sigma_{t+dt} = sigma_t + D (eps(Delta U) - Delta eps^p) on the configuration
        # at t (the linear map T: a rigid body's increment has no strain)
        nodal = generalized.expand(increment)
        self._increment_function.x.array[:] = (
            nodal if deformation is None else generalized.expand(deformation)
        )
        for cells, expression in self._stress_expressions:
            self._stress_increment.interpolate(expression, cells0=cells)
        self.stress.x.array[:] += self._stress_increment.x.array
        if self.plastic is not None:
            self.plastic.correct_stress(self.stress, planes, multipliers)
            plastic_results = self.plastic.accept(
                nodal, planes, multipliers, lcp_solves=self._lcp_solves
            )
            state.plastic = self.plastic.state
        state.stress[:] = self.stress.x.array
        # the total displacement (exact rotation of rigid bodies); f_int acts on it through
        # a user's terms (Model.add_form)
        motion = generalized.motion(increment) if self.update_geometry else nodal
        state.displacement += motion
        self.displacement.x.array[:] = state.displacement
        if equilibrium:  # before the geometry moves: the stresses are on the configuration t
            self._imbalance = self._internal_force() - external - contact_force
        # geometry update (vertex dofs)
        if self.update_geometry:
            x = self.model.mesh.geometry.x
            nodes, blocks = self._vertex_dofs
            x[nodes, 0] += motion[2 * blocks]
            x[nodes, 1] += motion[2 * blocks + 1]
            state.coordinates[:] = x
        state.generalized_displacement += increment
        state.contact_force = contact_force
        contacts = self._contact_results(pairs, elements, increment, R, delta, motion)
        state.bonded = state.bonded.merged(pairs.key, bonded_now)
        return contacts, reaction, plastic_results

    def _contact_results(self, pairs, elements, increment, R, delta, motion) -> ContactResults:
        relative = matvec(elements.G, increment).reshape(-1, 2) if len(pairs) else np.zeros((0, 2))
        p, tau = R.reshape(-1, 2).T if len(pairs) else (np.zeros(0), np.zeros(0))
        flows = delta.reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
        state = np.full(len(pairs), PairState.STICK, dtype=np.int8)
        state[(flows[:, 0] > self.state_tolerance) | (flows[:, 1] > self.state_tolerance)] = (
            PairState.SLIP
        )
        state[flows[:, 2] > self.state_tolerance] = PairState.OPEN
        accumulated = self.state.accumulated_slip.lookup(pairs.key, 0.0) + relative[:, 1]
        self.state.accumulated_slip = self.state.accumulated_slip.merged(pairs.key, accumulated)
        # corner pairs (no contact length) have no stress: NaN (a division by NaN, which
        # raises no floating-point warning)
        length = np.where(pairs.tributary > 0, pairs.tributary, np.nan)
        normal_stress, shear_stress = p / length, tau / length
        return ContactResults(
            position=pairs.position + self._point_motion(pairs, motion),
            normal=pairs.normal,
            normal_force=p,
            shear_force=tau,
            normal_stress=normal_stress,
            shear_stress=shear_stress,
            state=state,
            slip=relative[:, 1],
            accumulated_slip=accumulated,
            opening=pairs.gap + relative[:, 0],
            tributary=pairs.tributary,
            point_body=pairs.point_body,
            segment_body=pairs.segment_body,
            segment_facet=self.topology.facet_index[pairs.segment_facet],
            point_dof=pairs.point_dof,
        )

    @staticmethod
    def _point_motion(
        pairs: ContactPairs, motion: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """The nodal motion of the pairs' points."""
        blocks = pairs.point_dof
        return np.column_stack([motion[2 * blocks], motion[2 * blocks + 1]])
