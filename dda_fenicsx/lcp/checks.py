"""The input checks of :func:`~dda_fenicsx.lcp.lemke`.

Complex M, q or d raise ``TypeError`` (the imaginary part is never dropped); NaN or inf,
wrong shapes, a covering vector that is not positive, a basis of the wrong size or a
non-positive tolerance or a negative resolution ``atol`` raise ``ValueError``, each
naming the argument.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.lcp.structured import MixedLCP
from dda_fenicsx.lcp.types import LCPBasis


class _ComplexInputError(TypeError, ValueError):
    """Complex M, q or d: a TypeError (and, as before for a complex sparse M, a ValueError)."""


def _refuse_complex(name: str, value: Any) -> None:
    """Raise :class:`_ComplexInputError` for complex data (never drop its imaginary part)."""
    dtype = getattr(value, "dtype", None)
    if (dtype is not None and dtype.kind == "c") or (dtype is None and np.iscomplexobj(value)):
        raise _ComplexInputError(f"{name} must be a real array, got complex data")


def _as_finite(name: str, value: object, ndim: int) -> npt.NDArray[np.float64]:
    """``value`` as a real float array of ``ndim`` dimensions without NaN or inf."""
    _refuse_complex(name, value)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real array: {exc}") from exc
    if array.ndim != ndim:
        kind = "a square matrix" if ndim == 2 else "a vector"
        raise ValueError(f"{name} must be {kind} ({ndim}-D), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or inf")
    return array


def _check_sparse_matrix(M: Any) -> scipy.sparse.csc_array | scipy.sparse.csr_array:
    """The checks of :func:`_as_finite` for a scipy.sparse M; returns it as float CSC or CSR.

    A CSR M stays CSR (its columns are only formed where the solve needs them), any
    other format becomes CSC; duplicate entries are summed in a copy.
    """
    if M.ndim != 2:
        raise ValueError(f"M must be a square matrix (2-D), got shape {M.shape}")
    _refuse_complex("M", M)
    if M.dtype.kind not in "biuf":
        raise ValueError(f"M must be a real array: its dtype is {M.dtype}")
    canonical = M.format in ("csr", "csc") and M.has_canonical_format  # kept by the copy
    if M.format == "csr":
        M = scipy.sparse.csr_array(M, dtype=float)
    else:
        M = scipy.sparse.csc_array(M, dtype=float)
    if canonical:
        M.has_canonical_format = True
    elif not M.has_canonical_format:
        M = M.copy()
        M.sum_duplicates()
    if not np.isfinite(M.data).all():
        raise ValueError("M contains NaN or inf")
    return M


def _check_resolution(atol: object, n: int) -> npt.NDArray[np.float64] | None:
    """``atol`` of :func:`~dda_fenicsx.lcp.lemke` as a vector of n entries (or None)."""
    if atol is None:
        return None
    _refuse_complex("atol", atol)
    try:
        resolution = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"atol must be a scalar or a vector of length {n}: {exc}") from exc
    if not (np.isfinite(resolution).all() and np.all(resolution >= 0.0)):
        raise ValueError("atol must be finite and non-negative (the rows' resolution)")
    return resolution


def _check_inputs(
    M: object, q: object, d: object, basis: LCPBasis | None, tol: float | None
) -> tuple[
    npt.NDArray[np.float64] | scipy.sparse.csc_array | scipy.sparse.csr_array | MixedLCP,
    npt.NDArray[np.float64],
    npt.NDArray[np.float64] | None,
]:
    """Check the arguments of :func:`~dda_fenicsx.lcp.lemke`; return M, q and d as floats.

    A dense M that is neither C- nor Fortran-contiguous is copied to C order; a sparse
    M becomes a float CSC (or, if given as CSR, CSR) array without duplicate entries; a
    :class:`~dda_fenicsx.lcp.structured.MixedLCP` was checked when it was made.
    """
    matrix: npt.NDArray[np.float64] | scipy.sparse.csc_array | MixedLCP
    if isinstance(M, MixedLCP):
        matrix = M
    elif scipy.sparse.issparse(M):
        matrix = _check_sparse_matrix(M)
    else:
        matrix = _as_finite("M", M, 2)
        if not (matrix.flags.c_contiguous or matrix.flags.f_contiguous):
            matrix = np.ascontiguousarray(matrix)
    if matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"M must be square, got shape {matrix.shape}")
    n = matrix.shape[0]
    vector = _as_finite("q", q, 1)
    if vector.shape != (n,):
        raise ValueError(f"shape mismatch: M is {matrix.shape} but q has shape {vector.shape}")
    covering = None
    if d is not None:
        covering = _as_finite("d", d, 1)
        if covering.shape != (n,):
            raise ValueError(
                f"shape mismatch: M is {matrix.shape} but d has shape {covering.shape}"
            )
        if not np.all(covering > 0):
            raise ValueError("covering vector d must be positive (d > 0 entrywise)")
    if basis is not None:
        if not isinstance(basis, LCPBasis):
            raise TypeError(f"basis must be an LCPBasis or None, got {type(basis).__name__}")
        if basis.n != n:
            raise ValueError(f"basis is for an LCP of size {basis.n}, but M is {matrix.shape}")
    if tol is not None and not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be positive and finite, got {tol!r}")
    return matrix, vector, covering
