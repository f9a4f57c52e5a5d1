"""PairTable: values per pair key, looked up and merged as arrays."""

import numpy as np
import pytest

from dda_fenicsx import compiled
from dda_fenicsx.analysis import PairTable


@pytest.fixture(autouse=True, params=["numba", "numpy"])
def kernels(request, monkeypatch):
    """Every test runs with the compiled key codes and sorting and with their numpy form."""
    if request.param == "numba" and not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(compiled, "USE_NUMBA", request.param == "numba")
    return request.param


def test_lookup_merge_and_mapping():
    table = PairTable(np.array([[5, 2], [1, 7], [3, 2]]), np.array([0.5, 1.5, 2.5]))
    asked = np.array([[3, 2], [9, 9], [5, 2], [1, 7]])
    np.testing.assert_array_equal(table.lookup(asked, -1.0), [2.5, -1.0, 0.5, 1.5])
    np.testing.assert_array_equal(table.contains(asked), [True, False, True, True])
    merged = table.merged(np.array([[9, 9], [5, 2]]), np.array([4.0, 6.0]))
    assert dict(merged) == {(1, 7): 1.5, (3, 2): 2.5, (5, 2): 6.0, (9, 9): 4.0}
    assert dict(table) == {(5, 2): 0.5, (1, 7): 1.5, (3, 2): 2.5}  # unchanged
    assert merged[(9, 9)] == 4.0 and len(merged) == 4
    with pytest.raises(KeyError):
        table[(9, 9)]


def test_rows_of_booleans_and_empty():
    empty = PairTable.empty(bool, 4)
    assert len(empty) == 0 and empty.width == 4 and not empty
    rows = np.array([[True, False, False, True], [False, True, True, False]])
    table = empty.merged(np.array([[4, 1], [2, 1]]), rows)
    found = table.lookup(np.array([[2, 1], [0, 0]]), False)
    np.testing.assert_array_equal(found, [rows[1], [False] * 4])
    assert found.dtype == bool and table.width == 4
    copy = table.copy()
    np.testing.assert_array_equal(copy.values_array, table.values_array)


def test_invalid_keys():
    with pytest.raises(ValueError, match="unique"):
        PairTable(np.array([[1, 2], [1, 2]]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"\(P, 2\)"):
        PairTable(np.array([1, 2, 3]), np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="rows of values"):
        PairTable(np.array([[1, 2]]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="non-negative"):
        PairTable(np.array([[-1, 2]]), np.array([1.0]))


def test_read_only_keys_are_coded_and_sorted_once_and_give_the_same_tables():
    keys = np.array([[7, 1], [3, 2], [5, 1]], dtype=np.int64)
    keys.flags.writeable = False  # an increment's pair keys
    first = PairTable(keys, np.array([1.0, 2.0, 3.0]))
    again = first.merged(keys, np.array([4.0, 5.0, 6.0]))
    assert again[(3, 2)] == 5.0 and again[(7, 1)] == 4.0 and len(again) == 3
    np.testing.assert_array_equal(again.lookup(keys, 0.0), [4.0, 5.0, 6.0])
    writable = keys.copy()  # equal keys in another array: the same look-ups
    np.testing.assert_array_equal(again.lookup(writable, 0.0), [4.0, 5.0, 6.0])
    writable[0] = [9, 9]  # changed in place: looked up anew
    np.testing.assert_array_equal(again.lookup(writable, 0.0), [0.0, 5.0, 6.0])
    with pytest.raises(ValueError, match="unique"):
        PairTable(np.array([[1, 1], [1, 1]]), np.zeros(2))


def test_the_next_increments_keys_read_a_table_of_the_same_keys_in_their_own_order():
    """A new key array (the next increment's pairs) reads a table by the keys' values.

    Read-only keys equal as a set to the table's or not, repeated or not: the values of
    a per-key look-up, in the keys' own order.
    """
    table = PairTable(
        np.array([[7, 1], [3, 2], [5, 1]]), np.array([[1.0, 1.5], [2.0, 2.5], [3.0, 3.5]])
    )
    reference = {(7, 1): [1.0, 1.5], (3, 2): [2.0, 2.5], (5, 1): [3.0, 3.5]}
    for rows in (
        [[5, 1], [7, 1], [3, 2]],
        [[3, 2], [5, 1]],
        [[5, 1], [9, 9], [7, 1]],
        [[5, 1], [5, 1], [3, 2]],
    ):
        keys = np.array(rows, dtype=np.int64)
        keys.flags.writeable = False  # read-only and owning its data: its codes are kept
        expected = [reference.get(tuple(row), [-1.0, -1.0]) for row in rows]
        np.testing.assert_array_equal(table.lookup(keys, -1.0), expected)
        np.testing.assert_array_equal(table.lookup(keys, -1.0), expected)  # sorted once
