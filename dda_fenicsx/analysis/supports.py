"""Start checks: which bodies are held, by supports or by contacts.

A body is anchored when its supports block its three rigid motions; a group of bodies in
contact is held when one of them is anchored, when their supports together block the
group's rigid motions, or when its loads do no work on the motions left free. A static
analysis refuses a model with an unheld group; every analysis checks the joints' parts are
near each other and that no bodies overlap at the start.
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.contact import (
    ContactPairs,
)

from .parts import AnalysisParts


def rigid_modes(
    points: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The three rigid motions of a set of nodes: translations and rotation about their mean.

    Args:
        points: (n, 2) node coordinates.

    Returns:
        (x, modes): the coordinates relative to their mean, and the (2n x 3) displacements
        (x, y interleaved) of the unit translations along x and y and of the unit
        (small) rotation, u = (-y, x).
    """
    x = points - points.mean(axis=0)
    modes = np.zeros((2 * len(points), 3))
    modes[0::2, 0] = 1.0
    modes[1::2, 1] = 1.0
    modes[0::2, 2] = -x[:, 1]
    modes[1::2, 2] = x[:, 0]
    return x, modes


class SupportChecks(AnalysisParts):
    """The support and start checks of an analysis (a part of IncrementalAnalysis)."""

    def _floating_bodies(self) -> list:
        """The bodies whose supports leave a rigid-body mode free (held only by contacts).

        A body is anchored when its prescribed dofs block its three rigid modes (two
        translations and the rotation): the rigid modes restricted to those dofs have
        rank 3.
        """
        coordinates = self.V.tabulate_dof_coordinates()[:, :2]
        fixed = np.zeros(self.num_nodal_dofs, dtype=bool)
        fixed[self._nodal_fixed] = True
        floating = []
        for body in self.model.bodies.values():
            blocks = np.unique(self.V.dofmap.list[body.cells].ravel())
            x, modes = rigid_modes(coordinates[blocks])
            dofs = np.column_stack([2 * blocks, 2 * blocks + 1]).ravel()
            held = modes[fixed[dofs]]
            if held.shape[0] < 3 or np.linalg.matrix_rank(held, tol=1e-9 * np.abs(x).max()) < 3:
                floating.append(body)
        return floating

    def _unheld_groups(self, pairs: ContactPairs) -> list[dict]:
        """The groups of bodies that neither supports nor contacts hold against their loads.

        Bodies are grouped by the contact pairs of the start configuration (pairs within
        the search distance, open or closed). A group is held if one of its bodies is
        anchored by its supports (:meth:`_floating_bodies`), if the supports of its bodies
        together block the group's three rigid motions, or if its loads (the dead part and
        the part scaled by the load factor, each) do no work on the rigid motions its
        supports leave free (a self-balanced group). Vectorized over the groups: the rank
        of the supports comes from each group's 3 x 3 Gram matrix of its rigid motions at
        the fixed dofs.

        Args:
            pairs: The contact pairs of the start configuration.

        Returns:
            Per unheld group: ``names`` (its bodies), ``held`` (how many of its 3 rigid
            motions the supports hold) and ``free`` (a description of the free motion when
            one is free, else None).
        """
        model = self.model
        bodies = list(model.bodies.values())
        floating = {body.name for body in self._floating_bodies()}
        anchored = np.array([body.name not in floating for body in bodies])
        if anchored.all():
            return []
        index_of_tag, count, group_of_body = self._contact_groups(pairs)
        if np.isin(np.arange(count), group_of_body[anchored]).all():
            return []

        # every dof block (node) with its group, position, loads and supports
        dofmap = self.V.dofmap.list
        num_blocks = self.num_nodal_dofs // 2
        block_body = np.full(num_blocks, -1, dtype=np.int64)
        cell_body = np.full(dofmap.shape[0], -1, dtype=np.int64)
        for body in bodies:
            cell_body[body.cells] = index_of_tag[body.tag]
        block_body[dofmap.ravel()] = np.repeat(cell_body, dofmap.shape[1])
        on_body = block_body >= 0
        group = np.where(on_body, group_of_body[np.maximum(block_body, 0)], count)
        x = self.V.tabulate_dof_coordinates()[:num_blocks, :2]
        fixed = np.zeros(self.num_nodal_dofs, dtype=bool)
        fixed[self._nodal_fixed] = True
        fixed_xy = fixed.reshape(-1, 2)

        def per_group(weights: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return np.bincount(group, weights=weights, minlength=count + 1)[:count]

        nodes = np.maximum(per_group(np.ones(num_blocks)), 1.0)
        centre = np.column_stack([per_group(x[:, 0]), per_group(x[:, 1])]) / nodes[:, None]
        relative = x - np.vstack([centre, np.zeros((1, 2))])[group]
        size = np.sqrt(per_group((relative**2).sum(axis=1)) / nodes)
        size = np.where(size > 0, size, 1.0)
        xi, eta = (relative / np.append(size, 1.0)[group][:, None]).T
        # Gram matrix of the rigid motions (u, v, theta L) at the fixed dofs:
        # a fixed x dof is the row (1, 0, -eta), a fixed y dof (0, 1, xi)
        fx, fy = fixed_xy[:, 0].astype(float), fixed_xy[:, 1].astype(float)
        gram = np.zeros((count, 3, 3))
        gram[:, 0, 0] = per_group(fx)
        gram[:, 1, 1] = per_group(fy)
        gram[:, 0, 2] = gram[:, 2, 0] = per_group(-eta * fx)
        gram[:, 1, 2] = gram[:, 2, 1] = per_group(xi * fy)
        gram[:, 2, 2] = per_group(eta**2 * fx + xi**2 * fy)
        values, vectors = np.linalg.eigh(gram)
        free = values <= 1e-12 * values.max(axis=1, keepdims=True)

        unbalanced = np.zeros(count, dtype=bool)
        for load in self.external_loads.parts(0.0):
            f = load.reshape(-1, 2)
            work = np.column_stack(
                [per_group(f[:, 0]), per_group(f[:, 1]), per_group(xi * f[:, 1] - eta * f[:, 0])]
            )
            scale = per_group(np.abs(f).sum(axis=1))
            along = np.abs(np.einsum("gij,gi->gj", vectors, work))
            unbalanced |= (free & (along > 1e-8 * scale[:, None])).any(axis=1)
        unheld = unbalanced & ~np.isin(np.arange(count), group_of_body[anchored])
        order = np.argsort(group_of_body, kind="stable")
        members = np.split(order, np.cumsum(np.bincount(group_of_body, minlength=count))[:-1])
        groups = []
        for g in np.flatnonzero(unheld):
            held = int(3 - free[g].sum())
            description = None
            if held == 2:
                u, v, rotation = vectors[g][:, np.flatnonzero(free[g])[0]]
                theta = rotation / size[g]
                if abs(rotation) <= 1e-6 * np.hypot(u, v):
                    direction = np.round(np.array([u, v]) / np.hypot(u, v), 6) + 0.0
                    description = (
                        "translation along x"
                        if abs(direction[1]) < 1e-6
                        else "translation along y"
                        if abs(direction[0]) < 1e-6
                        else f"translation along {tuple(direction.tolist())}"
                    )
                else:
                    point = centre[g] + np.array([-v, u]) / theta
                    description = f"rotation about {tuple(np.round(point, 6).tolist())}"
            groups.append(
                {
                    "names": [bodies[i].name for i in members[g]],
                    "held": held,
                    "free": description,
                }
            )
        return groups

    def _contact_groups(
        self, pairs: ContactPairs
    ) -> tuple[npt.NDArray[np.int64], int, npt.NDArray[np.int32]]:
        """The bodies connected through contact pairs (the components of the contact graph).

        Returns:
            (body index of each cell tag value, in the order of ``model.bodies``; the
            number of groups; the group of each body, in that order).
        """
        from scipy.sparse.csgraph import connected_components

        tags = np.array([body.tag for body in self.model.bodies.values()])
        index_of_tag = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        index_of_tag[tags] = np.arange(len(tags))
        edges = (index_of_tag[pairs.point_body], index_of_tag[pairs.segment_body])
        graph = scipy.sparse.coo_matrix((np.ones(len(pairs)), edges), shape=(len(tags),) * 2)
        count, group_of_body = connected_components(graph, directed=False)
        return index_of_tag, int(count), group_of_body

    def _check_supported(self, pairs: ContactPairs) -> None:
        """Check the bodies are held at the start (a hook: a static analysis needs it).

        A dynamic analysis lets bodies without support or contact move (a block dropped
        onto a base), so this default does nothing.
        """

    def _check_initial_contacts(self) -> None:
        """Search the pairs of the start configuration once.

        Raises ValueError if bodies overlap (from the search: also a body inside
        another) or, in a static analysis, if a body is held by neither supports nor
        contacts (:meth:`_check_supported`), and warns about joints between parts whose
        boundaries are not near each other.
        """
        pairs = self.contact_search(self.model.mesh.geometry.x)
        self._check_supported(pairs)
        touching = {
            tuple(sorted((int(a), int(b))))
            for a, b in zip(pairs.point_body, pairs.segment_body, strict=True)
        }
        for first, second, _ in self.model.joints:
            body_of = []
            for kind, tag in (first, second):
                if kind == "body":
                    body_of.append(tag)
                else:
                    owners = self.topology.facet_body[self.topology.facet_tag == tag]
                    body_of.append(int(owners[0]) if len(owners) else -1)
            if tuple(sorted(body_of)) not in touching:
                warnings.warn(
                    f"the joint between {self._side_name(first)!r} and "
                    f"{self._side_name(second)!r} joins parts that are not within the search "
                    f"distance {self.search_distance:.3g} of each other: it has no contact "
                    "pairs now (it will act if they come near)",
                    stacklevel=3,
                )

    def _side_name(self, side: tuple[str, int]) -> str:
        kind, tag = side
        if kind == "body":
            return self.model.body_name(tag)
        names = [n for n, t in (self.model.boundary_names or {}).items() if t == tag]
        return names[0] if names else str(tag)
