"""The switch of the condensation's compiled kernels (numba, optional).

:mod:`~dda_fenicsx.condensation.delassus` and
:mod:`~dda_fenicsx.condensation.force_matrix` form W and M with compiled kernels when
numba can be imported and :data:`dda_fenicsx.compiled.USE_NUMBA` is True; otherwise with
SciPy's sparse products (the same matrices to round-off, slower and with more memory).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from dda_fenicsx.compiled import enabled, index_type, jit

__all__ = ["compiled", "enabled", "index_type"]


def compiled(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``numba.njit(cache=True, **options)``, or the function as it is without numba."""
    return jit(**options)
