"""Per-step cost of the generalized-coordinate map T and of the block operators.

For the block systems of ``bench_blocks.py`` (``stack10``, ``wall100``, ``wall1000``,
``ddawall1000``, ``wall10000``) it times, on the model's geometry with one BLAS thread,
the median over ``--repeats`` runs of:

1. the map's per-step work, old (a previous ``generalized.py``, given with ``--old``, e.g.
   ``git show HEAD:dda_fenicsx/generalized.py > /tmp/old_generalized.py``) against the
   current :class:`~dda_fenicsx.generalized.GeneralizedCoordinates`: ``update()``, then
   ``reduce`` of K and M, ``reduce_vector`` of the internal force and the loads,
   ``reduce_columns`` of G and ``reduce_rows`` of C_R, ``distribute``, ``motion`` and two
   ``expand`` (G and C_R are synthetic contact operators of 4 pairs per block, each row
   on 6 nodal dofs of a block, the shape of :func:`dda_fenicsx.contact.contact_force_elements`);
2. the bodies' operators: the UFL path (assemble K and f_int with DOLFINx, reduce K, M and
   f_int by T) against :class:`~dda_fenicsx.block_operators.BlockOperators` (stiffness, mass
   and internal force in closed form).

Usage::

    python benchmarks/bench_block_operators.py --old /tmp/old_generalized.py
        [--cases stack10 wall100 wall1000 ddawall1000 wall10000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import operator
import statistics
import sys
import time
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
import scipy.sparse
import ufl
from dolfinx import fem
from threadpoolctl import threadpool_limits

from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.block_operators import BlockOperators
from dda_fenicsx.elements import mass_form, stiffness_form, strain
from dda_fenicsx.generalized import GeneralizedCoordinates

sys.path.insert(0, str(Path(__file__).parent))
from bench_blocks import CASES, build_model  # noqa: E402


def load_old(path: str):
    """The GeneralizedCoordinates class of another version of generalized.py."""
    spec = importlib.util.spec_from_file_location("old_generalized", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["old_generalized"] = module
    spec.loader.exec_module(module)
    return module.GeneralizedCoordinates


def median_ms(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def synthetic_contacts(generalized, rng) -> tuple[scipy.sparse.csr_matrix, scipy.sparse.csr_matrix]:
    """G (2 pairs x nodal) and C_R (nodal x 2 pairs) of 4 pairs per reduced body."""
    rows, columns = [], []
    pair = 0
    for body in generalized.reduced:
        for _ in range(4):
            nodes = rng.choice(body.blocks, size=min(3, len(body.blocks)), replace=False)
            dofs = np.column_stack([2 * nodes, 2 * nodes + 1]).ravel()
            for row in (2 * pair, 2 * pair + 1):
                rows.append(np.full(len(dofs), row))
                columns.append(dofs)
            pair += 1
    rows_, columns_ = np.concatenate(rows), np.concatenate(columns)
    G = scipy.sparse.csr_matrix(
        (rng.standard_normal(len(rows_)), (rows_, columns_)),
        shape=(2 * pair, generalized.num_nodal),
    )
    return G, G.T.tocsr()


def run_case(name: str, old_class, repeats: int) -> dict[str, float]:
    start = time.perf_counter()
    model = build_model(CASES[name])
    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    bodies = list(model.bodies.values())
    total = functools.partial(functools.reduce, operator.add)
    by_material: dict[int, tuple] = {}
    for body in bodies:
        by_material.setdefault(id(body.material), (body.material, []))[1].append(body.tag)
    measure = model.measure()
    stiffness = fem.form(
        total(stiffness_form(u, v, m, measure(tuple(t))) for m, t in by_material.values())
    )
    M = matrix_to_scipy(
        fem.assemble_matrix(
            fem.form(total(mass_form(u, v, m, measure(tuple(t))) for m, t in by_material.values()))
        )
    ).tocsr()
    stress = fem.Function(fem.functionspace(model.mesh, ("DG", 0, (2, 2))))
    rng = np.random.default_rng(0)
    stress.x.array[:] = rng.standard_normal(len(stress.x.array))
    internal = fem.form(ufl.inner(stress, strain(v)) * measure)
    new = GeneralizedCoordinates(model, V)
    old = old_class(model, V) if old_class is not None else None
    blocks = BlockOperators(model, new)
    G, C_R = synthetic_contacts(new, rng)
    K = matrix_to_scipy(fem.assemble_matrix(stiffness)).tocsr()
    f = fem.assemble_vector(internal).array.copy()
    loads = rng.standard_normal(new.num_nodal)
    q = 1e-3 * rng.standard_normal(new.num)
    setup = time.perf_counter() - start

    def map_step(generalized) -> None:
        generalized.update()
        generalized.reduce(K)
        generalized.reduce(M)
        generalized.reduce_vector(f)
        generalized.reduce_vector(loads)
        generalized.reduce_columns(G)
        generalized.reduce_rows(C_R)
        generalized.distribute(q)
        generalized.motion(q)
        generalized.expand(q)
        generalized.expand(q)

    def ufl_operators() -> None:
        new.reduce(matrix_to_scipy(fem.assemble_matrix(stiffness)).tocsr())
        new.reduce(M)
        new.reduce_vector(fem.assemble_vector(internal).array)

    def closed_operators() -> None:
        blocks.stiffness()
        blocks.mass()
        blocks.internal(stress)

    row = {
        "blocks": len(new.reduced),
        "dofs": new.num_nodal,
        "setup": setup,
        "new_map": median_ms(lambda: map_step(new), repeats),
        "ufl": median_ms(ufl_operators, repeats),
        "closed": median_ms(closed_operators, repeats),
    }
    row["old_map"] = median_ms(lambda: map_step(old), repeats) if old is not None else np.nan
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", default=["stack10", "wall100", "wall1000"])
    parser.add_argument("--old", help="path of the old generalized.py (old column)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    old_class = load_old(args.old) if args.old else None
    header = (
        f"{'case':<12}{'blocks':>7}{'nodal':>8}{'setup s':>9}{'old map':>10}{'new map':>10}"
        f"{'x':>7}{'UFL ops':>10}{'closed':>9}{'x':>7}"
    )
    print("ms per step (median); map = update + reductions + distribute/motion/expand")
    print(header)
    with threadpool_limits(1):
        for name in args.cases:
            r = run_case(name, old_class, args.repeats)
            print(
                f"{name:<12}{r['blocks']:>7}{r['dofs']:>8}{r['setup']:>9.1f}{r['old_map']:>10.2f}"
                f"{r['new_map']:>10.2f}{r['old_map'] / r['new_map']:>7.1f}{r['ufl']:>10.2f}"
                f"{r['closed']:>9.2f}{r['ufl'] / r['closed']:>7.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
