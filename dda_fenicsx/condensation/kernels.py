"""The switch of the condensation's compiled kernels (numba, optional).

:mod:`~dda_fenicsx.condensation.delassus` and
:mod:`~dda_fenicsx.condensation.force_matrix` form W and M with compiled kernels when
numba can be imported and :data:`USE_NUMBA` is True; otherwise with SciPy's sparse
products (the same matrices to round-off, slower and with more memory).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is optional
    numba = None  # type: ignore[assignment]

HAVE_NUMBA = numba is not None
"""Whether numba can be imported."""

USE_NUMBA = HAVE_NUMBA
"""Use the compiled kernels (set False for SciPy's sparse products, the same W and M)."""


def enabled() -> bool:
    """Whether the compiled kernels run."""
    return HAVE_NUMBA and USE_NUMBA


def compiled(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``numba.njit(cache=True, **options)``, or the function as it is without numba."""
    if numba is None:  # pragma: no cover - numba is optional
        return lambda function: function
    return numba.njit(cache=True, **options)


def index_type(size: int) -> type[np.signedinteger]:
    """The CSR index type SciPy keeps for arrays of this size (int32 where it fits)."""
    return np.int32 if size < np.iinfo(np.int32).max else np.int64
