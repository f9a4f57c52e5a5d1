"""The analyses' options that need more than a type check: results kept, PETSc options."""

from __future__ import annotations

import collections

import numpy as np
import scipy.sparse

from dda_fenicsx.condensation import SparseCholesky


def results_store(keep_results: bool | int) -> list | collections.deque:
    """The container of the accepted results: all, the last n, or none."""
    if keep_results is True:
        return []
    if keep_results is False:
        return collections.deque(maxlen=0)
    if isinstance(keep_results, int | np.integer) and keep_results >= 0:
        return collections.deque(maxlen=int(keep_results))
    raise ValueError(
        "keep_results must be True (keep every result), False (keep none) or a number n >= 0 "
        f"(keep the last n), got {keep_results!r}"
    )


def checked_petsc_options(options: dict | None, prefix: str | None) -> dict | None:
    """Check the factorization options at once (factorizing a 1 x 1 matrix with them)."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise TypeError(
            "petsc_options must be a dict of PETSc options, e.g. "
            f'{{"pc_factor_mat_solver_type": "superlu"}}, got {type(options).__name__}'
        )
    SparseCholesky(
        scipy.sparse.identity(1, format="csr"),
        petsc_options=dict(options),
        petsc_options_prefix=prefix,
    )
    return dict(options)
