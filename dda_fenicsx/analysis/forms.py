"""The bodies' operators: UFL forms of the generalized elements, loads and supports.

The stiffness, mass and internal-force forms of every body, grouped by material (one form
per material, ``dx(tags)``), the stress-increment expressions, the dead loads (assembled
once on the reference configuration) and the prescribed displacements on the generalized
dofs (docs/method.md, section 2).
"""

from __future__ import annotations

import functools
import operator

import numpy as np
import numpy.typing as npt
import scipy.sparse
import ufl
from dolfinx import fem

from dda_fenicsx._compat import coordinate_degree, matrix_to_scipy
from dda_fenicsx.block_operators import BlockOperators
from dda_fenicsx.elements import grouped_measures, mass_form, stiffness_form, strain
from dda_fenicsx.loads import ExternalLoads
from dda_fenicsx.materials import Elastic

from .parts import AnalysisParts, body_material


class BodyForms(AnalysisParts):
    """The UFL forms, loads and supports of an analysis (a part of IncrementalAnalysis)."""

    def _build_forms(self) -> None:
        model, V = self.model, self.V
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        degree = model.degree
        self.stress_space = fem.functionspace(model.mesh, ("DG", degree - 1, (2, 2)))
        self.stress = fem.Function(self.stress_space, name="stress")
        self.displacement = fem.Function(V, name="displacement")
        """The accumulated displacement of the committed state (on the reference mesh)."""
        groups = self._material_groups()
        # the user's own bilinear terms (Model.add_form), e.g. an elastic foundation
        user = model.user_stiffness_form(u, v)
        measures = self._group_measures(groups, user)
        stiffness_terms = [
            stiffness_form(u, v, material, dx)
            for (material, _, _), dx in zip(groups, measures, strict=True)
        ]
        if user is not None:
            stiffness_terms.append(user)
        stiffness = functools.reduce(operator.add, stiffness_terms)
        # Loads are dead loads, assembled on the reference configuration (so mass and
        # applied forces are conserved while the geometry is updated): ExternalLoads
        self.external_loads = ExternalLoads(model, V)
        """The model's loads as nodal forces (:class:`~dda_fenicsx.loads.ExternalLoads`)."""
        self._stiffness = fem.form(stiffness)
        mass_terms = [
            mass_form(u, v, material, dx)
            for (material, _, _), dx in zip(groups, measures, strict=True)
            if material.density > 0.0
        ]
        # the consistent mass, on the reference configuration (mass is conserved); None
        # when no body has a density
        self.mass = (
            matrix_to_scipy(
                fem.assemble_matrix(fem.form(functools.reduce(operator.add, mass_terms)))
            )
            .tocsr()
            .copy()
            if mass_terms
            else None
        )
        internal = ufl.inner(self.stress, strain(v)) * model.measure()
        if user is not None:  # the user's terms act on the accumulated displacement
            internal += ufl.action(user, self.displacement)
        self._internal = fem.form(internal)
        # stress increment expressions per body
        self._increment_function = fem.Function(V)
        points = self.stress_space.element.interpolation_points
        # rigid bodies carry no stress (their increments have no strain)
        self._stress_expressions = [
            (cells, fem.Expression(material.stress(strain(self._increment_function)), points))
            for material, _, cells in self._material_groups(kinds=("fe", "dda"))
        ]
        self._stress_increment = fem.Function(self.stress_space)
        self._build_block_forms(user)

    def _build_block_forms(self, user: ufl.Form | None) -> None:
        """The closed-form operators of the rigid bodies and DDA blocks, where they apply.

        They apply when some body is rigid or a DDA block, the geometry is of order 1
        (straight-sided cells) and no user's term (:meth:`Model.add_form`) acts on a rigid
        body or DDA block (:class:`~dda_fenicsx.block_operators.BlockOperators`). The FE
        bodies keep their UFL forms (``self._stiffness_fe``, ``self._internal_fe``, with
        the user's terms; None without FE bodies) and their part of the mass.
        ``self._blocks`` is None where the closed forms do not apply: the UFL forms of
        every body are reduced by T instead (:meth:`_body_operators`).
        """
        model, V = self.model, self.V
        reduced = {body.tag for body in self.generalized.reduced}
        self._blocks: BlockOperators | None = None
        self._stiffness_fe: fem.Form | None = None
        self._internal_fe: fem.Form | None = None
        self._mass_fe: scipy.sparse.csr_matrix | None = None
        if (
            not reduced
            or coordinate_degree(model.mesh) != 1
            or any(tag in reduced for tag, _ in model.stiffness_terms)
        ):
            return
        self._blocks = BlockOperators(model, self.generalized)
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        fe_groups = self._material_groups(kinds=("fe",))
        if fe_groups:
            measures = self._group_measures(fe_groups, user)
            fe_terms = [
                stiffness_form(u, v, material, dx)
                for (material, _, _), dx in zip(fe_groups, measures, strict=True)
            ]
            if user is not None:
                fe_terms.append(user)
            self._stiffness_fe = fem.form(functools.reduce(operator.add, fe_terms))
            internal_fe = functools.reduce(
                operator.add, [ufl.inner(self.stress, strain(v)) * dx for dx in measures]
            )
            if user is not None:
                internal_fe += ufl.action(user, self.displacement)
            self._internal_fe = fem.form(internal_fe)
        if self.mass is not None and len(self.generalized.fe_dofs):
            self._mass_fe = self._blocks.fe_part(self.mass)

    def _body_operators(
        self,
    ) -> tuple[scipy.sparse.csr_matrix, npt.NDArray[np.float64]]:
        """K = T^T K T and f_int = T^T f_int(sigma_t) on the current geometry (generalized dofs).

        Closed forms for the rigid bodies and DDA blocks where they apply
        (:meth:`_build_block_forms`), the UFL forms of the FE bodies; call
        ``generalized.update()`` on the current geometry first.
        """
        generalized = self.generalized
        if self._blocks is None:
            K = generalized.reduce(matrix_to_scipy(fem.assemble_matrix(self._stiffness)).tocsr())
        else:
            K = self._blocks.stiffness()
            if self._stiffness_fe is not None:
                K = K + self._blocks.fe_part(
                    matrix_to_scipy(fem.assemble_matrix(self._stiffness_fe))
                )
        return K.tocsr(), self._internal_force()

    def _internal_force(self) -> npt.NDArray[np.float64]:
        """f_int = T^T f_int(sigma) of the current stresses on the current geometry."""
        if self._blocks is None:
            return self.generalized.reduce_vector(fem.assemble_vector(self._internal).array.copy())
        internal = self._blocks.internal(self.stress)
        if self._internal_fe is not None:
            fe = self.generalized.fe_dofs
            internal[: len(fe)] = fem.assemble_vector(self._internal_fe).array[fe]
        return internal

    def _reduced_mass(self) -> scipy.sparse.csr_matrix:
        """The mass T^T M T on the current geometry (closed forms where they apply)."""
        if self.mass is None:
            raise ValueError("the model has no mass: give its materials a density")
        if self._blocks is None:
            return self.generalized.reduce(self.mass)
        blocks = self._blocks.mass()
        return (blocks if self._mass_fe is None else self._mass_fe + blocks).tocsr()

    def _group_measures(self, groups, user: ufl.Form | None) -> list[ufl.Measure]:
        """The cell measure of each group of :meth:`_material_groups` (one subdomain each).

        With a user's term (:meth:`Model.add_form`, on the bodies' own cell tags) the
        groups' measures are ``dx(tags)`` on the same cell tags, so they can be summed
        with it; else one subdomain per group (:func:`~dda_fenicsx.elements.grouped_measures`).
        """
        model = self.model
        if user is not None:
            dx = ufl.Measure("dx", domain=model.mesh, subdomain_data=model.cell_tags)
            return [dx(tags) for _, tags, _ in groups]
        return grouped_measures(model.mesh, [cells for _, _, cells in groups])

    def _material_groups(
        self, kinds: tuple[str, ...] = ("fe", "rigid", "dda")
    ) -> list[tuple[Elastic, tuple[int, ...], npt.NDArray[np.int32]]]:
        """The bodies of the given kinds grouped by material: (material, cell tags, cells).

        One UFL form per material (``dx(tags)``) instead of one per body keeps the
        set-up of models with hundreds of blocks fast.
        """
        groups: dict[int, tuple[Elastic, list[int], list[npt.NDArray[np.int32]]]] = {}
        for body in self.model.bodies.values():
            if body.kind not in kinds:
                continue
            material = body_material(body)
            material, tags, cells = groups.setdefault(id(material), (material, [], []))
            tags.append(body.tag)
            cells.append(body.cells)
        return [
            (material, tuple(tags), np.sort(np.concatenate(cells)).astype(np.int32))
            for material, tags, cells in groups.values()
        ]

    def _build_supports(self) -> None:
        model = self.model
        fixed, values, scaled = [], [], []
        for condition in model.displacements:
            if model.facet_tags is None:  # a support names a tagged boundary part
                raise ValueError(
                    "the model has supports but no facet tags: give the mesh's facet tags "
                    "(e.g. from gmsh physical curves) to tag the supported boundaries"
                )
            facets = model.facet_tags.find(condition.boundary)
            for component, component_value in enumerate(condition.value):
                if component_value is None:
                    continue
                dofs = fem.locate_dofs_topological(self.V.sub(component), 1, facets)
                fixed.append(dofs)
                values.append(np.full(len(dofs), component_value))
                scaled.append(np.full(len(dofs), condition.scaled))
        if fixed:
            fixed_dofs = np.concatenate(fixed).astype(np.int64)
            order = np.argsort(fixed_dofs, kind="stable")
            fixed_dofs, unique = np.unique(fixed_dofs[order], return_index=True)
            value = np.concatenate(values)[order][unique]
            scaled_flag = np.concatenate(scaled)[order][unique]
        else:
            fixed_dofs = np.zeros(0, dtype=np.int64)
            value = np.zeros(0)
            scaled_flag = np.zeros(0, dtype=bool)
        self._nodal_fixed = fixed_dofs
        # on the generalized dofs (a supported rigid body or DDA block is fixed entirely)
        dofs, value, scaled_flag = self.generalized.supports(fixed_dofs, value, scaled_flag)
        order = np.argsort(dofs)
        self.fixed = dofs[order]
        self.prescribed_value = value[order]
        self.prescribed_scaled = scaled_flag[order]
        mask = np.ones(self.num_dofs, dtype=bool)
        mask[self.fixed] = False
        self.free = np.flatnonzero(mask)

    def _loads(self, load_factor: float, time: float | None = None) -> npt.NDArray[np.float64]:
        """External generalized forces T^T F at ``load_factor`` and ``time``.

        ``time`` is the time of a dynamic analysis; a static analysis passes none, and
        loads given as functions of time see the load factor.
        """
        nodal = self.external_loads.vector(load_factor, load_factor if time is None else time)
        return self.generalized.reduce_vector(nodal)

    def _prescribed_increment(self, load_factor: float) -> npt.NDArray[np.float64]:
        current = self.state.generalized_displacement[self.fixed]
        target = np.where(
            self.prescribed_scaled, load_factor * self.prescribed_value, self.prescribed_value
        )
        return target - current
