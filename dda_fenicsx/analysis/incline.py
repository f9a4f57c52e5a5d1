"""Bodies on an incline: the slope's frame, with tilted gravity, and the settled start."""

from __future__ import annotations

import math

from dda_fenicsx.model import Model


def settle_on_incline(model: Model, slope: float, *, gravity: float = 9.81):
    """Model an incline in the slope's frame and settle the bodies on it, at rest.

    The bases stay as meshed (their top along x) and gravity is tilted by the slope angle,
    g = (g sin(slope), -g cos(slope)). The bodies first settle statically under the normal
    component alone, so a dynamic analysis started from the returned analysis
    (``initial=``) begins at rest in equilibrium normal to the slope.

    Args:
        model: The model, with materials, joints and supports defined.
        slope: Slope angle in degrees; the downslope direction is +x.
        gravity: Magnitude of the gravitational acceleration (m/s^2).

    Returns:
        The settled :class:`~dda_fenicsx.StaticAnalysis`; ``model`` now has the tilted gravity.
    """
    from dda_fenicsx.analysis import StaticAnalysis

    angle = math.radians(slope)
    model.gravity((0.0, -gravity * math.cos(angle)))
    settled = StaticAnalysis(model, verbose=False)
    settled.run([1.0])
    model.gravity((gravity * math.sin(angle), -gravity * math.cos(angle)))
    return settled
