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
    import pyvista
    from dolfinx import plot

    pyvista.OFF_SCREEN = True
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
