"""The structured (mixed) LCP: ``M = H - Y A^-1 C`` kept in its sparse blocks, never formed.

An increment whose displacements are eliminated from a sparse mixed system

    A u - C z = f                     (u free: the displacement increment)
    w = H z - Y u + g >= 0,   z >= 0,   z^T w = 0

has the standard LCP ``w = M z + q`` with the Schur complement ``M = H - Y A^-1 C`` and
``q = g - Y A^-1 f`` (docs/method.md, eq. 18, with the plastic rows of eq. 16e-f:
``C = C_p``, ``Y``, ``H = H_p``, ``g`` the yield margins). ``M`` is dense (A^-1 is), so
forming it costs one solve per unknown and n^2 memory. :class:`MixedLCP` keeps the
blocks instead; :func:`~dda_fenicsx.lcp.lemke` solves it by the revised method of
:mod:`~dda_fenicsx.lcp.sparse` (the same path, rules, perturbation, polishing, repair
and warm start), with the problem of this module:

* **Products with M** (the drift check, polishing, the start): one solve with A per
  product, through the factorization of A given by the caller (reused across the pivots
  of a solve and across solves) or made once by ``splu``. The entering column of a
  pivot is not formed: it goes through the basis factors directly
  (:meth:`_MixedBasisFactor.solve_structural`, one sparse LU solve).
* **Basis factors** (:class:`_MixedBasisFactor`). The structural block of a basis,
  ``-M~[R, S]`` on its basic z (and z0) columns S and the rows R of nonbasic w, is the
  Schur complement of the sparse augmented matrix ``[[A, -C_S], [-Y_R, H_RS]]`` (scaled);
  that matrix is factorized by ``splu`` (Ruiz-equilibrated first), so a basis costs a
  sparse LU of ``dim(u) + |S|`` unknowns and never a dense ``|S| x |S|`` or n x n array.
  The basic w rows follow from the same solve (its u part is ``A^-1 C_S y_S``).
* **Scaling** (Ruiz) is computed from the local block ``|H|``; for the plastic rows of
  a Mohr-Coulomb cell it bounds the diagonal of M (``0 <= M_kk <= H_kk`` for
  associated flow).
* **Acceptance.** The size of the terms of row i, which sets the row's tolerance, is
  ``(|H| z)_i + (|Y| |u_z|)_i`` with ``u_z = A^-1 C z``: the terms of the mixed row
  ``w = H z - Y u + g`` as the problem computes it. The share of ``z_j`` in the rows
  it enters is measured on its local column ``|H_kj|`` (the exact column would cost a
  solve per basic unknown).

Memory: the blocks, the factorization of A, the sparse LU of the augmented basis and the
eta file of at most ``_SPARSE_REFACTOR_EVERY`` dense columns; no n x n array.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.lcp.rules import _basis_partition, _TableauClass
from dda_fenicsx.lcp.scaling import _ruiz_scaling, _ScaledLCP
from dda_fenicsx.lcp.sparse import (
    _SPLU_ORDERING,
    _abs_maxima,
    _checked_splu,
    _RevisedTableau,
    _weighted_column_max,
)
from dda_fenicsx.lcp.types import _SingularBasis

_SYMMETRY_RTOL = 1e-12  # A is symmetric if max |A - A^T| <= this x max |A|
_MIXED_REFACTOR_EVERY = 128  # pivots between two sparse LUs of the augmented basis

Solve = Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]


type Blocks = npt.ArrayLike | scipy.sparse.sparray | scipy.sparse.spmatrix
"""A block of the mixed LCP: a dense array or any ``scipy.sparse`` matrix."""


def _finite_sparse(
    name: str, matrix: Blocks, shape: tuple[int, int] | None = None
) -> scipy.sparse.csc_array:
    """``matrix`` as a float CSC array without NaN or inf, of ``shape`` (None: square)."""
    if not scipy.sparse.issparse(matrix):
        matrix = np.asarray(matrix, dtype=float)
        if matrix.ndim != 2:
            raise ValueError(f"{name} must be a matrix (2-D), got shape {matrix.shape}")
    csc = scipy.sparse.csc_array(matrix, dtype=float)
    if shape is None and csc.shape[0] != csc.shape[1]:
        raise ValueError(f"{name} must be a square matrix, got shape {csc.shape}")
    if shape is not None and csc.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {csc.shape}")
    if not np.isfinite(csc.data).all():
        raise ValueError(f"{name} contains NaN or inf")
    csc.sum_duplicates()
    return csc


class MixedLCP:
    """The LCP matrix ``M = H - Y A^-1 C`` of a mixed LCP, kept in its sparse blocks.

    The mixed LCP is ``A u - C z = f`` (u free), ``w = H z - Y u + g``,
    ``0 <= z _|_ w >= 0``; eliminating u gives ``w = M z + q`` with
    ``M = H - Y A^-1 C`` and ``q = g - Y A^-1 f`` (:meth:`lcp_vector`). Pass the object
    as ``M`` to :func:`~dda_fenicsx.lcp.lemke`: it is solved by the revised method
    without forming M (see :mod:`~dda_fenicsx.lcp.structured`), and
    :meth:`displacement` recovers u. :meth:`toarray` forms the dense M (one solve per
    column), the reference for small problems.

    Args:
        A: (N x N) symmetric, nonsingular sparse matrix (the stiffness on the free dofs).
        C: (N x n) coupling of the complementarity unknowns into the equilibrium.
        Y: (n x N) rate of the complementarity rows in the displacements.
        H: (n x n) local block of the complementarity rows.
        solve: ``b -> A^-1 b`` for a vector or an N x k array b (e.g. the ``solve`` of
            a Cholesky factorization the caller keeps); None: A is factorized here by
            ``splu``.
        groups: (n,) a group label per complementarity unknown, or None: of the
            unknowns of one group (the yield planes of one plastic point, nearly
            dependent) only one enters the basis per block exchange of a warm start
            (:mod:`~dda_fenicsx.lcp.block_pivoting`).

    Raises:
        ValueError: On blocks of mismatched shapes, NaN or inf, or a nonsymmetric A.

    Example::

        mixed = MixedLCP(A, C_p, Y, H_p)
        result = lemke(mixed, mixed.lcp_vector(F, margin))
        u = mixed.displacement(result.z, F)
    """

    def __init__(
        self,
        A: Blocks,
        C: Blocks,
        Y: Blocks,
        H: Blocks,
        solve: Solve | None = None,
        groups: npt.ArrayLike | None = None,
    ) -> None:
        self.A = _finite_sparse("A", A)
        self.H = _finite_sparse("H", H)
        size, n = int(self.A.shape[0]), int(self.H.shape[0])
        self.groups = None if groups is None else np.asarray(groups, dtype=np.intp)
        if self.groups is not None and self.groups.shape != (n,):
            raise ValueError(
                f"groups must have one label per unknown ({n}), got {self.groups.shape}"
            )
        self.C = _finite_sparse("C", C, (size, n))
        self.Y = scipy.sparse.csr_array(_finite_sparse("Y", Y, (n, size)))
        asymmetry = abs(self.A - self.A.T)
        largest = float(abs(self.A).max()) if self.A.nnz else 0.0
        if asymmetry.nnz and float(asymmetry.max()) > _SYMMETRY_RTOL * largest:
            raise ValueError(
                "A must be symmetric (the stiffness of the free dofs): "
                f"max |A - A^T| = {float(asymmetry.max()):.3g} of max |A| = {largest:.3g}"
            )
        if solve is None:
            try:
                solve = scipy.sparse.linalg.splu(self.A, permc_spec=_SPLU_ORDERING).solve
            except RuntimeError as exc:
                raise ValueError(f"A is singular: {exc}") from exc
        self._solve = solve
        self.H_rows = scipy.sparse.csr_array(self.H)
        """H in CSR (its rows, for the basis factors)."""

    @property
    def shape(self) -> tuple[int, int]:
        """The shape ``(n, n)`` of M."""
        return self.H.shape

    @property
    def dofs(self) -> int:
        """N, the number of free variables u."""
        return int(self.A.shape[0])

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``A^-1 b`` for a vector or an N x k array b."""
        return np.asarray(self._solve(np.asarray(b, dtype=float)))

    def matvec(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M z = H z - Y A^-1 C z`` (z a vector or an n x k array): one solve."""
        return self.H @ z - self.Y @ self.solve(self.C @ z)

    def __matmul__(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M @ z``, see :meth:`matvec`."""
        return self.matvec(z)

    def lcp_vector(
        self, f: npt.NDArray[np.float64], g: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """``q = g - Y A^-1 f`` of the standard LCP."""
        return np.asarray(g, dtype=float) - self.Y @ self.solve(np.asarray(f, dtype=float))

    def displacement(
        self, z: npt.NDArray[np.float64], f: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """``u = A^-1 (f + C z)``, the free variables of a solution z."""
        return self.solve(np.asarray(f, dtype=float) + self.C @ z)

    def toarray(self) -> npt.NDArray[np.float64]:
        """The dense M (one solve per column): the reference for small problems."""
        influence = self.solve(self.C.toarray())
        return np.asarray(self.H.toarray() - self.Y @ influence)


class _MixedScaledLCP(_ScaledLCP):
    """A :class:`MixedLCP` and its equilibration ``M~ = R M C`` (scales from ``|H|``)."""

    M: MixedLCP  # type: ignore[assignment]

    @classmethod
    def build(  # type: ignore[override]
        cls,
        M: MixedLCP,
        q: npt.NDArray[np.float64],
        d: npt.NDArray[np.float64] | None,
    ) -> _MixedScaledLCP:
        """Equilibrate by Ruiz on ``|H|`` (rows of H that are zero keep the scale 1)."""
        abs_csc = abs(M.H)
        abs_H = abs_csc.tocsr()
        scaling = _ruiz_scaling(q.size, _abs_maxima(abs_H, abs_csc))
        prob = cls(M, q, d, *scaling)  # type: ignore[arg-type]
        prob.groups = M.groups
        prob.abs_H = abs_H
        prob.abs_H_csc = abs_csc
        prob.abs_Y = abs(M.Y)
        return prob

    abs_H: scipy.sparse.csr_array
    abs_H_csc: scipy.sparse.csc_array
    abs_Y: scipy.sparse.csr_array
    block_pivoting = True  # a pivot costs a sparse solve: exchange many at once first
    repair_on_q = False
    """No repairs on q itself: a plastic trial past its limit load has no solution, and
    they only spent its pivot budget (the vertical cut's failed trials, P1: 2.7-3.4 s
    with them against 1.5-2.3 s, the bracket the same)."""
    refactor_every: int = _MIXED_REFACTOR_EVERY
    """Pivots between two sparse LUs of the augmented basis: a LU costs many solves,
    an eta column one n-vector product (measured on the footing LCPs)."""

    @property
    def tableau_class(self) -> _TableauClass:
        """The revised method of :mod:`~dda_fenicsx.lcp.sparse`, on this problem's factors."""
        return _RevisedTableau

    def factor(  # type: ignore[override]
        self, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> _MixedBasisFactor:
        """The sparse LU of the augmented basis with variable codes ``basic``."""
        return _MixedBasisFactor(self, basic, cover)

    def original_matvec(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M z`` with the original blocks."""
        return self.M.matvec(z)

    def abs_terms(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``|H| z + |Y| |A^-1 C z|`` for ``z >= 0``: the terms of the mixed rows."""
        return self.abs_H @ z + self.abs_Y @ np.abs(self.M.solve(self.M.C @ z))

    def weighted_column_max(
        self, weights: npt.NDArray[np.float64], columns: npt.NDArray[np.intp]
    ) -> npt.NDArray[np.float64]:
        """``max_k weights_k |H_kj|`` for the columns j in ``columns`` (the local part)."""
        return _weighted_column_max(self.abs_H_csc, weights, columns)

    def scaled_matmul(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M~ x = R M C x`` for a vector or an n x k array x (one solve)."""
        if x.ndim == 1:
            return self.row_scale * self.M.matvec(self.col_scale * x)
        return self.row_scale[:, None] * self.M.matvec(self.col_scale[:, None] * x)

    def scaled_column(self, j: int) -> npt.NDArray[np.float64]:
        """Column j of ``M~`` (one solve)."""
        unit = np.zeros(self.n)
        unit[j] = self.col_scale[j]
        return self.row_scale * self.M.matvec(unit)


class _MixedBasisFactor:
    """Factors of a basis ``B = A[:, basic]`` of the mixed LCP, ``A = [I, -M~, -cover]``.

    With the basic w rows W (positions ``w_pos``), the basic z and z0 columns S
    (positions ``s_pos``) and the rows R not covered by a basic w, ``B y = b`` is

        M~[R, S] y_S + cover_R y_0 = -b_R,    y_W = b_W + M~[W, S] y_S + cover_W y_0,

    and ``[M~[R, S], cover_R]`` is the Schur complement of the augmented matrix

        [[ A,          -C_S diag(c_S),   0       ],
         [ -diag(r_R) Y_R,  diag(r_R) H_RS diag(c_S),  cover_R ]]

    (r, c the row and column scales), which is factorized by ``splu`` after a Ruiz
    equilibration. The basic w rows need ``M~[W, S] y_S``, which the u part of the same
    solve gives (``v = A^-1 C_S c_S y_S``); the transposed solve (BTRAN) solves the
    transposed augmented matrix and A once.
    """

    def __init__(
        self, prob: _MixedScaledLCP, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> None:
        n = prob.n
        mixed = prob.M
        self.prob = prob
        self.n = n
        self.w_pos, self.s_pos, self.w_rows, self.r_rows = _basis_partition(basic, n)
        self.cover = cover
        codes = basic[self.s_pos]
        self.is_z = codes < 2 * n
        self.z_columns = codes[self.is_z] - n
        self.lu: scipy.sparse.linalg.SuperLU | None = None
        self.coupled: npt.NDArray[np.bool_] | None = None
        if not self.s_pos.size:
            return
        # B y = b couples every basic w row through Y A^-1 C_S (dense in general)
        self.coupled = np.zeros(n, dtype=bool)
        self.coupled[self.w_pos] = True
        row, col = prob.row_scale, prob.col_scale
        dofs = mixed.dofs
        rows_r, size = self.r_rows, self.s_pos.size
        column_scale = _diagonal(col[self.z_columns])
        coupling = scipy.sparse.csc_array(mixed.C[:, self.z_columns] @ column_scale)  # C_S c_S
        row_scale = _diagonal(row[rows_r])
        yield_rows = row_scale @ mixed.Y[rows_r]  # r_R Y_R
        local = row_scale @ mixed.H_rows[rows_r][:, self.z_columns] @ column_scale
        # the columns of S in basis-position order: the z columns, and z0 where it is basic
        z_pos = np.flatnonzero(self.is_z)
        placement = scipy.sparse.csc_array(
            (np.ones(z_pos.size), (np.arange(z_pos.size), z_pos)), shape=(z_pos.size, size)
        )
        upper_blocks = scipy.sparse.csc_array(-coupling @ placement)
        lower_blocks = scipy.sparse.csc_array(local @ placement)
        if not self.is_z.all():  # z0 basic: its column -cover has the cover on rows R
            z0 = int(np.flatnonzero(~self.is_z)[0])
            cover_column = scipy.sparse.csc_array(
                (cover[rows_r], (np.arange(rows_r.size), np.full(rows_r.size, z0))),
                shape=(rows_r.size, size),
            )
            lower_blocks = lower_blocks + cover_column
        augmented = scipy.sparse.csc_array(
            scipy.sparse.block_array(
                [[mixed.A, upper_blocks], [-yield_rows, lower_blocks]], format="csc"
            )
        )
        if augmented.shape[0] != augmented.shape[1]:
            raise _SingularBasis(
                f"basis has {size} structural columns on {rows_r.size} uncovered rows"
            )
        abs_csc = abs(augmented)
        scale_row, scale_col, _ = _ruiz_scaling(
            augmented.shape[0], _abs_maxima(abs_csc.tocsr(), abs_csc)
        )
        scaled = scipy.sparse.csc_array(_diagonal(scale_row) @ augmented @ _diagonal(scale_col))
        self.lu = _checked_splu(scaled, augmented.shape[0], symmetric=True)
        self.scale_row, self.scale_col = scale_row, scale_col
        self.dofs = dofs
        # the blocks of the basic w rows: y_W needs H_WS and Y_W (B^T: their transposes)
        self.local_w = scipy.sparse.csr_array(mixed.H_rows[self.w_rows][:, self.z_columns])
        self.yield_w = scipy.sparse.csr_array(mixed.Y[self.w_rows])
        self.coupling_s = scipy.sparse.csr_array(mixed.C[:, self.z_columns].T)  # C_S^T

    def _augmented_solve(
        self,
        rhs_r: npt.NDArray[np.float64],
        trans: bool = False,
        upper: npt.NDArray[np.float64] | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Solve the (transposed) augmented system with ``[upper; rhs_r]`` (upper 0 if None).

        Returns its u part and its S part.
        """
        assert self.lu is not None
        dofs = self.dofs
        shape = (dofs + rhs_r.shape[0],) + rhs_r.shape[1:]
        full = np.zeros(shape)
        full[dofs:] = rhs_r
        if upper is not None:
            full[:dofs] = upper
        if trans:  # (D_r K D_c)^T x' = D_c b  =>  K^T (D_r x') = b
            scaled = self.lu.solve(np.asfortranarray(_scale(self.scale_col, full)), trans="T")
            x = _scale(self.scale_row, scaled)
        else:  # (D_r K D_c) x' = D_r b  =>  K (D_c x') = b
            scaled = self.lu.solve(np.asfortranarray(_scale(self.scale_row, full)))
            x = _scale(self.scale_col, scaled)
        return x[:dofs], x[dofs:]

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Solve ``B y = b`` (b a vector or n x k); rows of y follow the basis positions."""
        y = np.empty(b.shape)
        y[self.w_pos] = b[self.w_rows]
        if self.lu is None:
            return y
        prob = self.prob
        displacement, y_s = self._augmented_solve(-b[self.r_rows])
        y[self.s_pos] = y_s
        # y_W = b_W + M~[W, S] y_S + cover_W y_0, M~[W, S] y_S = r_W (H_WS c_S y_S - Y_W v)
        y_z = y_s[self.is_z]
        scaled = _scale(prob.col_scale[self.z_columns], y_z)
        w_rows = self.w_rows
        local = self.local_w @ scaled
        y[self.w_pos] += _scale(prob.row_scale[w_rows], local - self.yield_w @ displacement)
        if not self.is_z.all():
            y0 = y_s[~self.is_z][0]
            y[self.w_pos] += _outer(self.cover[w_rows], y0)
        return y

    def solve_structural(self, j: int) -> npt.NDArray[np.float64] | None:
        """``B y = -M~[:, j]`` (the column of ``z_j`` in ``A``) without forming the column.

        The augmented system with the right-hand side ``[-C_j c_j; r_R H_Rj c_j]`` gives
        ``y_S`` and ``v = A^-1 (C_S c_S y_S - C_j c_j)``, and
        ``y_W = r_W (H_WS c_S y_S - H_Wj c_j - Y_W v)``: one sparse LU solve and no solve
        with A. None if the basis has no structural column (then ``B = I``).
        """
        if self.lu is None:
            return None
        prob, mixed = self.prob, self.prob.M
        c_j = float(prob.col_scale[j])
        column_c = mixed.C[:, [j]].toarray()[:, 0] * c_j
        column_h = mixed.H[:, [j]].toarray()[:, 0] * c_j
        displacement, y_s = self._augmented_solve(
            prob.row_scale[self.r_rows] * column_h[self.r_rows], upper=-column_c
        )
        y = np.empty(self.n)
        y[self.s_pos] = y_s
        w_rows = self.w_rows
        local = self.local_w @ (prob.col_scale[self.z_columns] * y_s[self.is_z])
        local -= column_h[w_rows]
        y[self.w_pos] = prob.row_scale[w_rows] * (local - self.yield_w @ displacement)
        if not self.is_z.all():
            y[self.w_pos] += self.cover[w_rows] * y_s[~self.is_z][0]
        return y

    def solve_transpose(self, v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Solve ``B^T u = v`` (v indexed by basis positions, vector or n x k)."""
        u = np.empty(v.shape)
        u[self.w_rows] = v[self.w_pos]
        if self.lu is None:
            return u
        prob, mixed = self.prob, self.prob.M
        w_rows = self.w_rows
        weighted = _scale(prob.row_scale[w_rows], u[w_rows])  # r_W u_W
        # [M~[W, S], cover_W]^T u_W: c_S (H_WS^T r_W u_W - C_S^T A^-1 Y_W^T r_W u_W)
        back = mixed.solve(self.yield_w.T @ weighted)
        columns = self.local_w.T @ weighted - self.coupling_s @ back
        coupled = np.zeros(v[self.s_pos].shape)
        coupled[self.is_z] = _scale(prob.col_scale[self.z_columns], columns)
        if not self.is_z.all():
            coupled[~self.is_z] = self.cover[w_rows] @ u[w_rows]
        # B^T on position s: -[M~[:, S], cover]^T u = v_s
        _, u_r = self._augmented_solve(-v[self.s_pos] - coupled, trans=True)
        u[self.r_rows] = u_r
        return u


def _diagonal(values: npt.NDArray[np.float64]) -> scipy.sparse.csc_array:
    """The sparse diagonal matrix of ``values``."""
    return scipy.sparse.csc_array(scipy.sparse.diags_array(values))


def _scale(factors: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``diag(factors) x`` for a vector or an array x (scaling its rows)."""
    return factors * x if x.ndim == 1 else factors[:, None] * x


def _outer(column: npt.NDArray[np.float64], value: npt.NDArray[np.float64] | float) -> npt.NDArray:
    """``column value``: a vector times a scalar, or its outer product with a row."""
    return column * value if np.ndim(value) == 0 else np.outer(column, value)
