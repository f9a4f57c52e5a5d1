"""The switch of the condensation's compiled kernels (numba, optional).

:mod:`~dda_fenicsx.condensation.delassus` and
:mod:`~dda_fenicsx.condensation.force_matrix` form W and M with compiled kernels when
numba can be imported and :data:`dda_fenicsx.compiled.USE_NUMBA` is True; otherwise with
SciPy's sparse products (the same matrices to round-off, slower and with more memory).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dda_fenicsx.compiled import enabled, jit

__all__ = ["compiled", "enabled", "index_type"]


def compiled(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``numba.njit(cache=True, **options)``, or the function as it is without numba."""
    return jit(**options)


def index_type(size: int) -> type[np.signedinteger]:
    """The CSR index type SciPy keeps for arrays of this size (int32 where it fits)."""
    return np.int32 if size < np.iinfo(np.int32).max else np.int64
