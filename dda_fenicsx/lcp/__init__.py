"""Lemke's complementary pivoting method for the linear complementarity problem (LCP).

Every increment of the method ends in one LCP (docs/method.md, eq. (18), sections 6-7)::

    w = M z + q,    z >= 0,    w >= 0,    z^T w = 0.

:func:`lemke` solves it by Lemke's method (docs/method.md, section 7): the artificial
variable ``z0`` and a covering vector ``d > 0`` turn the LCP into the augmented system
``w = M z + q + d z0``, whose almost-complementary path is followed by pivoting, with a
lexicographic ratio test, until ``z0`` leaves the basis (a solution) or the entering
variable is unbounded (a secondary ray). The data are equilibrated first; the final
basis is polished, verified globally and per row, and repaired if it misses the
tolerance; a basis from a nearby problem warm-starts the solve.

Modules, in the order of a solve:

* :mod:`~dda_fenicsx.lcp.driver`: :func:`lemke`, the public driver;
* :mod:`~dda_fenicsx.lcp.checks`: the input checks;
* :mod:`~dda_fenicsx.lcp.direct`: the direct warm start of a sparse M, through the
  columns of the given basis only;
* :mod:`~dda_fenicsx.lcp.kernels`: the compiled equilibration sweep of that warm start;
* :mod:`~dda_fenicsx.lcp.scaling`: Ruiz equilibration, the scaled q and covering vector;
* :mod:`~dda_fenicsx.lcp.rules`: the pivoting rules (lexicographic ratio test, z0 rules);
* :mod:`~dda_fenicsx.lcp.dense`: dense basis factors and the condensed tableau;
* :mod:`~dda_fenicsx.lcp.sparse`: the revised method for a ``scipy.sparse`` M;
* :mod:`~dda_fenicsx.lcp.structured`: :class:`MixedLCP`, the LCP matrix
  ``M = H - Y A^-1 C`` of a mixed LCP kept in its sparse blocks, solved by the revised
  method with sparse LU factors of the augmented basis;
* :mod:`~dda_fenicsx.lcp.path`: path following, end points, repair, warm start;
* :mod:`~dda_fenicsx.lcp.polish`: polishing and the acceptance test;
* :mod:`~dda_fenicsx.lcp.blas`: products through scipy's BLAS, on one thread;
* :mod:`~dda_fenicsx.lcp.types`: :class:`LCPResult`, :class:`LCPBasis`,
  :class:`LCPStatus`, :class:`LCPError`;
* :mod:`~dda_fenicsx.lcp.siconos`: :func:`read_siconos`, the reader of the Siconos
  test problems;
* :mod:`~dda_fenicsx.lcp.contact_basis`: :func:`contact_basis`, starting bases of the
  force-based contact LCP from a contact state.
"""

from dda_fenicsx.lcp.blas import _ONE_BLAS_THREAD_MIN_N as _ONE_BLAS_THREAD_MIN_N  # benchmarks
from dda_fenicsx.lcp.contact_basis import ContactState, contact_basis
from dda_fenicsx.lcp.driver import SPARSE_CROSSOVER, lemke
from dda_fenicsx.lcp.siconos import read_siconos
from dda_fenicsx.lcp.structured import MixedLCP
from dda_fenicsx.lcp.types import (
    DEFAULT_ROW_TOL,
    DEFAULT_TOL,
    LCPBasis,
    LCPError,
    LCPResult,
    LCPStatus,
    default_max_pivots,
)

__all__ = [
    "DEFAULT_ROW_TOL",
    "DEFAULT_TOL",
    "ContactState",
    "LCPBasis",
    "LCPError",
    "LCPResult",
    "LCPStatus",
    "MixedLCP",
    "SPARSE_CROSSOVER",
    "contact_basis",
    "default_max_pivots",
    "lemke",
    "read_siconos",
]
