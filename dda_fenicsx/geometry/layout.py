"""The :class:`Layout` of a multi-body mesh held by gmsh, and its conversion to a model."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import gmsh

if TYPE_CHECKING:
    from dda_fenicsx.model import Model

NONMATCHING_RATIO: float = 0.62
"""Mesh-size ratio of an upper body to the body below it in non-matching layouts."""


@dataclass
class Layout:
    """Names and numbers of a multi-body layout meshed in gmsh's current model.

    Attributes:
        name: Name of the gmsh model holding the mesh.
        bodies: Body names; physical surface ``i + 1`` is ``bodies[i]``.
        boundaries: Physical curve names ``"<body>_<side>"``; physical curve
            ``len(bodies) + 1 + i`` is ``boundaries[i]``.
        info: Layout numbers, e.g. block sizes, ``"contact_length"``,
            ``"n_blocks"``, plus for every helper ``"areas"`` (body -> exact
            area in m^2), ``"interfaces"`` (list of ``(body_a, body_b,
            length)`` for the bodies touching along a line, or length 0 at a
            point), ``"mesh_sizes"`` (body -> target size), ``"conforming"``,
            ``"mesh_order"`` (order of the triangles, 1 or 2; also under its
            former key ``"degree"``, deprecated) and ``"physical_tags"``
            (name -> ``(dim, tag)``).
    """

    name: str
    bodies: list[str]
    boundaries: list[str]
    info: dict[str, Any] = field(default_factory=dict)

    def to_model(
        self, degree: int = 1, plastic_points: Literal["quadrature", "cell"] = "quadrature"
    ) -> Model:
        """Build a :class:`dda_fenicsx.Model` from this layout's mesh.

        Contact needs straight-sided triangles: mesh the layout with ``mesh_order=1``
        and choose the displacement degree here (1 or 2).

        Args:
            degree: Lagrange degree of the displacement.
            plastic_points: Where Mohr-Coulomb bodies' plastic unknowns live
                (``"quadrature"`` or ``"cell"``, see :class:`~dda_fenicsx.Model`).

        Returns:
            The model, bodies and boundary parts named as in :attr:`bodies` and
            :attr:`boundaries`.
        """
        from dda_fenicsx.model import Model

        self._make_current()
        return Model.from_gmsh(gmsh.model, degree=degree, plastic_points=plastic_points)

    def _make_current(self) -> None:
        """Make this layout's gmsh model current, or explain why it is gone."""
        if not gmsh.isInitialized() or self.name not in gmsh.model.list():
            raise RuntimeError(
                f"gmsh no longer holds the model {self.name!r}: every geometry helper clears "
                "gmsh, so use a layout before building the next one"
            )
        gmsh.model.setCurrent(self.name)

    def write(self, path: str | Path) -> Path:
        """Write the layout's gmsh model (mesh and physical groups) to a file.

        Args:
            path: Output file; ``.msh`` writes a gmsh MSH 4.1 mesh. Missing
                parent directories are created.

        Returns:
            The path written.

        Raises:
            RuntimeError: If gmsh no longer holds this layout's model (a later
                helper call starts a fresh gmsh state).
        """
        self._make_current()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        gmsh.option.setNumber("Mesh.SaveAll", 0)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
        return path
