"""The multi-body model: mesh, bodies, joints, loads and boundary conditions.

All bodies live in one DOLFINx mesh as disconnected components (docs/method.md,
section 2): cell tags are body ids, facet tags name boundary parts. A model
is built from a gmsh model or ``.msh`` file (:meth:`Model.from_gmsh`), from a
user's DOLFINx mesh with tags (:meth:`Model.from_mesh`), or by a layout
helper of :mod:`dda_fenicsx.geometry`. The model is a description: its
definitions do not change during an analysis. The analyses move the mesh
coordinates through :meth:`Model.configuration`, and the loads (gravity,
tractions, body forces, pressures: :mod:`dda_fenicsx.loads`) are dead loads on
:attr:`Model.reference_coordinates`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from mpi4py import MPI

import numpy as np
import numpy.typing as npt
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh

from dda_fenicsx._checks import finite_vector, tangled_cells
from dda_fenicsx._compat import geometry_dofmap
from dda_fenicsx.geometry.gmsh_mesh import mesh_from_gmsh_model, mesh_from_msh_file
from dda_fenicsx.geometry.tags import bodies_share_vertices, cells_by_tag, first_shared_vertices
from dda_fenicsx.loads.values import BodyForce, LoadDefinitions, Pressure, Traction
from dda_fenicsx.materials import Elastic, Joint

PLASTIC_POINTS = ("quadrature", "cell")
"""Where Mohr-Coulomb bodies' plastic unknowns live (``plastic_points`` of :class:`Model`)."""

__all__ = ["Body", "BodyForce", "Model", "PrescribedDisplacement", "Pressure", "Traction"]

Name = str | int


@dataclass(eq=False)
class Body:
    """One body of the model.

    Attributes:
        name: The body's name (a gmsh physical surface name, or given by the user).
        tag: Its cell tag value.
        material: Its bulk material.
        cells: Indices of its cells in the mesh.
        kind: ``"fe"`` (finite-element body), ``"rigid"`` (3 generalized dofs) or ``"dda"``
            (Shi's first-order block: 6 dofs, rigid motion and constant strain).
    """

    name: str
    tag: int
    material: Elastic | None
    cells: npt.NDArray[np.int32]
    kind: str = "fe"


@dataclass(frozen=True)
class PrescribedDisplacement:
    """A Dirichlet condition on a tagged boundary part.

    Attributes:
        boundary: Facet tag value.
        value: Displacement (ux, uy) per unit load factor, None for a free component.
        scaled: True if the displacement is ``load_factor * value``; False if it is
            ``value`` from the first increment on (e.g. a fixed support, value 0).
    """

    boundary: int
    value: tuple[float | None, float | None]
    scaled: bool


@dataclass(eq=False)
class Model(LoadDefinitions):
    """A 2D multi-body system for discontinuous deformation analysis.

    The model records its reference configuration (:attr:`reference_coordinates`, the
    mesh coordinates at construction). Analyses move the mesh through
    :meth:`configuration` and never leave the mesh in a configuration the model does not
    know about. Loads (:mod:`dda_fenicsx.loads`) are dead loads, assembled on the
    reference configuration; :meth:`add_form` adds a user's term to a body's stiffness.

    Args:
        mesh: A 2D DOLFINx mesh whose connected components are the bodies.
        cell_tags: Cell tags: one value per body.
        facet_tags: Facet tags naming boundary parts (for loads, supports, joints).
        body_names: Map from body name to cell tag value; by default ``"body<tag>"``.
        boundary_names: Map from boundary name to facet tag value; by default
            ``"boundary<tag>"``.
        degree: Lagrange degree of the displacement (1 or 2).
        plastic_points: Where the stresses of Mohr-Coulomb bodies meet their yield planes
            and their plastic strains live: ``"quadrature"`` (default) at the points of
            the Gauss rule of degree 2 (degree - 1), which integrates the stiffness
            exactly (the centroid of a P1 cell, 3 points in a P2 cell), or ``"cell"``
            once per cell, with the cell-average strain (for P2 the P2-P0 element). The
            two are the same for P1.

    Attributes:
        bodies: The bodies by name (material and kind set by :meth:`body`).
        tractions: The tractions (:meth:`traction`).
        body_forces: The body forces (:meth:`body_force`).
        pressures: The pressures (:meth:`pressure`).
        stiffness_terms: The user's bilinear terms (body cell tag, term) of :meth:`add_form`.
        default_joint: The joint of every pair between bodies for which no joint was
            defined (set it, e.g. ``model.default_joint = dda.Joint(friction_angle=30)``
            for a wall of many blocks); None gives frictionless pairs, with a warning.

    Raises:
        ValueError: If the mesh is not 2D or not of triangles, cells are untagged, a named
            tag has no cells, or cells are inverted, folded over a neighbour or of zero area.
        RuntimeError: With more than one MPI rank (the analysis is serial for now).
    """

    mesh: dmesh.Mesh
    cell_tags: dmesh.MeshTags
    facet_tags: dmesh.MeshTags | None = None
    body_names: dict[str, int] | None = None
    boundary_names: dict[str, int] | None = None
    degree: int = 1
    plastic_points: Literal["quadrature", "cell"] = "quadrature"
    bodies: dict[str, Body] = field(init=False)
    joints: list[tuple[tuple[str, int], tuple[str, int], Joint]] = field(init=False)
    default_joint: Joint | None = field(init=False, default=None)
    gravity_vector: tuple[float, float] = field(init=False, default=(0.0, 0.0))
    gravity_scaled: bool = field(init=False, default=False)
    tractions: list[Traction] = field(init=False)
    body_forces: list[BodyForce] = field(init=False)
    pressures: list[Pressure] = field(init=False)
    stiffness_terms: list[tuple[int, Callable]] = field(init=False)
    displacements: list[PrescribedDisplacement] = field(init=False)

    def __post_init__(self) -> None:
        if self.mesh.comm.size > 1:
            raise RuntimeError(
                f"dda-fenicsx runs in serial for now, but the mesh lives on {self.mesh.comm.size} "
                "MPI ranks; run without mpirun (parallel contact is not implemented, and running "
                "it would give wrong results)"
            )
        if self.mesh.geometry.dim != 2 or self.mesh.topology.dim != 2:
            raise ValueError(
                "dda-fenicsx models are 2D: give a mesh of triangles in the plane (geometric "
                f"and topological dimension 2, got {self.mesh.geometry.dim} and "
                f"{self.mesh.topology.dim}; e.g. gdim=2 in dolfinx.io.gmsh.model_to_mesh)"
            )
        if self.mesh.topology.cell_type != dmesh.CellType.triangle:
            raise ValueError(
                "dda-fenicsx models need a mesh of triangles, got "
                f"{self.mesh.topology.cell_type.name} cells: mesh the bodies with triangles "
                "(gmsh's default)"
            )
        if self.degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got {self.degree!r}")
        if self.plastic_points not in PLASTIC_POINTS:
            raise ValueError(
                f"plastic_points must be one of {list(PLASTIC_POINTS)}, got {self.plastic_points!r}"
            )
        tdim = self.mesh.topology.dim
        num_cells = self.mesh.topology.index_map(tdim).size_local
        tagged = np.zeros(num_cells, dtype=bool)
        tagged[self.cell_tags.indices] = True
        if not tagged.all():
            raise ValueError(
                f"{int((~tagged).sum())} cells have no cell tag: every cell must belong to a body "
                "(one physical surface per body in gmsh)"
            )
        tag_values = np.unique(self.cell_tags.values).tolist()
        present = set(tag_values)
        names = dict(self.body_names or {f"body{tag}": tag for tag in tag_values})
        for name, tag in names.items():
            if int(tag) not in present:
                raise ValueError(
                    f"body {name!r} (cell tag {tag}) has no cells in the mesh; "
                    f"cell tags present: {tag_values}"
                )
        unnamed = set(tag_values) - {int(t) for t in names.values()}
        for tag in sorted(unnamed):
            names[f"body{tag}"] = tag
        self.body_names = {str(k): int(v) for k, v in names.items()}
        if self.facet_tags is not None:
            facet_values = sorted(int(v) for v in np.unique(self.facet_tags.values))
            boundary = dict(self.boundary_names or {f"boundary{t}": t for t in facet_values})
        else:
            boundary = dict(self.boundary_names or {})
        self.boundary_names = {str(k): int(v) for k, v in boundary.items()}
        cells = cells_by_tag(self.cell_tags)
        self.bodies = {
            name: Body(name, tag, None, cells[tag]) for name, tag in self.body_names.items()
        }
        self._body_of_tag: dict[int, str] = {}
        for name, tag in self.body_names.items():
            self._body_of_tag.setdefault(tag, name)
        self._boundary_values = set(self.boundary_names.values())
        self._faceted = set() if self.facet_tags is None else set(self.facet_tags.values.tolist())
        self.joints = []
        self.tractions = []
        self.body_forces = []
        self.pressures = []
        self.stiffness_terms = []
        self.displacements = []
        self._function_space: fem.FunctionSpace | None = None
        self.record_reference()
        self._check_cells()

    # -- construction -----------------------------------------------------
    @classmethod
    def from_gmsh(
        cls,
        source,
        *,
        degree: int = 1,
        plastic_points: Literal["quadrature", "cell"] = "quadrature",
        comm: MPI.Comm = MPI.COMM_WORLD,
    ) -> Model:
        """Build a model from a live gmsh model or a ``.msh`` file.

        One physical surface per body (its name is the body name) and physical
        curves for boundary parts (their names are boundary names). The mesh is read
        in time linear in its size (:func:`dda_fenicsx.geometry.gmsh_mesh.mesh_from_gmsh_model`).

        Args:
            source: ``gmsh.model`` (meshed) or the path of a ``.msh`` file.
            degree: Lagrange degree of the displacement (1 or 2).
            plastic_points: ``"quadrature"`` or ``"cell"`` (see :class:`Model`).
            comm: MPI communicator (serial only for now).

        Returns:
            The model, with no materials assigned yet.
        """
        if isinstance(source, str | Path):
            path = Path(source)
            if not path.exists():
                raise FileNotFoundError(f"no such mesh file: {path}")
            data = mesh_from_msh_file(path, comm, gdim=2)
        else:
            data = mesh_from_gmsh_model(source, comm, gdim=2)
        groups = data.physical_groups
        bodies = {name: group.tag for name, group in groups.items() if group.dim == 2}
        boundaries = {name: group.tag for name, group in groups.items() if group.dim == 1}
        if data.cell_tags is None or not bodies:
            raise ValueError(
                "the gmsh model has no physical surfaces: add one physical surface per body"
            )
        return cls(
            data.mesh, data.cell_tags, data.facet_tags, bodies, boundaries, degree, plastic_points
        )

    @classmethod
    def from_mesh(
        cls,
        mesh: dmesh.Mesh,
        cell_tags: dmesh.MeshTags,
        facet_tags: dmesh.MeshTags | None = None,
        body_names: dict[str, int] | None = None,
        boundary_names: dict[str, int] | None = None,
        degree: int = 1,
        plastic_points: Literal["quadrature", "cell"] = "quadrature",
    ) -> Model:
        """Build a model from an existing DOLFINx mesh with cell (and facet) tags.

        Args:
            mesh: The mesh; its connected components are the bodies.
            cell_tags: One cell tag value per body.
            facet_tags: Facet tags for boundary parts.
            body_names: Optional names of the cell tag values.
            boundary_names: Optional names of the facet tag values.
            degree: Lagrange degree of the displacement (1 or 2).
            plastic_points: ``"quadrature"`` or ``"cell"`` (see :class:`Model`).
        """
        return cls(mesh, cell_tags, facet_tags, body_names, boundary_names, degree, plastic_points)

    # -- names --------------------------------------------------------------
    def body_tag(self, name: Name) -> int:
        """Return the cell tag of a body given by name or tag; raise ValueError if unknown."""
        assert self.body_names is not None
        if isinstance(name, str) and name in self.body_names:
            return self.body_names[name]
        if isinstance(name, int | np.integer) and int(name) in self._body_of_tag:
            return int(name)
        raise ValueError(f"unknown body {name!r}; the model's bodies are {sorted(self.body_names)}")

    def body_name(self, tag: int) -> str:
        """Return the name of the body with cell tag ``tag``."""
        if tag in self._body_of_tag:
            return self._body_of_tag[tag]
        raise ValueError(f"no body has cell tag {tag}")

    def boundary_tag(self, name: Name) -> int:
        """Return the facet tag of a boundary part; raise ValueError if unknown."""
        assert self.boundary_names is not None
        if isinstance(name, str) and name in self.boundary_names:
            tag = self.boundary_names[name]
        elif isinstance(name, int | np.integer) and int(name) in self._boundary_values:
            tag = int(name)
        else:
            raise ValueError(
                f"unknown boundary {name!r}; the model's boundary parts are "
                f"{sorted(self.boundary_names)}"
            )
        if tag not in self._faceted:
            raise ValueError(f"boundary {name!r} (facet tag {tag}) has no facets in the mesh")
        return tag

    # -- definitions --------------------------------------------------------
    def body(
        self,
        name: Name,
        material: Elastic,
        *,
        kind: str = "fe",
        fixed: Name | Sequence[Name] | None = None,
    ):
        """Assign a material and a kind to a body, optionally fixing boundary parts of it.

        The kinds are the paper's generalized elements (docs/method.md, section 2): ``"fe"``, a
        finite-element body on its mesh; ``"rigid"``, a rigid body with 3 dofs (u0, v0,
        theta) about its centroid; ``"dda"``, Shi's first-order DDA block with 6 dofs
        (rigid motion and a constant strain). A rigid body uses only the density of its
        material (E sets the scale of the static pseudo-inertia, which does not change
        the answer); a DDA block uses E, nu and density. Mohr-Coulomb bodies are FE bodies.

        Args:
            name: Body name or cell tag.
            material: Its bulk material, e.g. :class:`dda_fenicsx.Elastic`.
            kind: ``"fe"`` (default), ``"rigid"`` or ``"dda"``.
            fixed: Boundary part(s) where the displacement is zero.

        Returns:
            The :class:`Body`.
        """
        from dda_fenicsx.generalized import BODY_KINDS
        from dda_fenicsx.materials import MohrCoulomb

        if not isinstance(material, Elastic):
            raise TypeError(f"material must be a dda_fenicsx.Elastic, got {type(material)!r}")
        if kind not in BODY_KINDS:
            raise ValueError(f"unknown body kind {kind!r}; choose one of {list(BODY_KINDS)}")
        if kind != "fe" and isinstance(material, MohrCoulomb):
            raise ValueError(
                f"a Mohr-Coulomb body must be a finite-element body (kind='fe'), not {kind!r}: "
                "plastic flow needs the body's mesh"
            )
        body = self.bodies[self.body_name(self.body_tag(name))]
        body.material = material
        body.kind = kind
        if fixed is not None:
            for part in [fixed] if isinstance(fixed, str | int | np.integer) else fixed:
                self.fix(part)
        return body

    def joint(self, first: Name, second: Name, joint: Joint) -> None:
        """Define the joint between two bodies, or between two boundary parts.

        A joint given for boundary parts takes precedence over one for their bodies.

        Args:
            first: A body or boundary-part name (or tag).
            second: A body or boundary-part name (or tag).
            joint: The interface's :class:`dda_fenicsx.Joint`.
        """
        if not isinstance(joint, Joint):
            raise TypeError(f"joint must be a dda_fenicsx.Joint, got {type(joint)!r}")
        self.joints.append((self._joint_side(first), self._joint_side(second), joint))

    def _joint_side(self, name: Name) -> tuple[str, int]:
        """Resolve a joint end to ('body', tag) or ('boundary', tag)."""
        assert self.body_names is not None and self.boundary_names is not None
        if isinstance(name, str):
            if name in self.body_names:
                return ("body", self.body_names[name])
            if name in self.boundary_names:
                return ("boundary", self.boundary_tag(name))
        else:
            try:
                return ("body", self.body_tag(name))
            except ValueError:
                pass
        raise ValueError(
            f"unknown body or boundary {name!r}; bodies: {sorted(self.body_names)}, "
            f"boundary parts: {sorted(self.boundary_names)}"
        )

    def add_form(
        self, body: Name, term: Callable[[ufl.Argument, ufl.Argument, ufl.Measure], ufl.Form]
    ) -> None:
        """Add a user's bilinear term to the stiffness of a body.

        ``term(u, v, dx)`` returns a bilinear UFL form in the trial function u and the test
        function v, with ``dx`` the cell measure restricted to the body, e.g. an elastic
        foundation ``lambda u, v, dx: k * ufl.inner(u, v) * dx``. The analysis adds it to
        the stiffness (on the current configuration, with the bodies' own forms) and its
        action a(u, v) on the accumulated displacement u to the internal force; it adds no
        stress. On a rigid body or DDA block the term is reduced through T like the
        stiffness, T^T K_term T: it acts on the body's generalized motion.

        Args:
            body: Body name or cell tag.
            term: The function (u, v, dx) -> bilinear form.

        Raises:
            TypeError: If ``term`` is not callable or does not return a UFL form.
            ValueError: If the body is unknown or the form is not bilinear.
        """
        tag = self.body_tag(body)
        if not callable(term):
            raise TypeError(
                f"term must be a function (u, v, dx) -> bilinear UFL form, got {term!r}"
            )
        V = self.function_space
        form = term(ufl.TrialFunction(V), ufl.TestFunction(V), self.measure(tag))
        if not isinstance(form, ufl.Form):
            raise TypeError(
                f"the term of body {self.body_name(tag)!r} returned {type(form).__name__}, not a "
                "UFL form: return e.g. k * ufl.inner(u, v) * dx"
            )
        if len(form.arguments()) != 2:
            raise ValueError(
                f"the term of body {self.body_name(tag)!r} must be bilinear in (u, v), got a form "
                f"of arity {len(form.arguments())}: a load goes to body_force or traction"
            )
        self.stiffness_terms.append((tag, term))

    def user_stiffness_form(self, u: ufl.Argument, v: ufl.Argument) -> ufl.Form | None:
        """The sum of the user's terms (:meth:`add_form`), or None without any.

        Args:
            u: Trial function on :attr:`function_space`.
            v: Test function on :attr:`function_space`.
        """
        forms = [term(u, v, self.measure(tag)) for tag, term in self.stiffness_terms]
        return sum(forms[1:], start=forms[0]) if forms else None

    def fix(self, boundary: Name, components: Sequence[int] = (0, 1)) -> None:
        """Hold a boundary part fixed (zero displacement) in the given components."""
        ux, uy = (0.0 if c in components else None for c in (0, 1))
        self.displacements.append(
            PrescribedDisplacement(self.boundary_tag(boundary), (ux, uy), scaled=False)
        )

    def prescribe(
        self, boundary: Name, value: Sequence[float | None], *, scaled: bool = True
    ) -> None:
        """Prescribe the displacement of a boundary part.

        Args:
            boundary: Boundary-part name or facet tag.
            value: (ux, uy) per unit load factor, a vector of 2 numbers; None leaves a
                component free.
            scaled: If True (default) the displacement is ``load_factor * value``, so
                each increment prescribes ``(load_factor - previous) * value``.
        """
        ux, uy = finite_vector(
            "prescribed displacement", value, allow_none=True, components="(ux, uy)"
        )
        self.displacements.append(
            PrescribedDisplacement(self.boundary_tag(boundary), (ux, uy), scaled)
        )

    def _check_cells(self) -> None:
        """Refuse inverted, folded and zero-area cells, naming the bodies that have them."""
        tangled = tangled_cells(self.mesh.geometry.x, geometry_dofmap(self.mesh))
        if not tangled.any():
            return
        x = self.mesh.geometry.x
        dofmap = geometry_dofmap(self.mesh)
        found = []
        for body in self.bodies.values():
            bad = body.cells[tangled[body.cells]]
            if len(bad):
                centre = x[dofmap[bad[0], :3], :2].mean(axis=0)
                found.append(
                    f"body {body.name!r} has {len(bad)} inverted, folded or zero-area cells "
                    f"(e.g. cell {int(bad[0])} near ({centre[0]:.4g}, {centre[1]:.4g}))"
                )
        raise ValueError(
            "; ".join(found) + ": each lies on the same side of an edge as the cell across it "
            "(a node moved across the opposite edge of its cell) or has no area, so the mesh "
            "overlaps itself and areas, weights and stiffness would be wrong; fix the node "
            "coordinates or remesh the body"
        )

    # -- configurations -----------------------------------------------------
    @property
    def reference_coordinates(self) -> npt.NDArray[np.float64]:
        """The mesh coordinates at construction (read-only), where the loads are assembled."""
        return self._reference_coordinates

    def record_reference(self) -> None:
        """Take the mesh's current coordinates as the reference configuration.

        For a mesh whose nodes you moved yourself after building the model (the analyses
        call it when they start on such a mesh; they never move it themselves outside an
        increment).
        """
        self._reference_coordinates = self.mesh.geometry.x.copy()
        self._reference_coordinates.flags.writeable = False

    @contextmanager
    def configuration(self, coordinates: npt.ArrayLike) -> Iterator[None]:
        """Put the mesh in a configuration, restoring the previous one on exit.

        ``mesh.geometry.x[:] = coordinates`` for the ``with`` block, then the previous
        coordinates again (also if the block raises), e.g. to assemble on the reference:
        ``with model.configuration(model.reference_coordinates): ...``
        (:func:`mesh_configuration`).

        Args:
            coordinates: The node coordinates, of the shape of ``mesh.geometry.x`` (or of
                its first two columns).

        Raises:
            ValueError: If the shape does not match or a coordinate is NaN or inf.
        """
        with mesh_configuration(self.mesh, coordinates):
            yield

    # -- derived ------------------------------------------------------------
    @property
    def function_space(self) -> fem.FunctionSpace:
        """The vector Lagrange space of the displacement on all bodies."""
        if self._function_space is None:
            self._function_space = fem.functionspace(self.mesh, ("Lagrange", self.degree, (2,)))
        return self._function_space

    def measure(
        self, body: Name | None = None, *, quadrature_degree: int | None = None
    ) -> ufl.Measure:
        """Return ``dx`` over the whole mesh, or ``dx(tag)`` over one body.

        Args:
            body: A body's name or tag; None for the whole mesh.
            quadrature_degree: A fixed quadrature degree (e.g. to match a quadrature
                element); None lets UFL estimate it.
        """
        metadata = {} if quadrature_degree is None else {"quadrature_degree": quadrature_degree}
        dx = ufl.Measure("dx", domain=self.mesh, subdomain_data=self.cell_tags, metadata=metadata)
        return dx if body is None else dx(self.body_tag(body))

    def body_nodes(self, name: Name) -> npt.NDArray[np.integer]:
        """Geometry node indices (rows of ``mesh.geometry.x``) of a body."""
        body = self.bodies[self.body_name(self.body_tag(name))]
        return np.unique(geometry_dofmap(self.mesh)[body.cells].ravel())

    def joint_between(
        self, body_a: int, body_b: int, boundary_a: int | None, boundary_b: int | None
    ) -> Joint | None:
        """Return the joint for a pair between two bodies, or None if none was defined.

        Boundary-part joints take precedence over body joints; the last definition wins.
        """
        sides_a = {("body", body_a)} | ({("boundary", boundary_a)} if boundary_a else set())
        sides_b = {("body", body_b)} | ({("boundary", boundary_b)} if boundary_b else set())
        best, best_rank = None, -1
        for first, second, joint in self.joints:
            for x, y in ((first, second), (second, first)):
                if x in sides_a and y in sides_b:
                    rank = (x[0] == "boundary") + (y[0] == "boundary")
                    if rank >= best_rank:
                        best, best_rank = joint, rank
        return best

    def check(self) -> None:
        """Check the model is complete and consistent before an analysis.

        Raises:
            ValueError: If a body has no material, two bodies share nodes, or cells are
                inverted, folded over a neighbour or of zero area (e.g. after the mesh
                coordinates were moved).
        """
        self._check_cells()
        missing = [name for name, body in self.bodies.items() if body.material is None]
        if missing:
            raise ValueError(
                f"bodies {missing} have no material: call model.body(name, dda.Elastic(...))"
            )
        tdim = self.mesh.topology.dim
        self.mesh.topology.create_connectivity(tdim, 0)
        cell_to_vertex = self.mesh.topology.connectivity(tdim, 0).array.reshape(-1, 3)
        if bodies_share_vertices(cell_to_vertex, self.cell_tags):
            bodies = [(body.name, body.tag, body.cells) for body in self.bodies.values()]
            other, name, count = first_shared_vertices(cell_to_vertex, bodies)
            raise ValueError(
                f"bodies {self.body_name(other)!r} and {name!r} share {count} mesh nodes; "
                "touching bodies must not share nodes: build each body from its own gmsh points "
                "and curves (no fragment / coherence / removeDuplicateNodes)"
            )
        if self.default_joint is None and not self.joints and len(self.bodies) > 1:
            warnings.warn(
                "no joints defined: contacts between bodies use a frictionless, cohesionless "
                "joint; define them with model.joint(a, b, dda.Joint(...))",
                stacklevel=2,
            )


@contextmanager
def mesh_configuration(mesh: dmesh.Mesh, coordinates: npt.ArrayLike) -> Iterator[None]:
    """Give ``mesh`` the node coordinates ``coordinates`` in the block; restore them after.

    The one place that moves a mesh: the analyses move the model's mesh to a state's
    configuration only while an increment runs, the writers to a result's while they
    write; the previous coordinates come back also if the block raises.

    Args:
        mesh: The mesh.
        coordinates: The node coordinates, of the shape of ``mesh.geometry.x`` (or of its
            first two columns).

    Raises:
        ValueError: If the shape does not match or a coordinate is NaN or inf.
    """
    x = mesh.geometry.x
    coordinates = np.asarray(coordinates, dtype=x.dtype)
    if coordinates.shape not in (x.shape, (x.shape[0], 2)):
        raise ValueError(
            f"coordinates must have the shape {x.shape} of mesh.geometry.x (or "
            f"({x.shape[0]}, 2)), got {coordinates.shape}"
        )
    if not np.all(np.isfinite(coordinates)):
        raise ValueError("coordinates contain NaN or inf")
    previous = x.copy()
    try:
        x[:, : coordinates.shape[1]] = coordinates
        yield
    finally:
        x[:] = previous
