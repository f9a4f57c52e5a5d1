"""The sparse factorization of A and its PETSc options (docs/method.md, section 5)."""

import numpy as np
import pytest
import scipy.sparse
from conftest import HEIGHT, WIDTH

import dda_fenicsx as dda
from dda_fenicsx.condensation import (
    SCIPY_SUPERLU,
    SparseCholesky,
    available_solver_types,
    condense,
)
from dda_fenicsx.contact import BoundaryTopology, contact_force_elements, search_pairs

PETSc = pytest.importorskip("petsc4py.PETSc")

DEFAULT = "mumps" if "mumps" in available_solver_types() else SCIPY_SUPERLU
SUPERLU = "superlu" if PETSc.Sys.hasExternalPackage("superlu") else SCIPY_SUPERLU
SUPERLU_DIST = {"pc_type": "lu", "pc_factor_mat_solver_type": "superlu_dist"}
needs_superlu_dist = pytest.mark.skipif(
    "superlu_dist" not in available_solver_types(), reason="this PETSc has no SuperLU_DIST"
)


@pytest.fixture(scope="module")
def laplacian() -> scipy.sparse.csr_matrix:
    """The 5-point Laplacian of a 20 x 20 grid, shifted: sparse SPD, cond ~ 200."""
    n = 20
    line = scipy.sparse.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    eye = scipy.sparse.identity(n)
    grid = scipy.sparse.kron(line, eye) + scipy.sparse.kron(eye, line)
    return (grid + 0.1 * scipy.sparse.identity(n * n)).tocsr()


def _assert_solves(factor: SparseCholesky, A: scipy.sparse.csr_matrix) -> None:
    """A^{-1} b is right to round-off, for columns and for a vector."""
    B = np.random.default_rng(7).standard_normal((A.shape[0], 3))
    X = factor.solve(B)
    assert np.abs(A @ X - B).max() <= 1e-12 * np.abs(A).max() * np.abs(X).max()
    np.testing.assert_allclose(factor.solve(B[:, 1]), X[:, 1], rtol=0, atol=1e-14 * np.abs(X).max())


@pytest.mark.parametrize(
    ("petsc_options", "solver_type"),
    [
        (None, DEFAULT),
        ({"pc_factor_mat_solver_type": "superlu"}, SUPERLU),
        pytest.param(SUPERLU_DIST, "superlu_dist", marks=needs_superlu_dist),
    ],
)
def test_factorization_solves_with_the_chosen_solver(laplacian, petsc_options, solver_type):
    factor = SparseCholesky(laplacian, petsc_options=petsc_options)
    _assert_solves(factor, laplacian)
    assert factor.solver_type == solver_type
    assert factor.backend == solver_type.removesuffix(" (scipy)")


@needs_superlu_dist
def test_options_prefix_isolates_the_options(laplacian):
    """Options in the database apply under their prefix only, and the caller's are removed."""
    database = PETSc.Options()
    database["dda_test_chosen_pc_type"] = "lu"
    database["dda_test_chosen_pc_factor_mat_solver_type"] = "superlu_dist"
    try:
        chosen = SparseCholesky(laplacian, petsc_options_prefix="dda_test_chosen_")
        other = SparseCholesky(laplacian, petsc_options_prefix="dda_test_other_")
        unprefixed = SparseCholesky(laplacian)
    finally:
        database.delValue("dda_test_chosen_pc_type")
        database.delValue("dda_test_chosen_pc_factor_mat_solver_type")
    assert (chosen.solver_type, chosen.factor_type) == ("superlu_dist", "lu")
    assert other.solver_type == unprefixed.solver_type == DEFAULT
    given = SparseCholesky(
        laplacian, petsc_options=SUPERLU_DIST, petsc_options_prefix="dda_test_given_"
    )
    assert given.solver_type == "superlu_dist"
    assert not database.hasName("dda_test_given_pc_factor_mat_solver_type")
    again = SparseCholesky(laplacian, petsc_options_prefix="dda_test_given_")
    assert again.solver_type == DEFAULT


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"petsc_options": {"pc_factor_mat_solver_type": "no_such_solver"}}, "available: "),
        ({"petsc_options": {"pc_type": "ilu"}}, "pc_type must be"),
        ({"petsc_options": {"ksp_type": "cg"}}, "ksp_type must be"),
        ({"petsc_options_prefix": ""}, "must not be empty"),
        ({"backend": "superlu", "petsc_options": {}}, "either backend or petsc_options"),
    ],
)
def test_bad_options_raise_value_error(laplacian, arguments, message):
    with pytest.raises(ValueError, match=message):
        SparseCholesky(laplacian, **arguments)


def test_bad_solver_type_names_the_available_ones(laplacian):
    with pytest.raises(ValueError) as error:
        SparseCholesky(laplacian, petsc_options={"pc_factor_mat_solver_type": "no_such_solver"})
    assert all(name in str(error.value) for name in available_solver_types())


@pytest.fixture(scope="module")
def block_increment():
    """A, the contact elements and the free dofs of a block on a base.

    The pseudo-mass E / area on both bodies keeps cond(A) small, so that the solvers
    agree to round-off (their differences are of order eps cond(A)).
    """
    import ufl
    from dolfinx import fem

    rock = dda.Elastic(E=1.0e9, nu=0.25, density=2600.0)
    model = dda.geometry.block_on_base(
        block_width=WIDTH, block_height=HEIGHT, mesh_size=0.1
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    u, v = ufl.TrialFunction(model.function_space), ufl.TestFunction(model.function_space)
    inertia = rock.E / (WIDTH * HEIGHT) * ufl.inner(u, v)
    form = sum(
        dda.elements.stiffness_form(u, v, rock, model.measure(name)) + inertia * model.measure(name)
        for name in model.bodies
    )
    A = dda._compat.matrix_to_scipy(fem.assemble_matrix(fem.form(form))).tocsr()
    pairs = search_pairs(model, BoundaryTopology.build(model), 0.05)
    free = dda.StaticAnalysis(model, verbose=False).free
    return A, contact_force_elements(pairs, A.shape[0]), free


def _condensed_lcp(block_increment, **options):
    """The LCP (M, q) of eq. (18) for a fixed load, and the solver that factorized A."""
    A, elements, free = block_increment
    system = condense(A, elements, free, **options)
    load = np.random.default_rng(1).standard_normal(len(free))
    free_gap = elements.gap + system.G_free @ system.solve(load)
    return system.M, system.lcp_vector(free_gap), system.solver_type


@pytest.mark.parametrize(
    ("petsc_options", "solver_type"),
    [
        ({"pc_factor_mat_solver_type": "superlu"}, SUPERLU),
        pytest.param(SUPERLU_DIST, "superlu_dist", marks=needs_superlu_dist),
    ],
)
def test_condense_gives_the_same_lcp_with_any_solver(block_increment, petsc_options, solver_type):
    M, q, default = _condensed_lcp(block_increment)
    M_other, q_other, chosen = _condensed_lcp(
        block_increment, petsc_options=petsc_options, petsc_options_prefix="dda_test_condense_"
    )
    assert (default, chosen) == (DEFAULT, solver_type)
    assert M.shape[0] > 0
    assert np.abs(M_other - M).max() <= 1e-12 * np.abs(M).max()
    assert np.abs(q_other - q).max() <= 1e-12 * np.abs(q).max()
