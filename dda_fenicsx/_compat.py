"""Every DOLFINx-version difference, in one place.

dda-fenicsx supports DOLFINx >= 0.10 and is tested with 0.11 (the PyPI wheel
``dolfinx-solver-real``). Code elsewhere in the package calls the helpers
here instead of version-specific DOLFINx API, so a user on 0.10 (conda, apt,
source build) is served by changes in this one module.
"""

from __future__ import annotations

import re
from types import ModuleType

MINIMUM_DOLFINX: tuple[int, int] = (0, 10)
"""Oldest DOLFINx release the package accepts."""

TESTED_DOLFINX: tuple[int, int] = (0, 11)
"""DOLFINx release the test suite runs against."""

_FIX = (
    'Fix: pip users run `pip install "dda-fenicsx[dolfinx]"`, which brings DOLFINx 0.11 '
    "as the PyPI wheel `dolfinx-solver-real` (needs Python >= 3.12); conda users run "
    '`conda install -c conda-forge "fenics-dolfinx>=0.10"` and then `pip install dda-fenicsx` '
    "(which leaves their DOLFINx alone); from a clone, `make test` sets all of this up in .venv. "
    "Distribution packages such as Debian 12's python3-dolfinx (0.5.2) are too old."
)


def parse_version(text: str) -> tuple[int, ...]:
    """Return the leading numeric release of a version string.

    Args:
        text: A version such as ``"0.11.0.post0"`` or ``"0.10.0.dev0"``.

    Returns:
        The integers of the release, e.g. ``(0, 11, 0)``.

    Raises:
        ValueError: If ``text`` does not start with a number.
    """
    match = re.match(r"\s*v?(\d+(?:\.\d+)*)", text)
    if match is None:
        raise ValueError(f"cannot read a version number from {text!r}")
    return tuple(int(part) for part in match.group(1).split("."))


def check_dolfinx_version(version: str | None) -> None:
    """Raise a one-paragraph ImportError unless ``version`` is a supported DOLFINx.

    Args:
        version: ``dolfinx.__version__``, or None if DOLFINx could not be imported.

    Raises:
        ImportError: If DOLFINx is missing, unreadable or older than
            :data:`MINIMUM_DOLFINX`; the message names the version found and the fix.
    """
    minimum = ".".join(map(str, MINIMUM_DOLFINX))
    if version is None:
        raise ImportError(
            f"dda-fenicsx needs DOLFINx >= {minimum}, but no DOLFINx could be imported "
            f"(found: none). {_FIX}"
        )
    try:
        release = parse_version(version)
    except ValueError:
        release = ()
    if release[:2] < MINIMUM_DOLFINX:
        raise ImportError(
            f"dda-fenicsx needs DOLFINx >= {minimum}, but DOLFINx {version} is installed. {_FIX}"
        )


def import_dolfinx() -> ModuleType:
    """Import DOLFINx the way the PyPI wheel needs it, and check its version.

    ``mpi4py`` is imported first: that is how the ``dolfinx-solver-real``
    wheel finds its MPI library.

    Returns:
        The ``dolfinx`` module.

    Raises:
        ImportError: As :func:`check_dolfinx_version`.
    """
    try:
        from mpi4py import MPI  # noqa: F401  (must precede dolfinx)

        import dolfinx
    except ImportError as error:
        try:
            check_dolfinx_version(None)
        except ImportError as explained:
            raise explained from error
        raise  # pragma: no cover
    check_dolfinx_version(getattr(dolfinx, "__version__", "unknown"))
    return dolfinx


def matrix_to_scipy(matrix):
    """Return an assembled ``dolfinx.la.MatrixCSR`` as a SciPy CSR matrix (data shared).

    Args:
        matrix: The result of ``dolfinx.fem.assemble_matrix``.

    Returns:
        ``scipy.sparse.csr_matrix`` of the owned rows.
    """
    return matrix.to_scipy()


def gmsh_io() -> ModuleType:
    """Return DOLFINx's gmsh interface module (``dolfinx.io.gmsh`` since 0.10)."""
    import dolfinx.io

    return dolfinx.io.gmsh


def geometry_dofmap(mesh):
    """Return the (cells x nodes) geometry dofmap of a single-cell-type mesh.

    DOLFINx 0.11 deprecates ``geometry.dofmap`` for ``geometry.dofmaps[0]``; 0.10 has
    only the former.
    """
    geometry = mesh.geometry
    if hasattr(type(geometry), "dofmaps"):
        return geometry.dofmaps[0]
    return geometry.dofmap


def coordinate_degree(mesh) -> int:
    """Return the polynomial degree of the mesh's coordinate element (``cmaps[0]`` in 0.11)."""
    geometry = mesh.geometry
    cmap = geometry.cmaps[0] if hasattr(type(geometry), "cmaps") else geometry.cmap
    return int(cmap.degree)


def assemble_rectangular_matrix(form):
    """Assemble a bilinear form whose test and trial spaces have different block sizes.

    DOLFINx's native (MatrixCSR) Python assembler refuses non-square blocks, so this goes
    through PETSc.

    Args:
        form: A compiled ``dolfinx.fem.Form``.

    Returns:
        ``scipy.sparse.csr_matrix`` of the owned rows.
    """
    import scipy.sparse
    from dolfinx.fem.petsc import assemble_matrix

    matrix = assemble_matrix(form)
    matrix.assemble()
    indptr, indices, values = matrix.getValuesCSR()
    shape = matrix.getSize()
    matrix.destroy()
    return scipy.sparse.csr_matrix((values, indices, indptr), shape=shape)


def gmsh_ufl_domain(gmsh_cell: int, gdim: int):
    """Return the UFL mesh (coordinate element) of a gmsh element type.

    Args:
        gmsh_cell: The gmsh MSH element type, e.g. 2 for 3-node triangles.
        gdim: Geometric dimension.
    """
    from dolfinx import default_real_type

    return gmsh_io().ufl_mesh(gmsh_cell, gdim, dtype=default_real_type)


def gmsh_cell_permutation(domain, num_nodes: int):
    """Return ``p`` with DOLFINx cell nodes ``= gmsh nodes[p]`` for the cells of ``domain``.

    Args:
        domain: The UFL mesh of :func:`gmsh_ufl_domain`.
        num_nodes: Nodes per cell.
    """
    from dolfinx import cpp

    cell_type = cpp.mesh.to_type(str(domain.ufl_cell()))
    return gmsh_io().cell_perm_array(cell_type, num_nodes)
