"""Write the example meshes of ``meshes/`` with the :mod:`dda_fenicsx.geometry` helpers.

Run from a clone (with the package installed, or ``PYTHONPATH=.``)::

    python meshes/make_meshes.py            # writes into meshes/
    python meshes/make_meshes.py --out DIR  # writes into DIR

Each file is a gmsh MSH 4.1 mesh of P1 triangles with one physical surface
per body and physical curves ``"<body>_<side>"``; ``meshes/README.md``
lists the names. The script prints one line per file: name, bodies, cells,
size.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx, which dda_fenicsx imports)

import gmsh

from dda_fenicsx import geometry

HERE = Path(__file__).resolve().parent

EXAMPLES: dict[str, Callable[[], geometry.Layout]] = {
    # 1 x 0.5 block centred on a 3 x 1 base; same nodes on both sides of y = 0.
    "block_on_base_conforming.msh": lambda: geometry.block_on_base(
        block_width=1.0,
        block_height=0.5,
        base_width=3.0,
        base_height=1.0,
        mesh_size=0.1,
        conforming=True,
    ),
    # The same layout, the block meshed 0.62 times finer: non-matching nodes.
    "block_on_base_nonmatching.msh": lambda: geometry.block_on_base(
        block_width=1.0,
        block_height=0.5,
        base_width=3.0,
        base_height=1.0,
        mesh_size=0.1,
        conforming=False,
    ),
    # Three 1 x 0.5 blocks stacked on a 3 x 0.5 base, conforming.
    "stack_3.msh": lambda: geometry.stack(3, width=1.0, height=0.5, mesh_size=0.1),
    # Three rows of running-bond 0.4 x 0.2 bricks (3, 4 with two halves, 3) on a base.
    "brick_wall_small.msh": lambda: geometry.brick_wall(
        3, 3, brick_width=0.4, brick_height=0.2, mesh_size=0.05
    ),
    # Hertz: half disk R = 1 on an 8 x 4 block, refined to 0.02 within 0.3 of (0, 0).
    "cylinder_on_block.msh": lambda: geometry.cylinder_on_block(
        radius=1.0,
        block_width=8.0,
        block_height=4.0,
        mesh_size=0.5,
        contact_mesh_size=0.02,
        contact_zone=0.3,
        half=True,
    ),
}


def write_examples(directory: Path = HERE) -> list[Path]:
    """Build every example layout and write it as a ``.msh`` file.

    Args:
        directory: Output directory (created if missing).

    Returns:
        The paths written, in the order of :data:`EXAMPLES`.
    """
    paths = []
    for filename, build in EXAMPLES.items():
        layout = build()
        n_cells = sum(len(tags) for tags in gmsh.model.mesh.getElements(2)[1])
        path = layout.write(Path(directory) / filename)
        print(
            f"{filename:32s} bodies={len(layout.bodies):2d} triangles={n_cells:5d} "
            f"size={path.stat().st_size / 1024:6.1f} kB"
        )
        paths.append(path)
    gmsh.finalize()
    return paths


def main() -> None:
    """Parse the command line and write the examples."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="output directory")
    write_examples(parser.parse_args().out)


if __name__ == "__main__":
    main()
