"""Overlap checks of the contact search: penetration beyond a tolerance, a body inside another.

Bodies may touch but not overlap (docs/method.md, section 4). The contact pairs measure the
penetration near another body's boundary (:func:`check_penetration`); a boundary point far
from the other body's boundary but inside its bounding box is located in that body's
triangles (:func:`_check_enclosed`), which finds a body placed entirely inside another.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.contact.pairs import ContactPairs
from dda_fenicsx.model import Model


def check_penetration(pairs: ContactPairs, model: Model, overlap_tolerance: float) -> None:
    """Raise ValueError if the deepest pair penetrates beyond ``overlap_tolerance``.

    The deepest pair is the first pair of smallest gap g0 (in the pairs' order).

    Raises:
        ValueError: Naming the two bodies, the depth and the position.
    """
    deepest = np.argmin(pairs.gap) if len(pairs) else None
    if deepest is not None and pairs.gap[deepest] < -overlap_tolerance:
        where = tuple(float(v) for v in np.round(pairs.position[deepest], 6))
        raise ValueError(
            f"bodies {model.body_name(int(pairs.point_body[deepest]))!r} and "
            f"{model.body_name(int(pairs.segment_body[deepest]))!r} overlap by "
            f"{-pairs.gap[deepest]:.3g} at {where} "
            f"(tolerance {overlap_tolerance:.3g}); move them apart so they touch at most"
        )


def _check_enclosed(
    model: Model,
    geometry: BoundaryGeometry,
    points: npt.NDArray[np.integer],
    other: npt.NDArray[np.integer],
    search_distance: float,
) -> None:
    """Raise ValueError if a boundary point lies inside another body, far from its boundary.

    The contact pairs measure penetration only near the other body's boundary: a body
    placed entirely inside another (no boundary nearby) has no pairs. The candidates are
    boundary points inside the other body's bounding box and farther than the search
    reach from its boundary; each is located in the other body's triangles (the body's
    exact region, holes and concave sides included) with DOLFINx's bounding-box tree.

    Args:
        model: The model (its mesh holds the current coordinates).
        geometry: The boundary in the current configuration.
        points: The candidate boundary points (the first found inside is reported).
        other: The body tag each candidate may lie inside.
        search_distance: The search distance, for the message.

    Raises:
        ValueError: Naming the two bodies, if a candidate point lies inside the other body.
    """
    from dolfinx import geometry as dgeometry

    topology, point_xy = geometry.topology, geometry.point_coordinates
    other = np.asarray(other, dtype=np.int64)
    msh = model.mesh
    tdim = msh.topology.dim
    cell_body = np.zeros(msh.topology.index_map(tdim).size_local, dtype=np.int64)
    cell_body[model.cell_tags.indices] = model.cell_tags.values
    cells = np.flatnonzero(np.isin(cell_body, np.unique(other))).astype(np.int32)
    tree = dgeometry.bb_tree(msh, tdim, entities=cells)

    def inside(
        chosen: npt.NDArray[np.integer], body: npt.NDArray[np.integer]
    ) -> npt.NDArray[np.bool_]:
        """Mask of the boundary points ``chosen`` that lie in a triangle of ``body``."""
        xyz = np.zeros((len(chosen), 3))
        xyz[:, :2] = point_xy[chosen]
        colliding = dgeometry.compute_colliding_cells(
            msh, dgeometry.compute_collisions_points(tree, xyz), xyz
        )
        owner = np.repeat(np.arange(len(chosen)), np.diff(colliding.offsets))
        hit = cell_body[colliding.array] == body[owner]
        return np.bincount(owner[hit], minlength=len(chosen)) > 0

    found = inside(points, other)
    if not found.any():
        return
    first = int(np.flatnonzero(found)[0])
    body, enclosing = int(topology.point_body[points[first]]), int(other[first])
    name, enclosing_name = model.body_name(body), model.body_name(enclosing)
    own = np.flatnonzero(topology.point_body == body)
    where = tuple(float(v) for v in np.round(point_xy[points[first]], 6))
    extent = (
        f"{name!r} lies entirely inside {enclosing_name!r}"
        if inside(own, np.full(len(own), enclosing)).all()
        else f"a boundary point of {name!r} lies inside {enclosing_name!r}"
    )
    raise ValueError(
        f"bodies {name!r} and {enclosing_name!r} overlap: {extent} (e.g. at {where}, farther "
        f"than the search distance {search_distance:.3g} from the boundary of "
        f"{enclosing_name!r}); move {name!r} out of {enclosing_name!r} so they touch at most "
        "(bodies may not overlap)"
    )
