"""Offscreen pyvista pictures of results (PNG, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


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
        scale: Warp factor; by default the largest displacement is drawn as 10 % of
            the mesh size.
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
        largest = float(np.max(np.abs(vectors))) or 1.0
        scale = 0.1 * float(np.ptp(points[:, :2], axis=0).max()) / largest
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
    plotter.add_text(f"{title}  (displacement x{scale:.3g})", font_size=10)
    plotter.view_xy()
    path = Path(filename)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path


_STATE_COLOURS = {0: "white", 1: "royalblue", 2: "red"}
_STATE_NAMES = {0: "open", 1: "stick", 2: "slip"}


def plot_result(
    result,
    filename: str | Path,
    *,
    component: str = "von_mises",
    scale: float | None = None,
    title: str = "",
    focus: tuple[float, float] | None = None,
    zoom: float = 1.0,
) -> Path:
    """Write a PNG of an increment: deformed bodies coloured by stress, pairs by state.

    Args:
        result: An :class:`dda_fenicsx.results.IncrementResult`.
        filename: Output PNG path; parent folders are created.
        component: ``"von_mises"`` (plane, from the in-plane stress), ``"xx"``, ``"yy"``,
            ``"xy"``; or, for Mohr-Coulomb bodies, ``"plastic_zone"`` (0 elastic, 1 yielded
            earlier, 2 yielding in the increment) or ``"equivalent_plastic_strain"``.
        scale: Displacement magnification; default draws the largest displacement as 5 % of
            the model size.
        title: Text at the top of the picture.
        focus: Point (x, y) to centre the view on, e.g. a contact zone.
        zoom: Camera zoom factor about ``focus`` (1: the whole model).

    Returns:
        The path written.
    """
    pyvista = _offscreen_pyvista()
    from dolfinx import plot

    u = result.displacement
    space = u.function_space
    cells, cell_types, points = plot.vtk_mesh(space.mesh)
    # draw the reference configuration plus the magnified total displacement
    values = _vertex_values(u)
    reference = points.copy()
    if result.coordinates is not None:  # the mesh moved with the displacement
        reference = result.coordinates.copy()
        reference[:, :2] -= values
    size = float(np.ptp(reference[:, :2], axis=0).max())
    if scale is None:
        largest = float(np.abs(values).max()) or 1.0
        scale = 0.05 * size / largest
    deformed = reference.copy()
    deformed[:, :2] += scale * values
    grid = pyvista.UnstructuredGrid(cells, cell_types, deformed)
    sigma = result.stress.x.array.reshape(-1, 4)
    if sigma.shape[0] != grid.n_cells:  # DG1 stress (P2 displacement): average per cell
        sigma = sigma.reshape(grid.n_cells, -1, 4).mean(axis=1)
    sxx, sxy, syy = sigma[:, 0], sigma[:, 1], sigma[:, 3]
    if component in ("plastic_zone", "equivalent_plastic_strain"):
        if result.plastic is None:
            raise ValueError(f"component {component!r} needs a model with MohrCoulomb bodies")
        values = np.zeros(grid.n_cells)
        plastic = result.plastic
        values[plastic.cells] = (
            plastic.zone if component == "plastic_zone" else plastic.equivalent_plastic_strain
        )
        label = component.replace("_", " ")
    elif component in ("von_mises", "xx", "yy", "xy"):
        values = {
            "von_mises": np.sqrt(sxx**2 - sxx * syy + syy**2 + 3 * sxy**2),
            "xx": sxx,
            "yy": syy,
            "xy": sxy,
        }[component]
        label = f"stress {component} (Pa)"
    else:
        raise ValueError(
            f"unknown component {component!r}; use 'von_mises', 'xx', 'yy', 'xy', "
            "'plastic_zone' or 'equivalent_plastic_strain'"
        )
    grid.cell_data[label] = values
    plotter = pyvista.Plotter(off_screen=True, window_size=(1100, 750))
    plotter.add_mesh(
        grid,
        scalars=label,
        show_edges=False,
        cmap="viridis",
        scalar_bar_args={"vertical": True, "position_x": 0.87, "position_y": 0.15},
    )
    plotter.add_mesh(grid.extract_feature_edges(), color="black", line_width=1)
    contacts = result.contacts
    if len(contacts):
        motion = np.zeros((len(contacts), 3))
        motion[:, :2] = contacts.position
        # pair positions are in the current configuration: magnify their displacement too
        motion[:, :2] += (scale - 1.0) * _pair_displacement(result, contacts)
        for code, colour in _STATE_COLOURS.items():
            mask = contacts.state == code
            if mask.any():
                plotter.add_points(
                    motion[mask],
                    color=colour,
                    point_size=9,
                    render_points_as_spheres=True,
                    label=f"{_STATE_NAMES[code]} ({int(mask.sum())})",
                )
        plotter.add_legend(bcolor="white", face="circle", size=(0.16, 0.14), loc="upper left")
    plotter.add_text(f"{title}  (displacement x{scale:.3g})", font_size=10, position="upper_edge")
    plotter.view_xy()
    if focus is not None:
        plotter.set_focus((focus[0], focus[1], 0.0))
        plotter.set_position((focus[0], focus[1], plotter.camera.distance))
    plotter.camera.zoom(zoom)
    path = Path(filename)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path


def _vertex_values(u) -> np.ndarray:
    """Displacement at the mesh geometry nodes, (num_nodes, 2)."""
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
    return _vertex_values(result.displacement)[nearest]


def _offscreen_pyvista():
    """Import pyvista for offscreen rendering (no display needed).

    Without a display, VTK's wheels first try X, print "bad X server connection", and
    fall back to EGL or OSMesa: the warning is harmless.
    """
    import pyvista

    pyvista.OFF_SCREEN = True
    return pyvista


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
    displacement magnitude; contact pairs are marked by state.

    Args:
        results: Increment or step results, in order (e.g. ``run.results``).
        filename: Output ``.gif`` path; parent folders are created.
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

    pyvista = _offscreen_pyvista()
    if not results:
        raise ValueError("no results to animate")
    chosen = [results[int(i)] for i in np.linspace(0, len(results) - 1, min(frames, len(results)))]
    first = chosen[0]
    cells, cell_types, _ = plot.vtk_mesh(first.displacement.function_space.mesh)
    angle = np.radians(rotation)
    turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def drawn(xy: np.ndarray) -> np.ndarray:
        return xy[:, :2] @ turn.T

    everything = np.vstack([drawn(r.coordinates) for r in chosen])
    low, high = everything.min(axis=0), everything.max(axis=0)
    centre = 0.5 * (low + high)
    images = []
    for result in chosen:
        points = np.zeros_like(result.coordinates)
        points[:, :2] = drawn(result.coordinates)
        grid = pyvista.UnstructuredGrid(cells, cell_types, points)
        field = result.velocity if result.velocity is not None else result.displacement
        label = "|v| (m/s)" if result.velocity is not None else "|u| (m)"
        grid.point_data[label] = np.linalg.norm(_vertex_values(field), axis=1)
        plotter = pyvista.Plotter(off_screen=True, window_size=(800, 500))
        plotter.add_mesh(
            grid,
            scalars=label,
            cmap="viridis",
            show_edges=False,
            scalar_bar_args={"vertical": True, "position_x": 0.86},
        )
        plotter.add_mesh(grid.extract_feature_edges(), color="black", line_width=1)
        contacts = result.contacts
        if len(contacts):
            points = np.zeros((len(contacts), 3))
            points[:, :2] = contacts.position
            for code, colour in _STATE_COLOURS.items():
                mask = contacts.state == code
                if mask.any():
                    plotter.add_points(
                        points[mask], color=colour, point_size=6, render_points_as_spheres=True
                    )
        when = (
            f"t = {result.time:.3f} s"
            if result.time is not None
            else (f"load factor {result.load_factor:.3g}")
        )
        plotter.add_text(f"{title}  {when}", font_size=10, position="upper_edge")
        plotter.view_xy()
        plotter.set_focus((centre[0], centre[1], 0.0))
        plotter.set_position((centre[0], centre[1], 1.0))
        plotter.camera.parallel_projection = True
        plotter.camera.parallel_scale = 0.6 * float(max(high - low))
        images.append(Image.fromarray(plotter.screenshot(return_img=True)))
        plotter.close()
    path = Path(filename)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration_ms, loop=0)
    return path
