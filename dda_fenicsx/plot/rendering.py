"""Offscreen pyvista rendering: the VTK window, colours, legends, camera framing, saving.

The helpers every picture and animation of :mod:`dda_fenicsx.plot` and
:mod:`dda_fenicsx.plot.animation` draws with; no display is needed (:func:`offscreen_window`).
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from pathlib import Path

import numpy as np
import numpy.typing as npt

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


def _rgb(colour: str) -> npt.NDArray[np.float64]:
    """RGB in [0, 1] of a ``#rrggbb`` colour."""
    return np.array([int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


def _add_contact_points(plotter, points: npt.NDArray, states: npt.NDArray, size: int) -> None:
    """Draw contact points as spheres in the categorical colour of their pair state."""
    for code, colour in STATE_COLOURS.items():
        mask = states == code
        if mask.any():
            plotter.add_points(
                points[mask], color=colour, point_size=size, render_points_as_spheres=True
            )


def _frame(plotter, xy: npt.NDArray, *, left: float, right: float) -> None:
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
