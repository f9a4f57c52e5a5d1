"""Animated GIFs of a sequence of results (the bodies' motion), and the frames they draw.

What an animation shows is computed by :func:`animation_frames` (numbers, checkable without
looking at pixels); :func:`animate` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from dda_fenicsx.plot.nodal import vertex_values
from dda_fenicsx.plot.rendering import (
    STATE_COLOURS,
    STATE_NAMES,
    _add_contact_points,
    _add_legend,
    _offscreen_pyvista,
)

__all__ = ["Animation", "Frame", "animate", "animation_frames"]


@dataclass(eq=False)
class Frame:
    """One frame of :func:`animate`, as numbers.

    Attributes:
        points: (N, 3) drawn mesh nodes (current configuration, rotated).
        values: (N,) colour value of each node (speed, or displacement magnitude).
        contact_points: (P, 3) drawn pair positions (current configuration, rotated).
        contact_states: (P,) pair state codes.
        text: The title line.
    """

    points: npt.NDArray
    values: npt.NDArray
    contact_points: npt.NDArray
    contact_states: npt.NDArray
    text: str


@dataclass(eq=False)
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
    centre: npt.NDArray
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

    def drawn(xy: npt.NDArray) -> npt.NDArray[np.float64]:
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
    present: set[int] = set()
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
