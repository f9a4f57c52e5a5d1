"""Contact force element operators of the pairs of an increment (paper eq. 11-16).

With n the unit outward normal of the segment's body i (pointing towards the point's body
j), t = (-n_y, n_x) and L = [[n_x, n_y], [-n_y, n_x]], the relative displacement of a pair
in its local frame is

    Delta g = L (Delta u_j - Delta u_i),

normal part separation-positive, tangential part the slip of j relative to i. The pair
force R = (p, tau) has p compression-positive; it acts as ``-p n + tau t`` on body i and as
its opposite on body j. Per pair, :func:`contact_force_elements` builds
(docs/method.md, section 4):

* G (2 x dofs): Delta g = G Delta U, the kinematic operator;
* C_R = G^T J with J = diag(1, -1): the generalized nodal forces of R, the work conjugate
  of G (R . (J G dU) = (C_R R) . dU for every dU);
* H = [h1 h2 h3] (2 x 3): flow directions h1 = (tan psi, 1), h2 = (tan psi, -1),
  h3 = (1, 0) (eq. 16b);
* M^c (3 x 2) and K^fc (3): the interface strength lambda^c = K^fc - M^c R >= 0 with rows
  F1 = tau - p tan phi - c l, F2 = -tau - p tan phi - c l, F3 = -p - T l (eq. 16c-d), l the
  pair's tributary length;
* the joint compliance 1 / (k l) per local direction, and the initial gaps (g0, 0).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.pairs import ContactPairs
from dda_fenicsx.sparse_products import as_csr, compressed_matrix, matvec, transposed

_WORK_SIGNS = np.array([1.0, -1.0])  # J = diag(1, -1) of a pair (n, t)


@dataclass(eq=False)
class ContactForceElements:
    """Operators of the contact force elements of one increment (docs/method.md, section 4).

    Attributes:
        G: (2P x N) sparse kinematic operator, Delta g = G Delta U (rows: n, t per pair).
        C_R: (N x 2P) sparse contact force operator, C_R = G^T J, J = diag(1, -1).
            Formed at its first use: :meth:`contact_force` applies it without it.
        H: (2P x 3P) sparse block-diagonal flow directions [h1 h2 h3] (eq. 16b).
        M_c: (3P x 2P) sparse strength matrix, lambda^c = K_fc - M_c R (eq. 16c).
        K_fc: (3P,) strength vector (c l, c l, T l).
        compliance: (2P,) joint compliance 1/(k l) per local direction (0: rigid).
        gap: (2P,) initial gap vector (g0, 0) per pair.
        friction: (P,) tan(phi) per pair.
        dilation: (P,) tan(psi) per pair.

    H and M_c follow from the friction and dilation; they are formed at their first use
    (the paper's condensation reads them, the force-based one does not), as is C_R.
    """

    G: scipy.sparse.csr_matrix
    K_fc: npt.NDArray[np.float64]
    compliance: npt.NDArray[np.float64]
    gap: npt.NDArray[np.float64]
    friction: npt.NDArray[np.float64]
    dilation: npt.NDArray[np.float64]

    @functools.cached_property
    def C_R(self) -> scipy.sparse.csc_matrix:
        """(N x 2P) contact force operator C_R = G^T J (eq. 14, :func:`work_conjugate`)."""
        return work_conjugate(self.G)

    def contact_force(self, R: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The generalized nodal forces C_R R = G^T (J R) of the pair forces R (eq. 14).

        The product with G^T on G's own arrays (:func:`~dda_fenicsx.sparse_products.transposed`):
        the same sums as ``C_R @ R`` (J only flips signs), without forming C_R.
        """
        signed = np.asarray(R, dtype=np.float64).reshape(-1, 2) * _WORK_SIGNS
        return matvec(transposed(self.G), signed.ravel())

    @functools.cached_property
    def H(self) -> scipy.sparse.csr_matrix:
        """(2P x 3P) block-diagonal flow directions: row n (tan psi, tan psi, 1), row t (1, -1)."""
        count = self.friction.size
        ones = np.ones(count)
        values = np.column_stack([self.dilation, self.dilation, ones, ones, -ones]).ravel()
        columns = (3 * np.arange(count)[:, None] + np.array([0, 1, 2, 0, 1])).ravel()
        indptr = np.concatenate([[0], np.cumsum(np.tile([3, 2], count))])
        return compressed_matrix(
            values, columns, indptr, (2 * count, 3 * count), sorted_indices=True
        )

    @functools.cached_property
    def M_c(self) -> scipy.sparse.csr_matrix:
        """(3P x 2P) strength matrix: F1 = tau - p tan phi, F2 = -tau - p tan phi, F3 = -p."""
        count = self.friction.size
        ones = np.ones(count)
        tan_phi = self.friction
        values = np.column_stack([-tan_phi, ones, -tan_phi, -ones, -ones]).ravel()
        columns = (2 * np.arange(count)[:, None] + np.array([0, 1, 0, 1, 0])).ravel()
        indptr = np.concatenate([[0], np.cumsum(np.tile([2, 2, 1], count))])
        return compressed_matrix(values, columns, indptr, (3 * count, 2 * count))


def work_conjugate(G: scipy.sparse.spmatrix) -> scipy.sparse.csc_matrix:
    """Return C_R = G^T J (J = diag(1, -1) per pair), the work conjugate of G (eq. 14).

    Read off G's CSR arrays as the CSC arrays of G^T, with the tangential rows' entries
    negated: no sparse product.

    Args:
        G: (2P x N) kinematic operator (rows: n, t per pair), any sparse format.

    Returns:
        C_R (N x 2P, CSC).
    """
    G = as_csr(G)
    sign = np.tile([1.0, -1.0], G.shape[0] // 2)
    return transposed(G, G.data * np.repeat(sign, np.diff(G.indptr)))


def contact_force_elements(
    pairs: ContactPairs,
    num_dofs: int,
    reduce_columns: Callable[[scipy.sparse.csr_matrix], scipy.sparse.spmatrix] | None = None,
) -> ContactForceElements:
    """Build G, C_R, H, M^c and K^fc for the pairs (paper eq. 11-16).

    Args:
        pairs: The increment's contact pairs.
        num_dofs: Number of scalar displacement dofs (2 x dof blocks).
        reduce_columns: The map ``B -> B T`` to generalized dofs (e.g.
            :meth:`~dda_fenicsx.generalized.GeneralizedCoordinates.reduce_columns`):
            G is then G T and C_R its work conjugate (G T)^T J = T^T C_R, each formed
            once, on the generalized dofs. None (default): on the nodal dofs.

    Returns:
        The operators; the virtual-work identity R . (J G dU) = (C_R R) . dU holds exactly.
    """
    count = len(pairs)
    k = pairs.segment_dofs.shape[1]
    # each local row (n or t) has 2 entries for the point and 2 k for the segment, on the
    # same columns (the two bodies' dofs differ): laid out in CSR, sorted by column
    width = 2 * (1 + k)
    if kernels.enabled():
        data, indices = kernels.kinematic_rows(
            pairs.point_dof.astype(np.int64, copy=False),
            pairs.segment_dofs.astype(np.int64, copy=False),
            pairs.weights,
            pairs.normal,
        )
    else:
        n, t = pairs.normal, pairs.tangent
        blocks = np.column_stack([pairs.point_dof[:, None], pairs.segment_dofs])  # (P, 1 + k)
        coefficient = np.column_stack([np.ones(count), -pairs.weights])  # (P, 1 + k)
        columns = (2 * blocks[:, :, None] + np.arange(2)).reshape(count, width)
        order = np.argsort(columns, axis=1, kind="stable")
        columns = np.take_along_axis(columns, order, axis=1)
        values = [
            np.take_along_axis(
                (coefficient[:, :, None] * direction[:, None, :]).reshape(count, width),
                order,
                axis=1,
            )
            for direction in (n, t)
        ]
        data = np.stack(values, axis=1).ravel()
        indices = np.repeat(columns[:, None, :], 2, axis=1).ravel()
    G = compressed_matrix(
        data,
        indices,
        np.arange(0, 2 * count * width + 1, width),
        (2 * count, num_dofs),
        sorted_indices=True,
    )
    if reduce_columns is not None:
        G = as_csr(reduce_columns(G))
    tan_psi, tan_phi = pairs.dilation, pairs.friction
    if kernels.enabled():
        K_fc, compliance, gap = kernels.element_vectors(
            pairs.cohesion,
            pairs.tension,
            pairs.normal_compliance,
            pairs.shear_compliance,
            pairs.gap,
        )
    else:
        K_fc = np.column_stack([pairs.cohesion, pairs.cohesion, pairs.tension]).ravel()
        compliance = np.column_stack([pairs.normal_compliance, pairs.shear_compliance]).ravel()
        gap = np.column_stack([pairs.gap, np.zeros(count)]).ravel()
    return ContactForceElements(G, K_fc, compliance, gap, tan_phi.copy(), tan_psi.copy())
