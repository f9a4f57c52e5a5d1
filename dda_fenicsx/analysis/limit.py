"""Limit loads: the report of lost equilibrium and the collapse-mechanism warning.

When no static equilibrium exists at a load factor, the static analysis brackets the limit
by halving the load step (:meth:`~dda_fenicsx.StaticAnalysis.steps`) and reports which
interfaces slide, open or hinge and how many cells flow (:class:`LimitReached`). An
accepted plastic increment that responds like a mechanism is warned about.
"""

from __future__ import annotations

import warnings

import numpy as np

from dda_fenicsx.materials import MohrCoulomb

from .outcomes import IncrementFailure, LimitReached
from .parts import StaticParts

MECHANISM_STIFFNESS = 1e-2
"""A plastic increment whose secant stiffness falls below this fraction of the first
increment's is a collapse mechanism (a warning, :meth:`StaticAnalysis._check_mechanism`).
Measured on a P1 strip footing under load control: a locking unstructured mesh keeps
1.5e-3 to 6e-3 of it past the exact limit (all cells flowing); a crossed-diagonal mesh has
0.08 at 97 % of its limit, 1e-9 at the limit."""


MECHANISM_JUMP = 1e-2
"""... or below this fraction of the previous increment's (its displacement grows by orders
of magnitude for a similar load step)."""


MAX_HALVINGS = 60
"""Halvings of the load step at most in one limit search (:meth:`StaticAnalysis.steps`)."""


ZERO_BRACKET = 1e-6
"""A limit search whose failed load factor falls below this fraction of the first failed
one has found no equilibrium even at load factor ~0 (:meth:`StaticAnalysis.steps`)."""


class LimitSearch(StaticParts):
    """The limit report and mechanism check of a static analysis (a part of StaticAnalysis)."""

    def _report_limit(
        self,
        load_factor: float,
        failure: IncrementFailure,
        *,
        first_failed: float | None = None,
        halvings: int = 0,
        unresolved: bool = False,
    ) -> None:
        """Set :attr:`limit` from the failed increment at ``load_factor`` (and print it).

        Args:
            load_factor: The smallest failed load factor of the search.
            failure: The evidence of that failed increment (its pairs, flows, out-of-balance
                history, flowing cells and cause).
            first_failed: The load factor whose failure started the search.
            halvings: How many times the load step was halved.
            unresolved: The search stopped (:data:`MAX_HALVINGS`, or no load factor
                between the bracket's ends) before the bracket reached ``limit_tolerance``.
        """
        pairs, delta, history = failure.pairs, failure.delta, failure.history
        flowing, cause = failure.flowing, failure.cause
        first_failed = load_factor if first_failed is None else first_failed
        flows = delta.reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
        if flows.shape[0] != len(pairs):  # no solution at all (a Lemke ray)
            flows = np.zeros((len(pairs), 3))
        sliding = (flows[:, 0] > self.state_tolerance) | (flows[:, 1] > self.state_tolerance)
        opening = flows[:, 2] > self.state_tolerance
        interfaces = []
        for a, b in sorted(
            {
                tuple(sorted((int(i), int(j))))
                for i, j in zip(pairs.point_body, pairs.segment_body, strict=True)
            }
        ):
            mask = ((pairs.point_body == a) & (pairs.segment_body == b)) | (
                (pairs.point_body == b) & (pairs.segment_body == a)
            )
            names = (self.model.body_name(a), self.model.body_name(b))
            if sliding[mask].any():
                interfaces.append((*names, "slides", int(sliding[mask].sum()), int(mask.sum())))
            elif opening[mask].all():
                interfaces.append((*names, "opens", int(opening[mask].sum()), int(mask.sum())))
            elif opening[mask].any():  # part of the joint opens: it rotates about the rest
                interfaces.append((*names, "hinges", int(opening[mask].sum()), int(mask.sum())))
        parts = [f"interface {a}-{b} {verb} ({n} of {m} pairs)" for a, b, verb, n, m in interfaces]
        if flowing:
            parts.insert(0, f"plastic flow in {flowing} cells (a collapse mechanism)")
        described = "; ".join(parts) or "no interface state change"
        last = self.load_factor if self.increment else None
        evidence = (
            cause
            if cause is not None
            else f"out-of-balance stayed at {history[-1]:.2e} of the load after "
            f"{len(history)} iterations"
            if history
            else "no equilibrium iteration ran"
        )
        headline = "limit load reached" if flowing or cause else "equilibrium lost"
        if last is not None:
            message = (
                f"{headline} at load factor {load_factor:.6g}: {described}. "
                f"No static equilibrium exists there ({evidence}); the last "
                f"accepted load factor is {last:.6g}"
            )
            if unresolved:
                message += (
                    f" (the search stopped after {halvings} halvings of the load step, with "
                    f"the limit bracketed to {abs(load_factor - last) / abs(load_factor):.1e} "
                    "relative, not to limit_tolerance)"
                )
        elif halvings == 0:  # the first increment failed, no search (or at load factor 0)
            message = (
                f"the first increment (load factor {load_factor:.6g}) has no static "
                f"equilibrium: {described} ({evidence}). No load factor was accepted: check "
                f"the supports, the joints' strengths and the dead loads (gravity, and "
                "tractions with scaled=False, act in full at every load factor)"
            )
        else:
            message = (
                f"the first increment (load factor {first_failed:.6g}) has no static "
                f"equilibrium, nor has any of {halvings} smaller load factors down to "
                f"{load_factor:.3g}: no equilibrium even at load factor ~0 ({described}; "
                f"{evidence}). No load factor was accepted: check the supports, the gravity "
                "and the dead loads (gravity acts in full at every load factor unless "
                "model.gravity(..., scaled=True); so do tractions with scaled=False)"
            )
        self.limit = LimitReached(
            load_factor,
            last,
            message,
            tuple((a, b, v) for a, b, v, _, _ in interfaces),
            plastic_cells=flowing,
        )
        if self.verbose:
            print(message, flush=True)

    def _check_mechanism(
        self, previous_load_factor, load_factor, external, increment, plastic
    ) -> None:
        """Warn when an accepted plastic increment responds like a collapse mechanism.

        Under load control the secant stiffness of an increment, k = ||dF|| / ||dU|| on
        the free dofs (dF the change of the loads), falls towards 0 at a collapse load.
        On a mesh that locks (constant-strain triangles not crossed-diagonal) the LCP
        may still be solvable past the exact limit: the increment is accepted with a
        displacement orders of magnitude larger than before. This warns (once) when k
        falls below MECHANISM_STIFFNESS times the first increment's k, or below
        MECHANISM_JUMP times the previous increment's, while cells flow. Increments with
        prescribed displacements are not judged (their loads need not change).
        """
        free = self.free
        if self._mechanism_warned or np.any(increment[self.fixed] != 0.0):
            return
        load_change = float(np.linalg.norm((external - self._loads(previous_load_factor))[free]))
        motion = float(np.linalg.norm(increment[free]))
        if load_change == 0.0 or motion == 0.0:
            return
        stiffness = load_change / motion
        state = self.state
        previous = state.previous_stiffness
        state.previous_stiffness = stiffness
        if state.first_stiffness is None:
            state.first_stiffness = stiffness
            return
        flowing = int((plastic.per_cell(plastic.zone, "max")[1] == 2).sum())
        falls = stiffness < MECHANISM_STIFFNESS * state.first_stiffness
        jumps = previous is not None and stiffness < MECHANISM_JUMP * previous
        if not flowing or not (falls or jumps):
            return
        self._mechanism_warned = True
        advice = (
            ""
            if self._crossed_mesh
            else " The Mohr-Coulomb mesh is not crossed-diagonal: constant-strain triangles "
            "lock under plastic flow and can carry loads past the true limit; use a "
            "crossed-diagonal mesh (dda.geometry.strip_footing builds them)."
        )
        relative = stiffness / state.first_stiffness
        message = (
            f"increment {self.increment} (load factor {load_factor:.6g}) responds like a "
            f"collapse mechanism although its LCP was solved: {flowing} cells flow and its "
            f"stiffness ||dF|| / ||dU|| is {relative:.1e} of the first increment's"
            + (f" ({stiffness / previous:.1e} of the previous one's)" if previous else "")
            + f"; the load may be past the limit load.{advice}"
        )
        warnings.warn(message, UserWarning, stacklevel=4)
        if self.verbose:
            print(f"warning: {message}", flush=True)

    def _crossed_diagonal_mesh(self) -> bool:
        """True if the Mohr-Coulomb bodies' triangles are crossed-diagonal.

        In a crossed-diagonal mesh every quadrilateral is split by its two diagonals:
        its centre vertex has four triangles and its four neighbours lie pairwise on
        straight lines through it. The mesh is taken as crossed when such centres
        account for (4 each) at least 90 % of the cells.
        """
        from dda_fenicsx._compat import geometry_dofmap

        plastic_cells = [
            b.cells for b in self.model.bodies.values() if isinstance(b.material, MohrCoulomb)
        ]
        if not plastic_cells:
            return True
        cells = np.concatenate(plastic_cells)
        triangles = geometry_dofmap(self.model.mesh)[cells][:, :3]
        x = self.model.mesh.geometry.x[:, :2]
        # the triangles around each vertex, grouped by vertex (a stable sort)
        vertex = triangles.ravel()
        order = np.argsort(vertex, kind="stable")
        count = np.bincount(vertex, minlength=len(x))
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        candidates = np.flatnonzero(count == 4)
        around = triangles[order[start[candidates, None] + np.arange(4)] // 3]  # (k, 4, 3)
        # the other two vertices of each of the four triangles; kept: four distinct ones
        others = np.sort(around[around != candidates[:, None, None]].reshape(-1, 8), axis=1)
        first = np.column_stack([np.ones(len(others), bool), np.diff(others, axis=1) != 0])
        four = first.sum(axis=1) == 4
        neighbours = others[four][first[four]].reshape(-1, 4)  # (k', 4) distinct neighbours
        arms = x[neighbours] - x[candidates[four], None, :]
        angles = np.sort(np.arctan2(arms[..., 1], arms[..., 0]), axis=1)
        opposite = np.abs(np.abs(angles[:, 2:] - angles[:, :2]) - np.pi) < 1e-6
        centres = int(opposite.all(axis=1).sum())
        return 4 * centres >= 0.9 * len(cells)
