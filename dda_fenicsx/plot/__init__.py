"""Offscreen pyvista pictures of results (PNG, no display needed).

What a picture shows is computed by public helpers that the drawing uses, so that it can
be checked without looking at pixels: :func:`magnification` (the displacement factor),
:func:`result_picture` (everything :func:`plot_result` draws) and
:func:`animation_frames` (everything :func:`animate` draws). The animation, the
magnification rule, the nodal values and the rendering helpers live in their own modules
(:mod:`~dda_fenicsx.plot.animation`, :mod:`~dda_fenicsx.plot.magnification`,
:mod:`~dda_fenicsx.plot.nodal`, :mod:`~dda_fenicsx.plot.rendering`; the pictures in
:mod:`~dda_fenicsx.plot.pictures`), all importable from here.
"""

from dda_fenicsx.plot.animation import Animation, Frame, animate, animation_frames
from dda_fenicsx.plot.magnification import MAX_SCALE, ROUND_OFF, fold_limit, magnification
from dda_fenicsx.plot.nodal import vertex_values
from dda_fenicsx.plot.pictures import (
    Picture,
    plot_deformed,
    plot_result,
    point_body_force,
    result_picture,
)
from dda_fenicsx.plot.rendering import (
    BODY_COLOURS,
    FORCE_COLOUR,
    STATE_COLOURS,
    STATE_NAMES,
    ZONE_COLOURS,
    ZONE_NAMES,
    offscreen_window,
)

__all__ = [
    "BODY_COLOURS",
    "FORCE_COLOUR",
    "MAX_SCALE",
    "ROUND_OFF",
    "STATE_COLOURS",
    "STATE_NAMES",
    "ZONE_COLOURS",
    "ZONE_NAMES",
    "Animation",
    "Frame",
    "Picture",
    "animate",
    "animation_frames",
    "fold_limit",
    "magnification",
    "offscreen_window",
    "plot_deformed",
    "plot_result",
    "point_body_force",
    "result_picture",
    "vertex_values",
]
