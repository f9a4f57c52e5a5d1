"""The switch of the compiled kernels (numba), one for the whole package.

The hot loops of block systems (the contact search's filters, the Delassus operator and
the force-based LCP matrix, the sweeps of Lemke's warm start) are compiled with numba
when it can be imported and :data:`USE_NUMBA` is True; each has a numpy form that gives
the same results, used otherwise (set ``dda_fenicsx.compiled.USE_NUMBA = False`` to run
it). A kernel is compiled at its first call and cached on disk (``cache=True``), so the
compilation is paid once per installation.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["HAVE_NUMBA", "USE_NUMBA", "enabled", "index_type", "jit"]

HAVE_NUMBA = importlib.util.find_spec("numba") is not None
"""Whether numba can be imported."""

USE_NUMBA = HAVE_NUMBA
"""Run the compiled kernels (set False to run their numpy forms)."""


def enabled() -> bool:
    """Whether the compiled kernels run (numba is there and :data:`USE_NUMBA` is True)."""
    return HAVE_NUMBA and USE_NUMBA


def jit(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator: ``numba.njit(cache=True, **options)``, or the plain function without numba.

    The function is compiled (or loaded from numba's cache) at its first call; compiled
    kernels may call each other. Without numba the decorated function is the Python one,
    and callers take their numpy form instead (:func:`enabled`).
    """
    if not HAVE_NUMBA:
        return lambda function: function
    import numba

    return numba.njit(cache=True, **options)


def index_type(size: int) -> type[np.signedinteger]:
    """The CSR index type SciPy keeps for arrays of this size (int32 where it fits)."""
    return np.int32 if size < np.iinfo(np.int32).max else np.int64
