"""Pictures of results: plot_result, plot_deformed and what they draw (result_picture)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from dda_fenicsx.plot.magnification import magnification
from dda_fenicsx.plot.nodal import _pair_displacement, vertex_values
from dda_fenicsx.plot.rendering import (
    BODY_COLOURS,
    FORCE_COLOUR,
    STATE_COLOURS,
    STATE_NAMES,
    ZONE_COLOURS,
    ZONE_NAMES,
    _add_contact_points,
    _add_legend,
    _frame,
    _offscreen_pyvista,
    _rgb,
    _save,
)

__all__ = ["Picture", "plot_deformed", "plot_result", "point_body_force", "result_picture"]

_STRESS_COMPONENTS = ("von_mises", "xx", "yy", "xy")
_PLASTIC_COMPONENTS = ("plastic_zone", "equivalent_plastic_strain")


@dataclass(eq=False)
class Picture:
    """Everything :func:`plot_result` draws, as numbers (returned by :func:`result_picture`).

    Attributes:
        scale: The displacement factor drawn (and printed in the title).
        size: The model size (largest extent of the reference configuration).
        points: (N, 3) drawn mesh nodes: reference + ``scale`` x displacement.
        cells: VTK cell connectivity of the mesh (as ``dolfinx.plot.vtk_mesh`` gives it).
        cell_types: VTK cell types.
        triangles: (C, 3) node indices of the cells' vertices, in cell order.
        cell_body: (C,) body of each cell (a cell tag value when the result carries
            ``cell_body``, else a connected-component number).
        scalar_cells: (C,) True where the cell is coloured on the colour bar.
        cell_values: (C,) the colour-bar value (NaN where ``scalar_cells`` is False).
        cell_colours: (C, 3) RGB in [0, 1] of the cells with a categorical colour (by body
            or by plastic zone); NaN where ``scalar_cells`` is True.
        label: Colour-bar label (``""`` without a colour bar).
        legend: (text, colour) of every legend entry, in order.
        contact_points: (P, 3) drawn pair positions (their displacement magnified too).
        contact_states: (P,) pair state codes (0 open, 1 stick, 2 slip).
        force_vectors: (P, 3) drawn contact-force arrows (start at ``contact_points``), or
            None when no forces are drawn.
        text: The title line.
    """

    scale: float
    size: float
    points: npt.NDArray
    cells: npt.NDArray
    cell_types: npt.NDArray
    triangles: npt.NDArray
    cell_body: npt.NDArray
    scalar_cells: npt.NDArray
    cell_values: npt.NDArray
    cell_colours: npt.NDArray
    label: str
    legend: list[tuple[str, str]]
    contact_points: npt.NDArray
    contact_states: npt.NDArray
    force_vectors: npt.NDArray | None
    text: str


def result_picture(
    result,
    *,
    component: str = "von_mises",
    scale: float | None = None,
    title: str = "",
    forces: bool | None = None,
) -> Picture:
    """What :func:`plot_result` draws for ``result`` (same arguments).

    Args:
        result: An :class:`dda_fenicsx.results.IncrementResult`.
        component: See :func:`plot_result`.
        scale: See :func:`plot_result`.
        title: See :func:`plot_result`.
        forces: See :func:`plot_result`.

    Returns:
        The picture's content.

    Raises:
        ValueError: For an unknown component, or a plastic one without plasticity.
    """
    from dolfinx import plot

    from dda_fenicsx._compat import geometry_dofmap

    if component not in _STRESS_COMPONENTS + _PLASTIC_COMPONENTS:
        raise ValueError(
            f"unknown component {component!r}; use 'von_mises', 'xx', 'yy', 'xy', "
            "'plastic_zone' or 'equivalent_plastic_strain'"
        )
    if component in _PLASTIC_COMPONENTS and result.plastic is None:
        raise ValueError(f"component {component!r} needs a model with MohrCoulomb bodies")
    u = result.displacement
    mesh = u.function_space.mesh
    cells, cell_types, points = plot.vtk_mesh(mesh)
    num_cells = len(cell_types)
    triangles = np.asarray(geometry_dofmap(mesh))[:num_cells, :3]
    values = vertex_values(u)
    reference = points.copy()
    if result.coordinates is not None:  # the mesh moved with the displacement
        reference = result.coordinates.copy()
        reference[:, :2] -= values
    size = float(np.ptp(reference[:, :2], axis=0).max())

    sigma = result.stress.x.array.reshape(-1, 4)
    if sigma.shape[0] != num_cells:  # DG1 stress (P2 displacement): average per cell
        sigma = sigma.reshape(num_cells, -1, 4).mean(axis=1)
    cell_body, by_body, body_label = _bodies(result, triangles, sigma)

    yielding = np.zeros(num_cells, dtype=bool)
    if result.plastic is not None:
        plastic_cells, cell_zone = result.plastic.per_cell(result.plastic.zone, "max")
        yielding[plastic_cells[cell_zone == 2]] = True
    if scale is None:
        # the magnification comes from the part of the model that is not flowing now
        flowing = np.zeros(len(reference), dtype=bool)
        flowing[triangles[yielding].ravel()] = True
        scale = magnification(reference, values, triangles, measured=~flowing)
    scale = float(scale)
    deformed = reference.copy()
    deformed[:, :2] += scale * values

    legend: list[tuple[str, str]] = []
    colours = np.full((num_cells, 3), np.nan)
    scalar_cells = ~by_body
    cell_values = np.full(num_cells, np.nan)
    if component == "plastic_zone":
        zone = np.zeros(num_cells, dtype=int)
        plastic_cells, cell_zone = result.plastic.per_cell(result.plastic.zone, "max")
        zone[plastic_cells] = cell_zone
        for code, colour in ZONE_COLOURS.items():
            colours[(zone == code) & ~by_body] = _rgb(colour)
            count = int(np.sum((zone == code) & ~by_body))
            legend.append((f"{ZONE_NAMES[code]} ({count} cells)", colour))
        scalar_cells = np.zeros(num_cells, dtype=bool)
        label = ""
    elif component == "equivalent_plastic_strain":
        cell_values[:] = 0.0
        plastic_cells, strain = result.plastic.per_cell(result.plastic.equivalent_plastic_strain)
        cell_values[plastic_cells] = strain
        label = "equivalent plastic strain"
    else:
        sxx, sxy, syy = sigma[:, 0], sigma[:, 1], sigma[:, 3]
        cell_values = {
            "von_mises": np.sqrt(sxx**2 - sxx * syy + syy**2 + 3 * sxy**2),
            "xx": sxx,
            "yy": syy,
            "xy": sxy,
        }[component].copy()
        label = f"stress {component} (Pa)"
    cell_values[~scalar_cells] = np.nan
    if not scalar_cells.any():
        label = ""
    body_ids = [int(b) for b in np.unique(cell_body[by_body])]
    for number, body in enumerate(body_ids):
        colour = BODY_COLOURS[number % len(BODY_COLOURS)]
        colours[by_body & (cell_body == body)] = _rgb(colour)
        if len(body_ids) <= 6:
            legend.append((body_label[body], colour))
    if len(body_ids) > 6:
        legend.append((f"{len(body_ids)} rigid bodies, coloured by body", BODY_COLOURS[0]))

    contacts = result.contacts
    contact_points = np.zeros((len(contacts), 3))
    force_vectors = None
    if len(contacts):
        contact_points[:, :2] = contacts.position
        # pair positions are in the current configuration: magnify their displacement too
        contact_points[:, :2] += (scale - 1.0) * _pair_displacement(result, contacts)
        for code, colour in STATE_COLOURS.items():
            legend.append((f"{STATE_NAMES[code]} ({int(np.sum(contacts.state == code))})", colour))
        if forces is None:
            forces = bool(by_body.any()) or "dda" in set(_body_kinds(result).values())
        if forces:
            force = point_body_force(contacts)
            longest = float(np.linalg.norm(force, axis=1).max())
            if longest > 0:
                force_vectors = np.zeros((len(contacts), 3))
                force_vectors[:, :2] = force * (0.08 * size / longest)
                legend.append((f"force on point body (max {longest:.3g} N/m)", FORCE_COLOUR))
    magnified = "true scale" if scale == 1.0 else f"x{scale:.3g}"
    text = f"{title}  (displacement {magnified})".strip()
    return Picture(
        scale=scale,
        size=size,
        points=deformed,
        cells=cells,
        cell_types=cell_types,
        triangles=triangles,
        cell_body=cell_body,
        scalar_cells=scalar_cells,
        cell_values=cell_values,
        cell_colours=colours,
        label=label,
        legend=legend,
        contact_points=contact_points,
        contact_states=np.asarray(contacts.state),
        force_vectors=force_vectors,
        text=text,
    )


def point_body_force(contacts) -> npt.NDArray[np.float64]:
    """Contact force (fx, fy) on each pair's point body: ``p n - tau t``, (P, 2).

    Args:
        contacts: A :class:`dda_fenicsx.results.ContactResults`.

    Returns:
        The forces (N per unit thickness).
    """
    n = np.asarray(contacts.normal, dtype=float)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return contacts.normal_force[:, None] * n - contacts.shear_force[:, None] * t


def _body_kinds(result) -> dict[int, str]:
    return dict(getattr(result, "body_kinds", None) or {})


def _bodies(result, triangles: npt.NDArray, sigma: npt.NDArray):
    """Body of each cell, which cells are coloured by body, and a legend text per body.

    With ``result.cell_body`` (and ``body_kinds``, ``body_names``) the model's bodies are
    used and rigid bodies are coloured by body. Without, bodies are the connected parts of
    the mesh (bodies in contact share no nodes), and a body whose stress is identically
    zero (a rigid body's) is coloured by body.
    """
    num_cells = len(triangles)
    cell_body = getattr(result, "cell_body", None)
    if cell_body is not None:
        cell_body = np.asarray(cell_body)[:num_cells].astype(int)
        kinds = _body_kinds(result)
        names = dict(getattr(result, "body_names", None) or {})
        by_body = np.array([kinds.get(int(b)) == "rigid" for b in cell_body], dtype=bool)
        labels = {int(b): f"{names.get(int(b), f'body {b}')} (rigid)" for b in np.unique(cell_body)}
        return cell_body, by_body, labels
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nodes = int(triangles.max()) + 1 if num_cells else 0
    rows = np.repeat(np.arange(num_cells), triangles.shape[1])
    incidence = coo_matrix((np.ones(rows.size), (rows, triangles.ravel())), (num_cells, nodes))
    adjacency = (incidence @ incidence.T).tocsr()
    _, cell_body = connected_components(adjacency, directed=False)
    zero = np.all(sigma == 0.0, axis=1)
    by_body = np.zeros(num_cells, dtype=bool)
    for body in np.unique(cell_body):
        mine = cell_body == body
        by_body[mine] = bool(zero[mine].all())
    labels = {int(b): f"body {b + 1} (zero stress)" for b in np.unique(cell_body)}
    return cell_body, by_body, labels


def plot_result(
    result,
    filename: str | Path,
    *,
    component: str = "von_mises",
    scale: float | None = None,
    title: str = "",
    focus: tuple[float, float] | None = None,
    zoom: float = 1.0,
    forces: bool | None = None,
) -> Path:
    """Write a PNG of an increment: deformed bodies coloured by stress, pairs by state.

    Deformable bodies (``"fe"``, ``"dda"``) are coloured by ``component``; rigid bodies,
    whose stress is not computed, are coloured by body. Pairs are points coloured by state
    (open grey, stick blue, slip red: every state is in the legend with its count). The
    title tells the displacement factor drawn (see :func:`magnification`).

    Args:
        result: An :class:`dda_fenicsx.results.IncrementResult`.
        filename: Output PNG path; parent folders are created.
        component: ``"von_mises"`` (plane, from the in-plane stress), ``"xx"``, ``"yy"``,
            ``"xy"``; or, for Mohr-Coulomb bodies, ``"plastic_zone"`` (categorical: elastic,
            yielded earlier, yielding now) or ``"equivalent_plastic_strain"``.
        scale: Displacement magnification; by default :func:`magnification`: 1 for a
            round-off or an already visible displacement, else the largest displacement
            outside the cells yielding now is drawn as 5 % of the model size, capped at
            :data:`MAX_SCALE` and so that no cell folds over.
        title: Text at the top of the picture.
        focus: Point (x, y) to centre the view on, e.g. a contact zone.
        zoom: Camera zoom factor about ``focus`` (1: the whole model).
        forces: Draw the contact forces as arrows on each pair's point body (length
            proportional to the force; the longest is 8 % of the model size). By default,
            for block systems: when the model has rigid or DDA bodies.

    Returns:
        The path written.
    """
    picture = result_picture(result, component=component, scale=scale, title=title, forces=forces)
    pyvista = _offscreen_pyvista()
    grid = pyvista.UnstructuredGrid(picture.cells, picture.cell_types, picture.points)
    plotter = pyvista.Plotter(off_screen=True, window_size=(1100, 750))
    scalar = picture.scalar_cells
    if scalar.any():
        part = grid.extract_cells(np.flatnonzero(scalar))
        part.cell_data[picture.label] = picture.cell_values[scalar]
        plotter.add_mesh(
            part,
            scalars=picture.label,
            show_edges=False,
            cmap="viridis",
            scalar_bar_args={"vertical": True, "position_x": 0.87, "position_y": 0.15},
        )
    if (~scalar).any():
        part = grid.extract_cells(np.flatnonzero(~scalar))
        part.cell_data["colour"] = np.round(255 * picture.cell_colours[~scalar]).astype(np.uint8)
        plotter.add_mesh(part, scalars="colour", rgb=True, show_edges=False, lighting=False)
    plotter.add_mesh(grid.extract_feature_edges(), color="black", line_width=1)
    _add_contact_points(plotter, picture.contact_points, picture.contact_states, 9)
    if picture.force_vectors is not None:
        drawn = np.linalg.norm(picture.force_vectors, axis=1) > 0
        plotter.add_arrows(
            picture.contact_points[drawn], picture.force_vectors[drawn], color=FORCE_COLOUR
        )
    if picture.legend:
        _add_legend(plotter, picture.legend)
    plotter.add_text(picture.text, font_size=10, position="upper_edge")
    plotter.view_xy()
    if focus is None:  # the model between the legend (left) and the colour bar (right)
        drawn = [picture.points[:, :2], picture.contact_points[:, :2]]
        if picture.force_vectors is not None:
            drawn.append(picture.contact_points[:, :2] + picture.force_vectors[:, :2])
        left = 0.33 if picture.legend else 0.05
        right = 0.85 if picture.scalar_cells.any() else 0.95
        _frame(plotter, np.vstack(drawn), left=left, right=right)
    else:
        plotter.set_focus((focus[0], focus[1], 0.0))
        plotter.set_position((focus[0], focus[1], plotter.camera.distance))
    plotter.camera.zoom(zoom)
    return _save(plotter, filename)


def plot_deformed(
    displacement,
    filename: str | Path,
    *,
    scale: float | None = None,
    title: str = "",
    scalar_name: str = "|u| (m)",
) -> Path:
    """Write a PNG of the mesh warped by a displacement field, coloured by its magnitude.

    Args:
        displacement: A vector-valued ``dolfinx.fem.Function`` (Lagrange, degree 1 or 2).
        filename: Output PNG path; parent folders are created.
        scale: Warp factor; by default :func:`magnification` with the largest displacement
            drawn as 10 % of the mesh size (1 for round-off or a visible displacement).
        title: Text drawn at the top of the picture.
        scalar_name: Colour bar label.

    Returns:
        The path written.
    """
    pyvista = _offscreen_pyvista()
    from dolfinx import plot

    space = displacement.function_space
    cells, cell_types, points = plot.vtk_mesh(space)
    grid = pyvista.UnstructuredGrid(cells, cell_types, points)
    values = displacement.x.array.reshape(-1, space.dofmap.index_map_bs)
    vectors = np.zeros((values.shape[0], 3))
    vectors[:, : values.shape[1]] = values
    grid.point_data["u"] = vectors
    grid.point_data[scalar_name] = np.linalg.norm(vectors, axis=1)
    if scale is None:
        scale = magnification(points, vectors[:, :2], _vtk_triangles(cells), fraction=0.1)
    warped = grid.warp_by_vector("u", factor=scale)
    plotter = pyvista.Plotter(off_screen=True, window_size=(900, 700))
    plotter.add_mesh(grid, style="wireframe", color="lightgray")
    plotter.add_mesh(
        warped,
        scalars=scalar_name,
        show_edges=True,
        cmap="viridis",
        scalar_bar_args={"vertical": True, "position_x": 0.85, "position_y": 0.1},
    )
    magnified = "true scale" if scale == 1.0 else f"x{scale:.3g}"
    plotter.add_text(f"{title}  (displacement {magnified})".strip(), font_size=10)
    plotter.view_xy()
    return _save(plotter, filename)


def _vtk_triangles(cells: npt.NDArray) -> npt.NDArray[np.float64] | None:
    """The first three nodes (the vertices) of each cell of a uniform VTK cell array."""
    cells = np.asarray(cells)
    if not len(cells):
        return None
    per_cell = int(cells[0]) + 1
    if cells.size % per_cell or per_cell < 4:
        return None
    return cells.reshape(-1, per_cell)[:, 1:4]


# Re-exported for code that imported them from here (the private helpers included).
_REEXPORTED = (
    _add_contact_points,
    _add_legend,
    _frame,
    _offscreen_pyvista,
    _pair_displacement,
    _rgb,
    _save,
)
