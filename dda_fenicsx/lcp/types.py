"""The results of :func:`~dda_fenicsx.lcp.lemke` and the errors of the solver.

:class:`LCPStatus` (how a solve ended), :class:`LCPBasis` (a complementary basis, to
warm-start a nearby problem), :class:`LCPResult` (z, w, status, pivots and the two
acceptance measures), :class:`LCPError` (raised by :meth:`LCPResult.raise_for_status`),
the default tolerances and the default pivot cap.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dda_fenicsx.errors import DDAError

DEFAULT_TOL = 1e-12
"""Relative accuracy of the default tolerance (:func:`~dda_fenicsx.lcp.lemke`, ``tol``)."""

DEFAULT_ROW_TOL = 1e-9
"""Accepted violation of any single row in its own scale (see :func:`~dda_fenicsx.lcp.lemke`)."""


class LCPStatus(enum.Enum):
    """How :func:`~dda_fenicsx.lcp.lemke` ended."""

    SOLVED = "solved"
    """A complementary solution with ``error <= tol`` and ``row_error <= row_tol``."""
    SECONDARY_RAY = "secondary ray"
    """The path ended on an unbounded edge: no solution if M is copositive-plus."""
    MAX_PIVOTS = "max pivots"
    """The pivot cap was reached before the path ended."""
    NUMERICAL_FAILURE = "numerical failure"
    """Singular basis, loss of accuracy, or a final error above the tolerance."""


class LCPError(DDAError):
    """Raised by :meth:`LCPResult.raise_for_status` for any status but ``SOLVED``.

    Attributes:
        result: The :class:`LCPResult` that failed.
    """

    def __init__(self, message: str, result: LCPResult) -> None:
        """Store the message and the failed result."""
        super().__init__(message)
        self.result = result


@dataclass(frozen=True, eq=False, repr=False)
class LCPBasis:
    """A complementary basis of an LCP, to warm-start :func:`~dda_fenicsx.lcp.lemke` nearby.

    Attributes:
        active: Boolean array of length n; ``active[i]`` is True where ``z_i`` is basic
            (may be positive) and False where ``w_i`` is basic. The analysis layer may
            also build one from a contact state, e.g. ``LCPBasis(z > 0)``.
    """

    active: npt.NDArray[np.bool_]

    def __post_init__(self) -> None:
        """Store ``active`` as a read-only boolean vector."""
        active = np.array(self.active, dtype=bool, copy=True)
        if active.ndim != 1:
            raise ValueError(f"LCPBasis.active must be a 1-D boolean array, got {active.shape}")
        active.setflags(write=False)
        object.__setattr__(self, "active", active)

    @property
    def n(self) -> int:
        """Size of the LCP this basis belongs to."""
        return int(self.active.size)

    def __repr__(self) -> str:
        """Size and number of basic z."""
        return f"LCPBasis(n={self.n}, basic_z={int(self.active.sum())})"


@dataclass(eq=False, repr=False)
class LCPResult:
    """Outcome of :func:`~dda_fenicsx.lcp.lemke`.

    Attributes:
        z: The unknowns z (clipped to z >= 0). For a ray or a cap: the last point of
            the path, with the artificial variable ignored.
        w: ``M z + q`` recomputed from the original M and q.
        status: How the solve ended (:class:`LCPStatus`).
        pivots: Number of pivots, over all phases (warm start and cold start).
        error: ``||min(z, w)||_2 / max(1, ||q||_2)``.
        tol: The tolerance the error was checked against.
        row_error: The largest violation of one row in its own scale (see
            :func:`~dda_fenicsx.lcp.lemke`): ``max_i max(-w_i / s_i, min(u_i, |w_i| / s_i))`` with
            ``s_i = max(|q_i|, (|M| z)_i)`` and ``u_i = z_i max_k |M_ki| / s_k``.
        row_tol: The tolerance every row was checked against.
        basis: Complementary basis at the end; pass it as ``basis=`` to warm-start.
        z0: Value of the artificial variable at the end (0 when solved).
        ray: For ``SECONDARY_RAY``: the z-part of the unbounded edge (max-norm 1),
            else None. In a plasticity increment this is the collapse mechanism.
        start: How the solve started: ``"cold"``, ``"warm: direct"`` (the given
            basis solved it), ``"warm: pivoted"`` (pivoting from the given basis), or
            ``"warm: fell back to cold (...)"``.
        detail: Human-readable cause of a failure, or a note on the solve.
        max_pivots: The pivot cap that was in force.
        degenerate_left: Basic variables that came out negative by rounding (at zero in
            a degenerate basis) and left the basis after the solve, their complements
            entering at zero (a sparse M only: :mod:`~dda_fenicsx.lcp.direct`).
    """

    z: npt.NDArray[np.float64]
    w: npt.NDArray[np.float64]
    status: LCPStatus
    pivots: int
    error: float
    tol: float
    basis: LCPBasis
    z0: float = 0.0
    ray: npt.NDArray[np.float64] | None = None
    start: str = "cold"
    detail: str = ""
    max_pivots: int = 0
    row_error: float = 0.0
    row_tol: float = DEFAULT_ROW_TOL
    degenerate_left: int = 0

    @property
    def success(self) -> bool:
        """True when ``status is LCPStatus.SOLVED``."""
        return self.status is LCPStatus.SOLVED

    @property
    def message(self) -> str:
        """One sentence naming the outcome and, for a failure, its cause."""
        head = f"after {self.pivots} pivots ({self.start} start)"
        if self.status is LCPStatus.SOLVED:
            return (
                f"LCP solved {head}: error {self.error:.2e} <= tol {self.tol:.2e}, "
                f"row error {self.row_error:.2e} <= {self.row_tol:.2e}."
            )
        if self.status is LCPStatus.SECONDARY_RAY:
            return (
                f"Lemke's method ended on a secondary ray {head}, artificial variable "
                f"z0 = {self.z0:.3g} > 0: if M is copositive-plus the LCP has no solution "
                "(infeasible); in a plasticity increment this is a collapse mechanism "
                "(limit load reached). The edge direction is in `ray`."
            )
        if self.status is LCPStatus.MAX_PIVOTS:
            return (
                f"Lemke's method hit the pivot cap max_pivots={self.max_pivots} {head} "
                f"without a solution (z0 = {self.z0:.3g}); the path may be very long: "
                "raise max_pivots."
            )
        return f"Lemke's method failed numerically {head}: {self.detail}"

    def raise_for_status(self) -> LCPResult:
        """Return self if solved, else raise :class:`LCPError` with :attr:`message`.

        Raises:
            LCPError: if ``status`` is not ``SOLVED``.
        """
        if not self.success:
            raise LCPError(self.message, self)
        return self

    def __repr__(self) -> str:
        """Status, size, pivots and error (no arrays)."""
        return (
            f"LCPResult(status={self.status.name}, n={self.z.size}, pivots={self.pivots}, "
            f"error={self.error:.3e}, tol={self.tol:.1e}, start={self.start!r})"
        )


def default_max_pivots(n: int) -> int:
    """Default pivot cap: ``max(10_000, 50 n)`` (Murty's U_12 needs 2^12 pivots)."""
    return max(10_000, 50 * n)


class _SingularBasis(Exception):
    """The basis matrix is singular to working precision (caught inside the solver)."""
