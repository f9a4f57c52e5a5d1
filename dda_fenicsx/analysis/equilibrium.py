"""Static equilibrium of bodies held by contacts: pseudo-inertia and its iteration.

A = K + c M_1 makes the increment solvable when supports leave rigid modes free; the
increment is iterated on the out-of-balance force until it vanishes, so the answer does not
depend on c (docs/method.md, section 5). This module holds the pieces of that iteration:
the scaling of c, the split solves of floating FE bodies' rigid modes, Aitken's
extrapolation and the round-off floor of the out-of-balance.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse
from dolfinx import fem

from dda_fenicsx.condensation import (
    FloatingBody,
    RigidModeSolver,
)
from dda_fenicsx.contact import (
    ContactPairs,
)

from .parts import StaticParts, body_material
from .supports import rigid_modes

PSEUDO_INERTIA = 1e-4
"""c = PSEUDO_INERTIA * E_ref / area of each floating body, E_ref the smallest Young's
modulus among the body and the bodies in contact with it, directly or through others
(see the module docstring and :meth:`StaticAnalysis._scale_pseudo_inertia`)."""


RETRY_INERTIA = 50.0
"""An increment whose LCP fails numerically is solved again with c RETRY_INERTIA times
larger (:meth:`StaticAnalysis._solve_increment`): the rigid modes' part 1 / (c m) of W is
closer to the contacts' compliance. Measured on an FE block 1e6 times stiffer than its
base: cond(M) 9e11 fails (error 3.2e-12 > tol 1.9e-12); 10 to 200 times larger c converge
in 4 to 5 iterations (not the default: it slows soft modes, a Hertz cylinder stalls)."""


ROUND_OFF_FLOOR = 10.0
"""A stagnating equilibrium iteration has converged if its relative out-of-balance is below
ROUND_OFF_FLOOR times the round-off floor estimated for the increment (the rounding error
bound of F - f_int - K dU, :meth:`StaticAnalysis._round_off_floor`)."""


EXTRAPOLATION_ALIGNMENT = 0.99
"""Two consecutive equilibrium corrections this aligned (cosine) are extrapolated (Aitken,
:meth:`StaticAnalysis._extrapolate`)."""


PLASTIC_PIVOT_BUDGET = 2.0
"""A static plastic increment without pseudo-inertia gets Lemke pivots (over all its
rounds of the candidate set) up to PLASTIC_PIVOT_BUDGET times the last plastic
increment's (or its basis changes, if more: an increment solved by block exchanges,
:mod:`~dda_fenicsx.lcp.block_pivoting`, takes few pivots or none), at least
:data:`PLASTIC_PIVOT_MINIMUM`; past them the retry with
pseudo-inertia on every body solves it (it decides a failed plastic increment anyway).
Past a limit load the path without pseudo-inertia is long (on the P2 vertical cut of
``benchmarks/bench_vertical_cut.py``: 3,000-10,000 pivots over 4 rounds, 77-157 s,
against 400-1,300 pivots for the accepted increments next to the limit)."""

PLASTIC_PIVOT_MINIMUM = 500
"""The smallest pivot budget of a static plastic increment (:data:`PLASTIC_PIVOT_BUDGET`)."""


PLATEAU_RATIO = 0.9
"""An out-of-balance that falls by less than this factor per iteration, three iterations
in a row with unchanged joint strengths, has stopped decreasing (no static equilibrium)."""


class EquilibriumIteration(StaticParts):
    """The pseudo-inertia equilibrium iteration of a static analysis (a part of StaticAnalysis)."""

    def _scale_pseudo_inertia(
        self, pairs: ContactPairs, coefficient: fem.Function, names: list[str]
    ) -> None:
        """Set c = PSEUDO_INERTIA * E_ref / area on the cells of the bodies ``names``.

        E_ref is the smallest Young's modulus among the body and the bodies it is in
        contact with, directly or through others (the connected part of the graph of the
        increment's pairs). A stiff block on a soft base thus gets a pseudo-mass scaled by
        the base it rests on: with c ~ E_block, each iteration would cut the out-of-balance
        only by c m / (c m + k_base) ~ 1.

        Args:
            pairs: The increment's contact pairs.
            coefficient: The DG0 coefficient of the pseudo-mass form (set in place).
            names: The bodies that get pseudo-inertia.
        """
        index_of_tag, count, group_of_body = self._contact_groups(pairs)
        modulus = np.array([body_material(body).E for body in self.model.bodies.values()])
        smallest = np.full(count, np.inf)
        np.minimum.at(smallest, group_of_body, modulus)
        reference = smallest[group_of_body]
        for name in names:
            body = self.model.bodies[name]
            E_ref = reference[index_of_tag[body.tag]]
            coefficient.x.array[body.cells] = PSEUDO_INERTIA * E_ref / self._body_area[name]

    def _fe_rigid_modes(
        self,
    ) -> list[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]]:
        """Orthonormal bases of the rigid motions of the floating FE bodies (current geometry).

        Returns:
            Per floating FE body: its generalized dofs (2n,), a (2n x 3) orthonormal
            basis Q of its translations and rotation about its centroid, and three of its
            dofs that hold these statically determinately (both components of the node
            farthest from the centroid, and of the node farthest from that one the
            component across the line joining them).
        """
        if not self._floating_fe:
            return []
        generalized = self.generalized
        position = np.full(self.num_nodal_dofs, -1, dtype=np.int64)
        position[generalized.fe_dofs] = np.arange(len(generalized.fe_dofs))
        coordinates = self.V.tabulate_dof_coordinates()[:, :2]
        bases = []
        for body in self._floating_fe:
            blocks = np.unique(self.V.dofmap.list[body.cells].ravel())
            x, modes = rigid_modes(coordinates[blocks])
            dofs = position[np.column_stack([2 * blocks, 2 * blocks + 1]).ravel()]
            first = int(np.argmax(np.linalg.norm(x, axis=1)))
            arm = x - x[first]
            second = int(np.argmax(np.linalg.norm(arm, axis=1)))
            across = 1 if abs(arm[second, 0]) >= abs(arm[second, 1]) else 0
            clamps = dofs[[2 * first, 2 * first + 1, 2 * second + across]]
            bases.append((dofs, np.linalg.qr(modes)[0], clamps))
        return bases

    def _rigid_mode_solver(self, K, pseudo_mass) -> RigidModeSolver | None:
        """The solver of A with the floating FE bodies' pseudo-inertia on their rigid modes.

        A = K + c Pi on those bodies, Pi = M Q (Q^T M Q)^{-1} Q^T M (rank 3; see
        :class:`~dda_fenicsx.condensation.RigidModeSolver`); their pseudo-mass c M (of
        the form) gives c M Q. Their blocks of A are K otherwise: the deformation modes
        are not perturbed by c, and the solves are as accurate as those of a supported
        body (with c M, the solves of an FE block 1e6 times stiffer than its base carry
        relative errors of eps cond(A) ~ 1e-4). Rigid bodies and DDA blocks keep c M (T^T
        M T, their rigid modes only); so does a floating FE body with prescribed dofs.

        Returns:
            The solver, or None when there is no such body (A is factorized as it is).
        """
        free = self.free
        position = np.full(self.num_dofs, -1, dtype=np.int64)
        position[free] = np.arange(len(free))
        bodies, split = [], np.zeros(self.num_dofs, dtype=bool)
        for dofs, Q, clamps in self._rigid_basis:
            if (position[dofs] < 0).any():
                continue
            inertia = np.asarray(pseudo_mass[dofs][:, dofs] @ Q)
            if not np.any(inertia):
                continue
            bodies.append(FloatingBody(position[dofs], Q, inertia, position[clamps]))
            split[dofs] = True
        if not bodies:
            return None
        mask = scipy.sparse.diags((~split).astype(float))
        A = (K + mask @ pseudo_mass @ mask).tocsr()
        return RigidModeSolver(A[free][:, free].tocsr(), bodies, **self._solver)

    def _deformation(self, increment: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The increment less the rigid motion of each floating FE body: K dU = K (dU - Q Q^T dU).

        A body's stiffness annihilates its rigid motions, so this changes K dU only by
        round-off: the eps |K| |Q Q^T dU| that the rigid motion of a stiff block (its
        settlement into a soft base, times its stiffness) would add, 2e-5 of the load
        for E_block / E_base = 1e9. The strains (the stress update) are taken from it too.
        The equilibrium iteration passes it the deformation accumulated from the split
        solves (:meth:`~dda_fenicsx.condensation.RigidModeSolver.solve_split`), not the
        increment: removing the rigid motion from the increment would leave its rounding
        errors, eps |Q Q^T dU| (a residual of 4e-6 at 1e9, 4e-9 at 1e6, measured).
        """
        if not self._rigid_basis:
            return increment
        result = increment.copy()
        for dofs, Q, _ in self._rigid_basis:
            result[dofs] -= Q @ (Q.T @ increment[dofs])
        return result

    def _exact_rigid_modes(self, K, internal):
        """Zero the rows and columns of K and f_int on rigid-body dofs (u0, v0, theta).

        The rigid motion of a rigid body or DDA block strains nothing, so these entries of
        T^T K T and T^T f_int vanish; computed, they are round-off of order eps E per
        unit motion, a spurious stiffness of the body's rigid modes. For a stiff block on
        a soft base (E_block / E_base = 1e9) it competes with the base's stiffness and
        spoils the contact forces (a base reaction off by 2e-7 of the weight).

        Bodies with a user's stiffness term (:meth:`dda_fenicsx.Model.add_form`, e.g. an
        elastic foundation) keep theirs: the term may act on their rigid motion.

        Returns:
            (K, f_int) with those entries zero (the same objects for FE bodies only).
        """
        # a user's term (Model.add_form) can hold a body's rigid motion: kept
        held = {self.model.body_name(tag) for tag in self._held_by_terms}
        reduced = [body for body in self.generalized.reduced if body.name not in held]
        if not reduced:
            return K, internal
        rigid = np.concatenate([np.arange(body.offset, body.offset + 3) for body in reduced])
        keep = np.ones(self.num_dofs)
        keep[rigid] = 0.0
        mask = scipy.sparse.diags(keep)
        internal = internal.copy()
        internal[rigid] = 0.0
        return (mask @ K @ mask).tocsr(), internal

    @staticmethod
    def _same_basis(active, system, before) -> bool:
        """True if an iteration had the LCP basis and system of the one ``before``."""
        _, previous_active, previous_system = before
        if system is not previous_system or (active is None) != (previous_active is None):
            return False
        return active is None or bool(np.array_equal(active, previous_active))

    def _extrapolate(self, increment, correction, active, system, last, strained=None) -> bool:
        """Aitken's extrapolation of the equilibrium iteration along its slowest mode.

        With the same LCP basis (the same stick, slip and open pairs and flowing planes)
        in two consecutive iterations, the pseudo-inertia iteration is affine, its error
        multiplied each time by B = (A_c)^{-1} c M_1 (A_c the condensed A), with
        eigenvalues c m / (c m + k) in [0, 1). Once one mode dominates (a soft rocking
        mode, a stiff block on a soft base), the corrections decrease geometrically,
        d_k = rho d_{k-1}, and the rest of the series is sum_{j>k} d_j = rho / (1 - rho)
        d_k: it is added to the increment (in place). The answer is the fixed point
        still (the next iteration measures its out-of-balance; a changed basis is
        corrected by the next LCP); only the number of iterations changes. A plateau
        (rho ~ 1: no static equilibrium) is not extrapolated.

        Args:
            increment: The increment's generalized displacement (updated in place).
            correction: d_k on the free dofs.
            active: The LCP basis of d_k (None: no LCP).
            system: The condensed system of d_k.
            last: (d_{k-1}, its basis, its system), or None.
            strained: (the increment's deformation, that of d_k), the first extrapolated
                alike (in place), or None.

        Returns:
            True if the increment was extrapolated.
        """
        if last is None or not self._same_basis(active, system, last):
            return False
        previous = last[0]
        norms = float(np.linalg.norm(correction)) * float(np.linalg.norm(previous))
        if norms == 0.0:
            return False
        rho = float(correction @ previous) / float(previous @ previous)
        if float(correction @ previous) / norms < EXTRAPOLATION_ALIGNMENT or not (
            0.0 < rho <= 1.0 - 1e-6
        ):
            return False
        increment[self.free] += rho / (1.0 - rho) * correction
        if strained is not None:
            strained[0][self.free] += rho / (1.0 - rho) * strained[1]
        return True

    def _round_off_floor(self, absolute_K, increment, external, internal, elements, R, scale):
        """The relative out-of-balance that round-off alone leaves in an increment.

        The out-of-balance F - f_int - K dU is computed with rounding errors bounded by
        gamma_n (|F| + |f_int| + |K| |dU| + |C_R| |R|), gamma_n = n eps (n the largest
        number of entries in a row of K, eps the machine epsilon; Higham, Accuracy and
        Stability of Numerical Algorithms, eq. 3.5), and a backward-stable solve adds
        errors of the same form. Where |K| |dU| exceeds the loads by orders of magnitude
        (a stiff FE block on a soft base: its rigid motion times its stiffness), this
        floor exceeds any fixed tolerance. ``increment`` is the deformation (the rigid
        motions of floating FE bodies apart, see :meth:`_deformation`): with the rigid
        settlement of a stiff FE block in |dU| the bound would be eps E_block times it,
        2e-6 of the load at E_block / E_base = 1e9, where the split solves
        (RigidModeSolver) reach 2.5e-14. Measured plateau: 1e-12 under a bound of 5e-11
        (graded Hertz mesh, 100:1).

        Returns:
            gamma_n || (|F| + |f_int| + |K| |dU| + |C_R| |R|) on the free dofs || / scale.
        """
        free = self.free
        rows = int(np.diff(absolute_K.indptr).max()) if absolute_K.nnz else 1
        gamma = rows * np.finfo(float).eps
        magnitude = np.abs(external) + np.abs(internal) + absolute_K @ np.abs(increment)
        if len(R):
            magnitude += abs(elements.C_R) @ np.abs(R)
        return float(gamma * np.linalg.norm(magnitude[free]) / scale)
