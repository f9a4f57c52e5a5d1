"""Cell tags of a multi-body mesh grouped by body, in one pass over the tags."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from dolfinx import mesh as dmesh


def cells_by_tag(cell_tags: dmesh.MeshTags) -> dict[int, npt.NDArray[np.int32]]:
    """Return tag -> the indices of its cells, in increasing order (``cell_tags.find``)."""
    order = np.argsort(cell_tags.values, kind="stable")
    values = cell_tags.values[order]
    indices = cell_tags.indices[order].astype(np.int32)
    tags, starts = np.unique(values, return_index=True)
    pieces = np.split(indices, starts[1:])
    return {tag: piece for tag, piece in zip(tags.tolist(), pieces, strict=True)}


def bodies_share_vertices(cell_to_vertex: npt.NDArray[np.int32], cell_tags: dmesh.MeshTags) -> bool:
    """Whether a mesh vertex belongs to cells of two different tags."""
    tag_of_cell = np.zeros(len(cell_to_vertex), dtype=np.int64)
    tag_of_cell[cell_tags.indices] = cell_tags.values
    tag = np.repeat(tag_of_cell, cell_to_vertex.shape[1])
    pairs = np.unique(np.stack([cell_to_vertex.ravel().astype(np.int64), tag]), axis=1)
    return bool(np.any(pairs[0, 1:] == pairs[0, :-1]))


def first_shared_vertices(
    cell_to_vertex: npt.NDArray[np.int32], bodies: list[tuple[str, int, npt.NDArray[np.int32]]]
) -> tuple[int, str, int]:
    """Name the first body, in order, with vertices of an earlier body of another tag.

    Args:
        cell_to_vertex: The vertices of each cell.
        bodies: (name, tag, cells) of the bodies, in order.

    Returns:
        (tag of the earlier body owning the first shared vertex, name of the body, the
        number of its vertices owned by other bodies).

    Raises:
        ValueError: If no body shares a vertex.
    """
    owner = np.full(int(cell_to_vertex.max(initial=-1)) + 1, -1, dtype=np.int64)
    for name, tag, cells in bodies:
        vertices = np.unique(cell_to_vertex[cells])
        shared = vertices[(owner[vertices] >= 0) & (owner[vertices] != tag)]
        if len(shared):
            return int(owner[shared[0]]), name, len(shared)
        owner[vertices] = tag
    raise ValueError("no two bodies share a vertex")
