"""The force-based condensation of block systems by body blocks (docs/method.md, section 6).

A is block diagonal by body: the block-diagonal path (rigid bodies' and DDA blocks' blocks
inverted, FE bodies factorized) must give the W, M, q and LCP solution of the direct
factorization of all of A, A^{-1} G^T solved dense (the formulas of the method, written
out here), to round-off.
"""

from dataclasses import replace

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
import scipy.sparse
import ufl
from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.condensation import (
    SCIPY_SUPERLU,
    BlockDiagonalInverse,
    CondensationCache,
    ForceCondensedSystem,
    SparseCholesky,
    apply_J,
    available_solver_types,
    condense,
    condense_force_based,
)
from dda_fenicsx.contact import BoundaryTopology, contact_force_elements, search_pairs
from dda_fenicsx.elements import stiffness_form
from dda_fenicsx.lcp import LCPStatus, lemke

ROCK = dda.Elastic(E=1.0e9, nu=0.25, density=2600.0)
TOLERANCE = 1e-12
DEFAULT = "mumps" if "mumps" in available_solver_types() else SCIPY_SUPERLU


def _model(layout, kinds):
    """A model of the layout with the bodies' kinds (the first body, the base, fixed)."""
    model = layout.to_model()
    for (name, kind), fixed in zip(
        zip(model.bodies, kinds, strict=True), ["base_bottom"] + [None] * len(kinds), strict=False
    ):
        model.body(name, ROCK, kind=kind, fixed=fixed)
    model.default_joint = dda.Joint(friction_angle=30.0)
    return model


MODELS = {
    "stack": lambda: _model(dda.geometry.stack(3, mesh_size=0.5), ["rigid"] * 4),
    "wall": lambda: _model(dda.geometry.brick_wall(2, 3, mesh_size=0.4), ["rigid"] + ["rigid"] * 7),
    "dda stack": lambda: _model(dda.geometry.stack(3, mesh_size=0.5), ["rigid"] + ["dda"] * 3),
    # more than the 100 unknowns whose warm basis solve_basis solves from the dense M
    "larger wall": lambda: _model(dda.geometry.brick_wall(4, 6, mesh_size=0.4), ["rigid"] * 27),
    "mixed": lambda: _model(dda.geometry.stack(3, mesh_size=0.25), ["fe", "rigid", "fe", "dda"]),
    "fe": lambda: _model(dda.geometry.stack(1, mesh_size=0.25), ["fe", "fe"]),
}
SOLVERS = {"mixed": "block-diagonal + ", "fe": DEFAULT}
"""The start of each model's solver type (default: "block-diagonal")."""


def _increment(model, distance=0.05):
    """A = T^T (K + c M) T, the contact elements on the generalized dofs, and the bodies.

    The pseudo-mass c = E / area keeps cond(A) small, so that the two paths agree to
    round-off (their differences are of order eps cond(A)).
    """
    run = dda.StaticAnalysis(model, verbose=False)
    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    form = sum(
        stiffness_form(u, v, body.material, model.measure(name))
        + ROCK.E * ufl.inner(u, v) * model.measure(name)
        for name, body in model.bodies.items()
    )
    generalized = run.generalized
    A = generalized.reduce(matrix_to_scipy(fem.assemble_matrix(fem.form(form))).tocsr())
    pairs = search_pairs(model, BoundaryTopology.build(model), distance)
    nodal = contact_force_elements(pairs, 2 * V.dofmap.index_map.size_local)
    elements = replace(nodal, G=generalized.reduce_columns(nodal.G))  # C_R follows G
    structure = {
        "dof_body": generalized.body_of_dof[run.free],
        "pair_bodies": np.column_stack([pairs.point_body, pairs.segment_body]),
    }
    return A, elements, run.free, structure


@pytest.fixture(scope="module", params=list(MODELS))
def increment(request):
    return request.param, _increment(MODELS[request.param]())


def _reference(A, elements, free):
    """W, s, M = P^T s W P + E and the solver of the direct factorization of all of A."""
    factor = SparseCholesky(A[free][:, free].tocsr())
    G_free = elements.G[:, free].toarray()
    W = G_free @ factor.solve(G_free.T.copy()) + np.diag(elements.compliance)
    W = 0.5 * (W + W.T)
    diagonal = np.abs(np.diag(W))
    scale = 1.0 / np.median(diagonal[diagonal > 0])
    count = elements.friction.size
    P = np.zeros((2 * count, 4 * count))
    E = np.zeros((4 * count, 4 * count))
    for i in range(count):
        P[2 * i, 4 * i], P[2 * i + 1, 4 * i + 1], P[2 * i + 1, 4 * i + 2] = 1.0, -1.0, 1.0
        E[4 * i : 4 * i + 3, 4 * i + 3] = [-elements.dilation[i], 1.0, 1.0]
        E[4 * i + 3, 4 * i : 4 * i + 3] = [elements.friction[i], -1.0, -1.0]
    return W, scale, P.T @ (scale * W) @ P + E, factor


def _relative(value, reference):
    value = value.toarray() if scipy.sparse.issparse(value) else np.asarray(value)
    return float(np.abs(value - reference).max() / np.abs(reference).max())


def test_block_diagonal_path_equals_the_direct_factorization(increment):
    name, (A, elements, free, structure) = increment
    system = condense_force_based(A, elements, free, **structure)
    W, scale, M, factor = _reference(A, elements, free)
    assert elements.friction.size > 0
    assert system.solver_type.startswith(SOLVERS.get(name, "block-diagonal"))
    assert _relative(system.delassus, W) <= TOLERANCE
    assert abs(system.force_scale - scale) <= TOLERANCE * scale
    assert _relative(system.M, M) <= TOLERANCE
    load = np.random.default_rng(2).standard_normal(len(free))
    assert _relative(system.solve(load), factor.solve(load)) <= TOLERANCE
    free_gap = elements.gap + system.G_free @ system.solve(load)
    reference = ForceCondensedSystem(
        free,
        factor,
        elements.G,
        system.G_free,
        system.influence,
        np.zeros((0, 0)),
        M,
        elements,
        delassus=scipy.sparse.csr_matrix(W),
        force_scale=scale,
    )
    q = reference.lcp_vector(elements.gap + system.G_free @ factor.solve(load))
    assert _relative(system.lcp_vector(free_gap), q) <= TOLERANCE
    R = np.random.default_rng(3).standard_normal(2 * elements.friction.size)
    G_free = elements.G[:, free].toarray()
    displacement = factor.solve(G_free.T @ apply_J(R))
    assert _relative(system.displacement(np.zeros(len(free)), R), displacement) <= TOLERANCE


def test_block_diagonal_lcp_solution_solves_the_direct_one(increment):
    _, (A, elements, free, structure) = increment
    system = condense_force_based(A, elements, free, **structure)
    _, _, M, factor = _reference(A, elements, free)
    load = -np.abs(np.random.default_rng(4).standard_normal(len(free)))
    q = system.lcp_vector(elements.gap + system.G_free @ system.solve(load))
    solution = lemke(system.M, q)
    assert solution.status is LCPStatus.SOLVED
    z = solution.z
    w = M @ z + q
    scale = np.abs(M).max() * np.abs(z).max() + np.abs(q).max()
    assert w.min() >= -1e-10 * scale
    assert abs(z @ w) <= 1e-10 * scale * max(np.abs(z).max(), 1.0)


def test_block_inverse_solves_as_the_factorization(increment):
    _, (A, _, free, structure) = increment
    A_free = A[free][:, free].tocsr()
    inverse = BlockDiagonalInverse(A_free, structure["dof_body"])
    factor = SparseCholesky(A_free)
    B = np.random.default_rng(5).standard_normal((len(free), 3))
    assert _relative(inverse.solve(B), factor.solve(B)) <= TOLERANCE
    assert _relative(inverse.solve(B[:, 0]), factor.solve(B[:, 0])) <= TOLERANCE
    sparse = scipy.sparse.random(len(free), 4, density=0.05, random_state=6, format="csc")
    assert _relative(inverse.solve_sparse(sparse), factor.solve(sparse.toarray())) <= TOLERANCE


def _drop_pairs(elements, keep):
    """The contact elements of the pairs ``keep`` only."""
    rows = np.column_stack([2 * keep, 2 * keep + 1]).ravel()
    strength = np.column_stack([3 * keep, 3 * keep + 1, 3 * keep + 2]).ravel()
    return replace(
        elements,
        G=elements.G[rows],
        K_fc=elements.K_fc[strength],
        compliance=elements.compliance[rows],
        gap=elements.gap[rows],
        friction=elements.friction[keep],
        dilation=elements.dilation[keep],
    )


def _same(system, fresh):
    """True if two condensations have the same W, M and influence, entry for entry."""
    return (
        all(
            abs(getattr(system, name) - getattr(fresh, name)).max() == 0.0
            for name in ("delassus", "M", "influence")
        )
        and system.force_scale == fresh.force_scale
    )


def _close(system, fresh, load):
    """True if two condensations agree to 1e-14 (W, M and A^{-1} f)."""
    return (
        _relative(system.M, fresh.M.toarray()) <= 1e-14
        and _relative(system.delassus, fresh.delassus.toarray()) <= 1e-14
        and _relative(system.solve(load), fresh.solve(load)) <= 1e-14
    )


def test_reused_patterns_give_the_fresh_condensation(increment):
    _, (A, elements, free, structure) = increment
    load = np.random.default_rng(8).standard_normal(len(free))
    cache = CondensationCache()
    first = condense_force_based(A, elements, free, cache=cache, **structure)
    assert _same(first, condense_force_based(A, elements, free, **structure))
    again = condense_force_based(A, elements, free, cache=cache, **structure)
    assert _same(again, first)
    solved = first.solve(load)
    stiffer = (1.5 * A).tocsr()  # the same pattern, new values
    reused = condense_force_based(stiffer, elements, free, cache=cache, **structure)
    assert np.array_equal(first.solve(load), solved)  # a kept system keeps its A
    assert _close(reused, condense_force_based(stiffer, elements, free, **structure), load)
    factorization = cache.factorization
    del first, again, reused
    softer = (0.75 * A).tocsr()  # no system holds the factorization: refactorized in place
    refactorized = condense_force_based(softer, elements, free, cache=cache, **structure)
    assert cache.factorization is factorization
    assert _close(refactorized, condense_force_based(softer, elements, free, **structure), load)


def test_a_changed_pair_set_rebuilds(increment):
    _, (A, elements, free, structure) = increment
    cache = CondensationCache()
    condense_force_based(A, elements, free, cache=cache, **structure)
    keep = np.arange(0, elements.friction.size, 2)
    fewer = _drop_pairs(elements, keep)
    fewer_structure = {**structure, "pair_bodies": structure["pair_bodies"][keep]}
    reused = condense_force_based(A, fewer, free, cache=cache, **fewer_structure)
    fresh = condense_force_based(A, fewer, free, **fewer_structure)
    assert reused.M.shape == (4 * keep.size, 4 * keep.size)
    assert _same(reused, fresh)
    W, _, M, _ = _reference(A, fewer, free)
    assert _relative(reused.M, M) <= TOLERANCE


def test_paper_condensation_by_blocks_equals_the_direct_one():
    """A rigid block on an elastic base: independent pairs, the paper's condensation."""
    model = _model(dda.geometry.stack(1, mesh_size=0.25), ["fe", "rigid"])
    A, elements, free, _ = _increment(model)
    _, _, _, factor = _reference(A, elements, free)
    system = condense(A, elements, free)
    reference = condense(A, elements, free, factor=factor)
    assert system.solver_type.startswith("block-diagonal + ")
    assert _relative(system.M, reference.M) <= TOLERANCE
    assert _relative(system.K_R, reference.K_R) <= TOLERANCE


def test_an_analysis_names_the_block_diagonal_solver():
    model = _model(dda.geometry.stack(2, mesh_size=0.5), ["rigid"] * 3)
    model.gravity((0.0, -9.81))
    static = dda.StaticAnalysis(model, verbose=False)
    result = static.run([1.0])[-1]
    assert static.factorization == "block-diagonal"
    area = fem.assemble_scalar(fem.form(fem.Constant(model.mesh, 1.0) * ufl.dx))
    weight = ROCK.density * 9.81 * area  # the fixed base's own weight included
    assert abs(result.reaction[1::2].sum() - weight) <= 1e-9 * weight


def test_without_numba_the_sparse_products_give_the_same_system(increment, monkeypatch):
    from dda_fenicsx import compiled as switch

    _, (A, elements, free, structure) = increment
    compiled = condense_force_based(A, elements, free, **structure)
    monkeypatch.setattr(switch, "USE_NUMBA", False)
    products = condense_force_based(A, elements, free, **structure)
    assert _relative(products.delassus, compiled.delassus.toarray()) <= TOLERANCE
    assert _relative(products.M, compiled.M.toarray()) <= TOLERANCE
    assert products.force_scale == pytest.approx(compiled.force_scale, rel=TOLERANCE)


def test_a_deferred_system_forms_the_same_lcp_when_asked(increment):
    """Deferred: no W or M until lcp_matrix(); W applied through A^-1; the same s, q and M."""
    name, (A, elements, free, structure) = increment
    eager = condense_force_based(A, elements, free, **structure)
    deferred = condense_force_based(A, elements, free, deferred=True, **structure)
    blocks_only = name not in SOLVERS  # FE bodies' larger blocks: formed at once
    assert deferred.deferred is blocks_only and eager.deferred is False
    assert deferred.force_scale == pytest.approx(eager.force_scale, rel=TOLERANCE)
    x = np.random.default_rng(5).standard_normal(2 * elements.friction.size)
    assert _relative(deferred.apply_delassus(x), eager.delassus @ x) <= TOLERANCE
    load = -np.abs(np.random.default_rng(6).standard_normal(len(free)))
    free_gap = elements.gap + eager.G_free @ eager.solve(load)
    assert _relative(deferred.lcp_vector(free_gap), eager.lcp_vector(free_gap)) <= TOLERANCE
    R = np.random.default_rng(7).standard_normal(2 * elements.friction.size)
    assert (
        _relative(
            deferred.displacement(np.zeros(len(free)), R),
            eager.displacement(np.zeros(len(free)), R),
        )
        <= TOLERANCE
    )
    assert _relative(deferred.lcp_matrix(), eager.M.toarray()) <= TOLERANCE
    assert deferred.deferred is False and deferred.delassus is not None


def test_a_warm_basis_is_solved_through_its_own_rows_of_w(increment):
    """solve_basis gives lemke's solution on its basis, and it solves the formed LCP."""
    from dda_fenicsx.condensation import solve_basis
    from dda_fenicsx.lcp import LCPBasis

    name, (A, elements, free, structure) = increment
    system = condense_force_based(A, elements, free, deferred=True, **structure)
    load = -np.abs(np.random.default_rng(4).standard_normal(len(free)))
    q = system.lcp_vector(elements.gap + system.G_free @ system.solve(load))
    atol = system.gap_tolerance(1e-14)
    cold = lemke(condense_force_based(A, elements, free, **structure).M, q)
    solved = solve_basis(system, q, cold.basis, atol)
    if name in SOLVERS:  # FE bodies: formed at once, and left to lemke
        assert solved is None and not system.deferred
        return
    assert solved is not None and system.deferred  # M was not formed
    assert solved.status is LCPStatus.SOLVED and solved.start == "warm: basic rows"
    assert solved.pivots == 0 and solved.error <= solved.tol and solved.row_error <= 1e-12
    M = system.lcp_matrix()
    reference = lemke(M, q, basis=solved.basis, atol=atol)
    assert reference.start == "warm: direct"
    assert _relative(solved.z, reference.z) <= 1e-10
    w = M @ solved.z + q
    assert _relative(solved.w, w) <= 1e-10
    scale = np.abs(M).max() * np.abs(solved.z).max() + np.abs(q).max()
    assert solved.z.min() >= 0.0 and w.min() >= -atol.max() - 1e-12 * scale
    assert abs(np.minimum(solved.z, np.maximum(w, 0.0)) @ np.ones(q.size)) <= 1e-10 * scale
    # a basis that does not solve it is left to lemke: nothing basic under a load that
    # closes pairs (w = q < 0), and every unknown basic (singular)
    assert q.min() < -atol.max()
    assert solve_basis(system, q, LCPBasis(np.zeros(q.size, dtype=bool)), atol) is None
    assert solve_basis(system, q, LCPBasis(np.ones(q.size, dtype=bool)), atol) is None


def test_the_compiled_basis_point_is_its_numpy_form(increment, monkeypatch):
    """A system of a few pairs: the compiled basic point and test give the numpy form's.

    The same z and w to round-off, the same verdicts (a basis that solves the LCP, one
    with nothing basic under a closing load, one with every unknown basic: singular).
    """
    from dda_fenicsx import compiled as switch
    from dda_fenicsx.condensation import solve_basis
    from dda_fenicsx.lcp import LCPBasis

    name, (A, elements, free, structure) = increment
    system = condense_force_based(A, elements, free, deferred=True, **structure)
    if system.dense_delassus is None:  # FE bodies or more than 100 unknowns: not dense
        return
    load = -np.abs(np.random.default_rng(4).standard_normal(len(free)))
    q = system.lcp_vector(elements.gap + system.G_free @ system.solve(load))
    atol = system.gap_tolerance(1e-14)
    bases = [
        lemke(condense_force_based(A, elements, free, **structure).M, q).basis,
        LCPBasis(np.zeros(q.size, dtype=bool)),
        LCPBasis(np.ones(q.size, dtype=bool)),
    ]
    verdicts = {}
    for mode in (True, False):
        monkeypatch.setattr(switch, "USE_NUMBA", mode and switch.HAVE_NUMBA)
        verdicts[mode] = [solve_basis(system, q, basis, atol) for basis in bases]
    compiled, numpy_form = verdicts[True], verdicts[False]
    assert (
        [r is None for r in compiled]
        == [r is None for r in numpy_form]
        == [
            False,
            True,
            True,
        ]
    )
    assert _relative(compiled[0].z, numpy_form[0].z) <= 1e-12
    assert _relative(compiled[0].w, numpy_form[0].w) <= 1e-12
    assert compiled[0].error <= compiled[0].tol and compiled[0].row_error <= 1e-12
    assert np.array_equal(compiled[0].basis.active, bases[0].active)


def test_a_basis_solved_again_on_a_changed_system_solves_its_own_lcp(increment):
    """A basis solved again: on the same system the same point, on a changed one its own.

    A perturbed by 1-10 % changes M: the point solve_basis returns is lemke's direct
    start on that M (the factor of the first system's basic block is none of the
    second's), not the first system's.
    """
    from dda_fenicsx.condensation import solve_basis

    name, (A, elements, free, structure) = increment
    system = condense_force_based(A, elements, free, deferred=True, **structure)
    if name in SOLVERS or system.dense_delassus is not None:
        return  # FE bodies (not deferred) or a few pairs (dense M): another path
    load = -np.abs(np.random.default_rng(4).standard_normal(len(free)))
    atol = system.gap_tolerance(1e-14)
    q = system.lcp_vector(elements.gap + system.G_free @ system.solve(load))
    basis = lemke(condense_force_based(A, elements, free, **structure).M, q).basis
    first = solve_basis(system, q, basis, atol)
    assert first is not None
    again = solve_basis(system, q, basis, atol)  # the same system: the same point
    assert again is not None and _relative(again.z, first.z) <= 1e-12
    rng = np.random.default_rng(9)
    stiffer = A + scipy.sparse.diags_array(A.diagonal() * rng.uniform(0.01, 0.1, A.shape[0]))
    changed = condense_force_based(stiffer, elements, free, deferred=True, **structure)
    q_changed = changed.lcp_vector(elements.gap + changed.G_free @ changed.solve(load))
    solved = solve_basis(changed, q_changed, basis, atol)
    M = changed.lcp_matrix()
    reference = lemke(M, q_changed, basis=basis, atol=atol)
    assert solved is not None and reference.start == "warm: direct"
    assert _relative(solved.z, reference.z) <= 1e-10
    assert _relative(solved.z, first.z) > 1e-4  # another solution than the first system's


def _resting_stack_steps(count: int) -> list:
    """Shi steps of a resting stack of 4 rigid bricks from its static state."""
    layout = dda.geometry.stack(4, width=0.4, height=0.2, mesh_size=0.4)
    model = _model(layout, ["rigid"] * 5)
    model.gravity((0.0, -9.81))
    static = dda.StaticAnalysis(model, verbose=False, search_distance=0.05)
    static.run([1.0])
    run = dda.DynamicAnalysis(
        model, 1e-3, newmark="shi", initial=static.state, verbose=False, search_distance=0.05
    )
    return list(run.steps(count))


def test_a_resting_stack_steps_alike_with_and_without_compiled_kernels(monkeypatch):
    """The sticking bases of a resting stack: the compiled basic point is the numpy one.

    Its warm bases are symmetric (closed, sticking pairs), so the compiled Cholesky of
    the basic block solves them; every step without a pivot, the same motion and forces.
    """
    from dda_fenicsx import compiled as switch

    steps = {}
    for mode in (True, False):
        monkeypatch.setattr(switch, "USE_NUMBA", mode and switch.HAVE_NUMBA)
        steps[mode] = _resting_stack_steps(5)
    for compiled, numpy_form in zip(steps[True], steps[False], strict=True):
        assert compiled.pivots == numpy_form.pivots == 0
        # at rest: displacements of rounding size (1e-17 m), the same to 1e-14 m
        motion = compiled.displacement.x.array - numpy_form.displacement.x.array
        assert np.abs(motion).max() <= 1e-14
        forces = compiled.contacts.normal_force
        assert _relative(forces, numpy_form.contacts.normal_force) <= 1e-10


def test_the_normal_force_lcp_is_deferred_and_solved_on_its_basis_too(increment):
    """Frictionless pairs: the deferred normal-force LCP, solved on its basis as by lemke.

    It forms s W_nn when asked; frictional pairs are refused as by the eager path.
    """
    from dda_fenicsx.condensation import NormalForceCondensedSystem, solve_basis

    name, (A, elements, free, structure) = increment
    count = elements.friction.size
    frictionless = replace(
        elements, friction=np.zeros(count), dilation=np.zeros(count), K_fc=np.zeros(3 * count)
    )
    eager = condense_force_based(A, frictionless, free, normal_only=True, **structure)
    deferred = condense_force_based(
        A, frictionless, free, normal_only=True, deferred=True, **structure
    )
    assert isinstance(deferred, NormalForceCondensedSystem)
    load = -np.abs(np.random.default_rng(8).standard_normal(len(free)))
    q = deferred.lcp_vector(frictionless.gap + deferred.G_free @ deferred.solve(load))
    assert q.size == count
    assert _relative(q, eager.lcp_vector(frictionless.gap + eager.G_free @ eager.solve(load))) <= (
        TOLERANCE
    )
    atol = deferred.gap_tolerance(1e-14)
    cold = lemke(eager.M, q, atol=atol)
    solved = solve_basis(deferred, q, cold.basis, atol)
    if name in SOLVERS:  # FE bodies: formed at once, and left to lemke
        assert solved is None and not deferred.deferred
        return
    assert solved is not None and deferred.deferred
    assert solved.status is LCPStatus.SOLVED and solved.start == "warm: basic rows"
    assert _relative(solved.z, lemke(eager.M, q, basis=solved.basis, atol=atol).z) <= 1e-10
    assert _relative(deferred.lcp_matrix(), eager.M.toarray()) <= TOLERANCE
    w = eager.M @ solved.z + q
    assert w.min() >= -atol.max() - 1e-12 * np.abs(q).max()
    with pytest.raises(ValueError, match="frictionless pairs only"):
        condense_force_based(A, elements, free, normal_only=True, deferred=True, **structure)
