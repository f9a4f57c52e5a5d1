"""Reader of the LCP test problems of Siconos Numerics (``numerics/src/LCP/test/data``)."""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt


def read_siconos(
    path: str | os.PathLike[str],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Read an LCP from a Siconos Numerics test file (``numerics/src/LCP/test/data``).

    Format (text, whitespace-separated): ``n``; storage type (0 = dense); rows; columns;
    rows and columns again; the ``n * n`` entries of M **column by column**; the ``n``
    entries of q. Anything after q (a comment naming the source) is ignored.

    Args:
        path: The ``.dat`` file.

    Returns:
        ``(M, q)`` as float arrays of shapes (n, n) and (n,).

    Raises:
        ValueError: if the header is not that of a dense square problem or numbers are
            missing.
    """
    with open(path, encoding="utf-8") as handle:
        tokens = handle.read().split()
    try:
        header = [int(tok) for tok in tokens[:6]]
    except ValueError as exc:
        raise ValueError(f"{path}: bad Siconos header: {exc}") from exc
    if len(header) < 6:
        raise ValueError(f"{path}: Siconos header needs 6 integers")
    n, storage, rows, cols, rows2, cols2 = header
    if storage != 0:
        raise ValueError(f"{path}: only dense storage (type 0) is supported, got {storage}")
    if not (n == rows == cols == rows2 == cols2) or n < 0:
        raise ValueError(f"{path}: inconsistent sizes in header {header}")
    numbers = tokens[6 : 6 + n * n + n]
    if len(numbers) < n * n + n:
        raise ValueError(f"{path}: expected {n * n + n} numbers after the header")
    values = np.array([float(tok) for tok in numbers])
    M = values[: n * n].reshape((n, n), order="F")
    return np.ascontiguousarray(M), values[n * n :].copy()
