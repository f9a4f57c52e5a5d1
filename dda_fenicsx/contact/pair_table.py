"""Values kept per contact pair across increments, looked up and stored as arrays.

A pair is identified across increments by its key (point dof, segment body) (see
:class:`~dda_fenicsx.contact.ContactPairs`). The state keeps, per key, whether the pair is
still bonded, its accumulated slip, its last shear force and its Lemke basis. A
:class:`PairTable` holds such values for many keys with vectorized look-ups (a sorted
array of key codes and ``numpy.searchsorted``), so an increment of 40,000 pairs reads and
writes them without a Python loop over the pairs. It is a read-only
:class:`~collections.abc.Mapping` from key tuples to values, for inspection.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from dda_fenicsx.compiled import enabled, jit

__all__ = ["PairTable"]

_BODY_BITS = 32  # a key code is point_dof * 2**32 + segment_body


def pair_codes(keys: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """One int64 code per pair key (point dof, segment body): dof * 2**32 + body.

    The codes of the last read-only array of keys that owns its data (an increment's
    :attr:`ContactPairs.key <dda_fenicsx.contact.ContactPairs.key>`, looked up in several
    tables) are kept and returned again for it, as is their sort order
    (:func:`_sorted_unique`).

    Raises:
        ValueError: If the keys are not (P, 2) non-negative integers within range.
    """
    if _KEPT and keys is _KEPT[0].keys:
        return _KEPT[0].codes
    codes = _codes(keys)
    if isinstance(keys, np.ndarray) and keys.base is None and not keys.flags.writeable:
        codes.flags.writeable = False
        _KEPT[:] = [_KeptKeys(keys, codes)]
    return codes


@dataclass(eq=False)
class _KeptKeys:
    """The last read-only keys, their codes and, once sorted, the sorted codes and order."""

    keys: npt.NDArray[np.int64]
    codes: npt.NDArray[np.int64]
    sorted_codes: npt.NDArray[np.int64] | None = None
    order: npt.NDArray[np.intp] | None = None
    unique: bool = True
    rank: npt.NDArray[np.intp] | None = None
    """Where each key's code sits among the sorted codes (the inverse of ``order``)."""

    def sort(self) -> None:
        """Sort the codes once (:func:`_sorting`)."""
        if self.sorted_codes is not None:
            return
        self.order, sorted_codes, self.rank, self.unique = _sorting(self.codes)
        sorted_codes.flags.writeable = False  # shared by the tables made from these codes
        self.sorted_codes = sorted_codes

    def ranks(self) -> npt.NDArray[np.intp]:
        """:attr:`rank`, the codes sorted once."""
        self.sort()
        assert self.rank is not None
        return self.rank


def _sorting(
    codes: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.int64], npt.NDArray[np.intp], bool]:
    """The codes' stable sort order, the sorted codes, each code's rank, and uniqueness.

    The sort is numpy's (fast on the sorted runs of an analysis' keys); the ranks and
    the uniqueness check are one compiled pass (:func:`_ranked`).
    """
    order = np.argsort(codes, kind="stable")
    if enabled():
        sorted_codes, rank, unique = _ranked(codes, order)
        return order, sorted_codes, rank, unique
    sorted_codes = codes[order]
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    unique = not (sorted_codes.size > 1 and np.any(sorted_codes[1:] == sorted_codes[:-1]))
    return order, sorted_codes, rank, bool(unique)


_KEPT: list[_KeptKeys] = []


_KEY_RANGE = "pair keys must be (point dof < 2**31, body tag < 2**32), non-negative"


def _codes(keys: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """The codes of :func:`pair_codes`, computed."""
    keys = np.asarray(keys)
    if keys.size == 0:
        return np.zeros(0, dtype=np.int64)
    if keys.ndim != 2 or keys.shape[1] != 2:
        raise ValueError(f"pair keys must be a (P, 2) array, got shape {keys.shape}")
    keys = keys.astype(np.int64, copy=False)
    if enabled():
        codes, in_range = _coded(keys)
        if not in_range:
            raise ValueError(_KEY_RANGE)
        return codes
    if keys.min() < 0 or keys[:, 1].max() >= 2**_BODY_BITS or keys[:, 0].max() >= 2**31:
        raise ValueError(_KEY_RANGE)
    return (keys[:, 0] << _BODY_BITS) | keys[:, 1]


@jit()
def _coded(keys):  # pragma: no cover (compiled)
    """The codes ``dof * 2**32 + body`` of (P, 2) int64 keys, and whether all are in range."""
    codes = np.empty(keys.shape[0], dtype=np.int64)
    for k in range(keys.shape[0]):
        dof, body = keys[k, 0], keys[k, 1]
        if dof < 0 or body < 0 or body >= 2**_BODY_BITS or dof >= 2**31:
            return codes, False
        codes[k] = (dof << _BODY_BITS) | body
    return codes, True


@jit()
def _ranked(codes, order):  # pragma: no cover (compiled)
    """The codes sorted by ``order``, each code's rank among them, and uniqueness."""
    sorted_codes = codes[order]
    rank = np.empty_like(order)
    unique = True
    for k in range(order.size):
        rank[order[k]] = k
        if k and sorted_codes[k] == sorted_codes[k - 1]:
            unique = False
    return sorted_codes, rank, unique


def _sorted_unique(
    codes: npt.NDArray[np.int64], values: npt.NDArray[Any]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[Any]]:
    """Key codes and their value rows sorted by code (the kept codes sorted once).

    Raises:
        ValueError: If the rows do not match the codes, or a code repeats.
    """
    if values.shape[:1] != codes.shape:
        raise ValueError(f"{codes.size} pair keys but {values.shape[0]} rows of values")
    kept = _kept(codes)
    if kept is not None:
        kept.sort()
        if not kept.unique:
            raise ValueError("the pair keys of a PairTable must be unique")
        assert kept.sorted_codes is not None and kept.order is not None
        return kept.sorted_codes, values[kept.order]
    order, sorted_codes, _, unique = _sorting(codes)
    if not unique:
        raise ValueError("the pair keys of a PairTable must be unique")
    return sorted_codes, values[order]


def _kept(codes: npt.NDArray[np.int64]) -> _KeptKeys | None:
    """The kept keys whose codes these are, if they are (:func:`pair_codes`)."""
    return _KEPT[0] if _KEPT and codes is _KEPT[0].codes else None


class PairTable(Mapping[tuple[int, int], Any]):
    """Values per pair key, with vectorized :meth:`lookup` and :meth:`merged`.

    Args:
        keys: (K, 2) pair keys (point dof, segment body), unique.
        values: (K,) or (K, w) values, one row per key.

    Example::

        bonded = PairTable.empty(bool)
        bonded = bonded.merged(pairs.key, np.ones(len(pairs), dtype=bool))
        still = bonded.lookup(pairs.key, default=True)
    """

    __slots__ = ("_codes", "_values")

    def __init__(self, keys: npt.ArrayLike, values: npt.ArrayLike) -> None:
        self._codes, self._values = _sorted_unique(pair_codes(keys), np.asarray(values))

    @classmethod
    def empty(cls, dtype: npt.DTypeLike = float, width: int | None = None) -> PairTable:
        """A table without keys, for values of ``dtype`` (rows of ``width`` if given)."""
        shape = (0,) if width is None else (0, width)
        return cls(np.zeros((0, 2), dtype=np.int64), np.zeros(shape, dtype=dtype))

    # -- vectorized access --------------------------------------------------------------
    @property
    def keys_array(self) -> npt.NDArray[np.int64]:
        """(K, 2) the keys (point dof, segment body), in the table's (sorted) order."""
        return np.column_stack([self._codes >> _BODY_BITS, self._codes & (2**_BODY_BITS - 1)])

    @property
    def values_array(self) -> npt.NDArray[Any]:
        """The values, one row per key of :attr:`keys_array` (a copy)."""
        return self._values.copy()

    @property
    def width(self) -> int | None:
        """The length of each value row, or None for scalar values."""
        return None if self._values.ndim == 1 else int(self._values.shape[1])

    def _find(self, keys: npt.ArrayLike) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
        """Positions of the keys in the table, and which of them are present."""
        codes = pair_codes(keys)
        where = np.searchsorted(self._codes, codes)
        inside = where < self._codes.size
        found = np.zeros(codes.size, dtype=bool)
        found[inside] = self._codes[where[inside]] == codes[inside]
        return where, found

    def lookup(self, keys: npt.ArrayLike, default: Any) -> npt.NDArray[Any]:
        """The values of ``keys`` ((P, 2)), ``default`` for keys not in the table.

        The keys of the table itself (an analysis' steady state: this increment's pairs
        are the last one's) are read in one gather by their kept sort order.
        """
        kept = _kept(pair_codes(keys))
        if kept is not None:
            kept.sort()
            sorted_codes = kept.sorted_codes
            assert sorted_codes is not None
            same = sorted_codes is self._codes or np.array_equal(sorted_codes, self._codes)
            if kept.unique and same:
                return self._values[kept.ranks()]
        where, found = self._find(keys)
        shape = (found.size,) + self._values.shape[1:]
        out = np.full(shape, default, dtype=self._values.dtype)
        out[found] = self._values[where[found]]
        return out

    def contains(self, keys: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Mask of the ``keys`` ((P, 2)) present in the table."""
        return self._find(keys)[1]

    def merged(self, keys: npt.ArrayLike, values: npt.ArrayLike) -> PairTable:
        """A new table with ``values`` for ``keys`` (replaced or added), the rest kept.

        Merged on the key codes: the new keys sorted once, the kept ones are already (an
        analysis' steady state, the same keys every increment, only sorts the new ones).
        """
        keys = np.asarray(keys)
        codes, values = _sorted_unique(
            pair_codes(keys if keys.ndim == 2 else keys.reshape(-1, 2)),
            np.asarray(values, dtype=self._values.dtype),
        )
        if not np.array_equal(codes, self._codes):
            where = np.minimum(np.searchsorted(codes, self._codes), max(codes.size - 1, 0))
            keep = codes[where] != self._codes if codes.size else np.ones(len(self), bool)
            codes = np.concatenate([self._codes[keep], codes])
            values = np.concatenate([self._values[keep], values])
            order = np.argsort(codes, kind="stable")
            codes, values = codes[order], values[order]
        table = PairTable.__new__(PairTable)
        table._codes, table._values = codes, values
        return table

    def copy(self) -> PairTable:
        """A copy sharing no arrays with this table."""
        table = PairTable.__new__(PairTable)
        table._codes, table._values = self._codes.copy(), self._values.copy()
        return table

    # -- the Mapping interface (inspection) ----------------------------------------------
    def __getitem__(self, key: tuple[int, int]) -> Any:
        where, found = self._find(np.array([key], dtype=np.int64))
        if not found[0]:
            raise KeyError(key)
        value = self._values[where[0]]
        return value.copy() if isinstance(value, np.ndarray) else value.item()

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return (tuple(row) for row in self.keys_array.tolist())

    def __len__(self) -> int:
        return int(self._codes.size)

    def __repr__(self) -> str:
        return f"PairTable({len(self)} pairs, values {self._values.dtype}{self._values.shape[1:]})"
