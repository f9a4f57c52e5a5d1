"""Offscreen pyvista pictures of results (PNG, no display needed).

What a picture shows is computed by public helpers that the drawing uses, so that it can
be checked without looking at pixels: :func:`magnification` (the displacement factor),
:func:`result_picture` (everything :func:`plot_result` draws) and :func:`animation_frames`
(everything :func:`animate` draws).
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROUND_OFF = 1e-9
"""Largest displacement, relative to the model size, that is taken as round-off."""

MAX_SCALE = 1e5
"""Largest displacement magnification chosen by default."""

STATE_COLOURS = {0: "#7f7f7f", 1: "#1f77b4", 2: "#d62728"}
"""Colour of each contact pair state (0 open: grey, 1 stick: blue, 2 slip: red)."""

STATE_NAMES = {0: "open", 1: "stick", 2: "slip"}
"""Name of each contact pair state."""

ZONE_COLOURS = {0: "#9ecae1", 1: "#fdae6b", 2: "#d94801"}
"""Colour of each plastic zone code (0 elastic, 1 yielded earlier, 2 yielding now)."""

ZONE_NAMES = {0: "elastic", 1: "yielded earlier", 2: "yielding now"}
"""Name of each plastic zone code."""

BODY_COLOURS = (
    "#66c2a5",
    "#fc8d62",
    "#8da0cb",
    "#e78ac3",
    "#a6d854",
    "#e5c494",
    "#bcbd22",
    "#17becf",
)
"""Categorical colours of bodies coloured by body (rigid bodies), used in turn."""

FORCE_COLOUR = "#000000"
"""Colour of the contact-force arrows."""

_STRESS_COMPONENTS = ("von_mises", "xx", "yy", "xy")
_PLASTIC_COMPONENTS = ("plastic_zone", "equivalent_plastic_strain")


def magnification(
    reference: np.ndarray,
    displacement: np.ndarray,
    triangles: np.ndarray | None = None,
    *,
    measured: np.ndarray | None = None,
    fraction: float = 0.05,
    max_scale: float = MAX_SCALE,
    round_off: float = ROUND_OFF,
    keep_area: float = 0.5,
) -> float:
    """The displacement factor of a picture: magnify what is too small to see, nothing else.

    * 1 (true scale) when the largest displacement is round-off: at most ``round_off``
      times the model size (the largest extent of ``reference``);
    * otherwise the factor that draws the largest displacement of the ``measured`` nodes
      as ``fraction`` of the model size, but at most ``max_scale``, and at most the factor
      at which a triangle of ``triangles`` would shrink below ``keep_area`` of its area
      (a magnified localized displacement, such as the flow at a footing corner, would
      otherwise fold elements over);
    * never less than 1: a displacement that is already visible is drawn at true scale.

    Args:
        reference: (N, 2 or 3) node positions of the undeformed picture.
        displacement: (N, 2) displacement of the nodes.
        triangles: (C, 3) node indices of the cells checked for folding (None: no check).
        measured: Boolean mask (N,) of the nodes whose displacement sets the factor, e.g.
            the nodes outside cells flowing plastically (None or none set: all nodes).
        fraction: Drawn size of the largest measured displacement, relative to the model.
        max_scale: Largest factor.
        round_off: Relative displacement below which the picture is drawn at true scale.
        keep_area: Smallest drawn area of a cell, relative to its true area.

    Returns:
        The factor (>= 1).
    """
    reference = np.asarray(reference, dtype=float)[:, :2]
    displacement = np.asarray(displacement, dtype=float)[:, :2]
    if not len(reference):
        return 1.0
    size = float(np.ptp(reference, axis=0).max()) or 1.0
    length = np.linalg.norm(displacement, axis=1)
    largest = float(length.max())
    if largest <= round_off * size:
        return 1.0
    if measured is not None and np.any(measured):
        largest_measured = float(length[np.asarray(measured, dtype=bool)].max())
        if largest_measured > round_off * size:
            largest = largest_measured
    scale = min(fraction * size / largest, max_scale)
    if triangles is not None and len(triangles):
        scale = min(scale, fold_limit(reference, displacement, triangles, keep_area=keep_area))
    return max(1.0, float(scale))


def fold_limit(
    reference: np.ndarray,
    displacement: np.ndarray,
    triangles: np.ndarray,
    *,
    keep_area: float = 0.5,
) -> float:
    """The largest factor s that keeps every triangle from shrinking below ``keep_area``.

    The triangles are drawn at ``reference + s * displacement``; ``inf`` if no factor
    shrinks one that much.

    Args:
        reference: (N, 2 or 3) node positions.
        displacement: (N, 2) node displacements.
        triangles: (C, 3) node indices.
        keep_area: Smallest area kept, relative to the reference area.

    Returns:
        The factor.
    """
    x = np.asarray(reference, dtype=float)[:, :2]
    u = np.asarray(displacement, dtype=float)[:, :2]
    t = np.asarray(triangles)[:, :3]
    e1, e2 = x[t[:, 1]] - x[t[:, 0]], x[t[:, 2]] - x[t[:, 0]]
    d1, d2 = u[t[:, 1]] - u[t[:, 0]], u[t[:, 2]] - u[t[:, 0]]

    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

    a0 = cross(e1, e2)
    valid = np.abs(a0) > 0
    a0 = np.where(valid, a0, 1.0)
    # area(s) / area(0) = 1 + q1 s + q2 s^2; find the first s > 0 where it is keep_area
    q1 = (cross(e1, d2) + cross(d1, e2)) / a0
    q2 = cross(d1, d2) / a0
    q0 = 1.0 - keep_area
    roots = np.full(len(t), np.inf)
    tiny = np.abs(q2) <= 1e-300
    linear = tiny & (q1 < 0)
    roots[linear] = -q0 / q1[linear]
    quadratic = ~tiny
    disc = q1**2 - 4.0 * q2 * q0
    real = quadratic & (disc >= 0)
    sq = np.sqrt(np.where(real, disc, 0.0))
    for sign in (-1.0, 1.0):
        r = np.where(real, (-q1 + sign * sq) / np.where(quadratic, 2.0 * q2, 1.0), np.inf)
        roots = np.where(real & (r > 0) & (r < roots), r, roots)
    roots[~valid] = np.inf
    return float(roots.min()) if len(roots) else float("inf")


@dataclass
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
    points: np.ndarray
    cells: np.ndarray
    cell_types: np.ndarray
    triangles: np.ndarray
    cell_body: np.ndarray
    scalar_cells: np.ndarray
    cell_values: np.ndarray
    cell_colours: np.ndarray
    label: str
    legend: list[tuple[str, str]]
    contact_points: np.ndarray
    contact_states: np.ndarray
    force_vectors: np.ndarray | None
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
        yielding[result.plastic.cells[result.plastic.zone == 2]] = True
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
        zone[result.plastic.cells] = result.plastic.zone
        for code, colour in ZONE_COLOURS.items():
            colours[(zone == code) & ~by_body] = _rgb(colour)
            count = int(np.sum((zone == code) & ~by_body))
            legend.append((f"{ZONE_NAMES[code]} ({count} cells)", colour))
        scalar_cells = np.zeros(num_cells, dtype=bool)
        label = ""
    elif component == "equivalent_plastic_strain":
        cell_values[:] = 0.0
        cell_values[result.plastic.cells] = result.plastic.equivalent_plastic_strain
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


def point_body_force(contacts) -> np.ndarray:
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


def _bodies(result, triangles: np.ndarray, sigma: np.ndarray):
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


def _rgb(colour: str) -> np.ndarray:
    """RGB in [0, 1] of a ``#rrggbb`` colour."""
    return np.array([int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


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


@dataclass
class Frame:
    """One frame of :func:`animate`, as numbers.

    Attributes:
        points: (N, 3) drawn mesh nodes (current configuration, rotated).
        values: (N,) colour value of each node (speed, or displacement magnitude).
        contact_points: (P, 3) drawn pair positions (current configuration, rotated).
        contact_states: (P,) pair state codes.
        text: The title line.
    """

    points: np.ndarray
    values: np.ndarray
    contact_points: np.ndarray
    contact_states: np.ndarray
    text: str


@dataclass
class Animation:
    """Everything :func:`animate` draws (returned by :func:`animation_frames`).

    Attributes:
        frames: The frames, in order.
        label: Colour-bar label.
        clim: The one colour range of every frame (0, largest value over all frames).
        centre: Camera centre (x, y), the same for every frame.
        extent: Largest extent of the drawn configurations over all frames.
    """

    frames: list[Frame]
    label: str
    clim: tuple[float, float]
    centre: np.ndarray
    extent: float


def animation_frames(
    results, *, frames: int = 40, title: str = "", rotation: float = 0.0
) -> Animation:
    """What :func:`animate` draws (same arguments).

    Args:
        results: See :func:`animate`.
        frames: See :func:`animate`.
        title: See :func:`animate`.
        rotation: See :func:`animate`.

    Returns:
        The frames and their common colour range and view.

    Raises:
        ValueError: If ``results`` is empty.
    """
    if not results:
        raise ValueError("no results to animate")
    chosen = [results[int(i)] for i in np.linspace(0, len(results) - 1, min(frames, len(results)))]
    angle = np.radians(rotation)
    turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def drawn(xy: np.ndarray) -> np.ndarray:
        points = np.zeros((len(xy), 3))
        points[:, :2] = np.asarray(xy)[:, :2] @ turn.T
        return points

    velocity = all(r.velocity is not None for r in chosen)
    label = "|v| (m/s)" if velocity else "|u| (m)"
    built = []
    for result in chosen:
        coordinates = result.coordinates
        if coordinates is None:  # reference geometry kept: draw it displaced
            mesh = result.displacement.function_space.mesh
            coordinates = mesh.geometry.x.copy()
            coordinates[:, :2] += vertex_values(result.displacement)
        field = result.velocity if velocity else result.displacement
        when = (
            f"t = {result.time:.3f} s"
            if result.time is not None
            else f"load factor {result.load_factor:.3g}"
        )
        contacts = result.contacts
        built.append(
            Frame(
                points=drawn(coordinates),
                values=np.linalg.norm(vertex_values(field), axis=1),
                # pair positions are in the current configuration, like the coordinates
                contact_points=drawn(contacts.position) if len(contacts) else np.zeros((0, 3)),
                contact_states=np.asarray(contacts.state),
                text=f"{title}  {when}".strip(),
            )
        )
    everything = np.vstack([f.points[:, :2] for f in built])
    low, high = everything.min(axis=0), everything.max(axis=0)
    top = max(float(f.values.max()) for f in built)
    return Animation(
        frames=built,
        label=label,
        clim=(0.0, top if top > 0 else 1.0),
        centre=0.5 * (low + high),
        extent=float(max(high - low)),
    )


def _add_contact_points(plotter, points: np.ndarray, states: np.ndarray, size: int) -> None:
    """Draw contact points as spheres in the categorical colour of their pair state."""
    for code, colour in STATE_COLOURS.items():
        mask = states == code
        if mask.any():
            plotter.add_points(
                points[mask], color=colour, point_size=size, render_points_as_spheres=True
            )


def animate(
    results,
    filename: str | Path,
    *,
    frames: int = 40,
    title: str = "",
    duration_ms: int = 100,
    rotation: float = 0.0,
) -> Path:
    """Write an animated GIF of the bodies' motion over a sequence of results.

    Each frame draws the bodies in their configuration at that result (true scale),
    coloured by velocity magnitude when the results carry a velocity, else by the
    displacement magnitude, on one colour range for all frames; contact pairs are marked
    by state, moved and rotated like the bodies.

    Args:
        results: Increment or step results, in order (e.g. ``run.results``).
        filename: Output ``.gif`` path (a single frame may be written as ``.png``); parent
            folders are created.
        frames: Number of frames, taken evenly from ``results``.
        title: Text drawn at the top; the time (or load factor) is appended.
        duration_ms: Display time of each frame.
        rotation: Draw the model rotated by this angle (degrees, counter-clockwise), e.g.
            minus the slope angle when gravity was tilted to model an incline.

    Returns:
        The path written.
    """
    from dolfinx import plot
    from PIL import Image

    animation = animation_frames(results, frames=frames, title=title, rotation=rotation)
    pyvista = _offscreen_pyvista()
    cells, cell_types, _ = plot.vtk_mesh(results[0].displacement.function_space.mesh)
    centre = animation.centre
    present = set()
    for frame in animation.frames:
        present.update(int(s) for s in frame.contact_states)
    images = []
    for frame in animation.frames:
        grid = pyvista.UnstructuredGrid(cells, cell_types, frame.points)
        grid.point_data[animation.label] = frame.values
        plotter = pyvista.Plotter(off_screen=True, window_size=(800, 500))
        plotter.add_mesh(
            grid,
            scalars=animation.label,
            cmap="viridis",
            clim=animation.clim,
            show_edges=False,
            scalar_bar_args={"vertical": True, "position_x": 0.86},
        )
        plotter.add_mesh(grid.extract_feature_edges(), color="black", line_width=1)
        _add_contact_points(plotter, frame.contact_points, frame.contact_states, 6)
        if present:
            _add_legend(
                plotter,
                [
                    (f"{STATE_NAMES[c]} ({int(np.sum(frame.contact_states == c))})", colour)
                    for c, colour in STATE_COLOURS.items()
                ],
                size=(0.15, 0.12),
            )
        plotter.add_text(frame.text, font_size=10, position="upper_edge")
        plotter.view_xy()
        plotter.set_focus((centre[0], centre[1], 0.0))
        plotter.set_position((centre[0], centre[1], 1.0))
        plotter.camera.parallel_projection = True
        plotter.camera.parallel_scale = 0.6 * animation.extent
        images.append(Image.fromarray(plotter.screenshot(return_img=True)))
        plotter.close()
    path = Path(filename)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration_ms, loop=0)
    return path


def _frame(plotter, xy: np.ndarray, *, left: float, right: float) -> None:
    """Parallel view of the points ``xy`` between ``left`` and ``right`` (window fractions)."""
    width, height = plotter.window_size
    aspect = width / height
    low, high = xy.min(axis=0), xy.max(axis=0)
    centre, extent = 0.5 * (low + high), np.maximum(high - low, 1e-12)
    bottom, top = 0.04, 0.92
    visible = max(extent[0] / ((right - left) * aspect), extent[1] / (top - bottom))
    focal = (
        centre[0] - (0.5 * (left + right) - 0.5) * visible * aspect,
        centre[1] - (0.5 * (bottom + top) - 0.5) * visible,
    )
    plotter.camera.parallel_projection = True
    plotter.set_focus((focal[0], focal[1], 0.0))
    plotter.set_position((focal[0], focal[1], plotter.camera.distance))
    plotter.camera.parallel_scale = 0.5 * visible


def _add_legend(plotter, entries: list[tuple[str, str]], size=None) -> None:
    """A legend box on white, text in black, a coloured circle per entry."""
    if size is None:
        size = (0.3, min(0.05 * len(entries), 0.45))
    legend = plotter.add_legend(
        labels=[[text, colour, "circle"] for text, colour in entries],
        bcolor="white",
        size=size,
        loc="upper left",
    )
    return legend


def _save(plotter, filename: str | Path) -> Path:
    path = Path(filename)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path


def _vtk_triangles(cells: np.ndarray) -> np.ndarray | None:
    """The first three nodes (the vertices) of each cell of a uniform VTK cell array."""
    cells = np.asarray(cells)
    if not len(cells):
        return None
    per_cell = int(cells[0]) + 1
    if cells.size % per_cell or per_cell < 4:
        return None
    return cells.reshape(-1, per_cell)[:, 1:4]


def vertex_values(u) -> np.ndarray:
    """The values of a vector field at the mesh geometry nodes, (num_nodes, 2).

    Args:
        u: A vector-valued Lagrange ``dolfinx.fem.Function`` (degree 1 or 2) on the mesh.

    Returns:
        Its values at the vertices, in the order of ``mesh.geometry.x``.
    """
    from dda_fenicsx._compat import geometry_dofmap

    mesh = u.function_space.mesh
    values = np.zeros((mesh.geometry.x.shape[0], 2))
    dofs = u.function_space.dofmap.list[:, :3]
    nodes = geometry_dofmap(mesh)[:, :3]
    array = u.x.array.reshape(-1, 2)
    values[nodes.ravel()] = array[dofs.ravel()]
    return values


def _pair_displacement(result, contacts) -> np.ndarray:
    """Total displacement at the contact pairs' points (nearest geometry node)."""
    from scipy.spatial import cKDTree

    mesh = result.displacement.function_space.mesh
    coordinates = mesh.geometry.x if result.coordinates is None else result.coordinates
    tree = cKDTree(coordinates[:, :2])
    _, nearest = tree.query(contacts.position)
    return vertex_values(result.displacement)[nearest]


def offscreen_window() -> str | None:
    """Choose VTK's offscreen render window when there is no display.

    Without a display, VTK's wheels first try an X window, print "bad X server
    connection" and then fall back to EGL or OSMesa. When no display is set (no
    ``DISPLAY`` nor ``WAYLAND_DISPLAY``) and the user has not chosen one, this sets
    ``VTK_DEFAULT_OPENGL_WINDOW`` to ``vtkEGLRenderWindow`` (if libEGL is found) or
    ``vtkOSOpenGLRenderWindow`` (if libOSMesa is found), which VTK reads when it creates
    a render window, so the X attempt and its warning do not happen.

    Returns:
        The window class in force (None: VTK's default).
    """
    chosen = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    if chosen or not sys.platform.startswith("linux"):
        return chosen
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    for library, window in (("EGL", "vtkEGLRenderWindow"), ("OSMesa", "vtkOSOpenGLRenderWindow")):
        if ctypes.util.find_library(library):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = window
            return window
    return None


def _offscreen_pyvista():
    """Import pyvista for offscreen rendering (no display needed, no X warning)."""
    offscreen_window()
    import pyvista

    pyvista.OFF_SCREEN = True
    return pyvista
