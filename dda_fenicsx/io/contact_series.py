"""The contact pairs of every increment as a ParaView collection of point clouds.

Each increment is one point cloud (``.vtp``) carrying the pair fields (forces, stresses,
state, slip, opening) and, as field data, the increment number, the load factor, the time
and the time value; the collection (``.pvd``) lists them with their time values. Both are
written atomically (a temporary file, then :func:`os.replace`), so a run killed at any
moment (even by SIGKILL) leaves every finished increment readable and the collection either
the previous one or the new one, never a truncated file.
"""

from __future__ import annotations

import base64
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from dda_fenicsx.results import ContactResults

__all__ = ["ContactPointSeries", "point_cloud_xml"]

_POINT_FIELDS = (
    "normal",
    "normal_force",
    "shear_force",
    "normal_stress",
    "shear_stress",
    "state",
    "slip",
    "accumulated_slip",
    "opening",
)

_VTK_TYPES = {
    np.dtype(np.float64): "Float64",
    np.dtype(np.int64): "Int64",
    np.dtype(np.int32): "Int32",
}


def _data_array(name: str, values: npt.NDArray, indent: str) -> str:
    """A VTK XML ``DataArray``, inline binary: base64 of a UInt64 byte count and the data."""
    values = np.ascontiguousarray(values)
    components = values.shape[1] if values.ndim == 2 else 1
    payload = (
        np.array([values.nbytes], dtype="<u8").tobytes()
        + values.astype(values.dtype.newbyteorder("<")).tobytes()
    )
    return (
        f'{indent}<DataArray type="{_VTK_TYPES[values.dtype]}" Name="{name}" '
        f'NumberOfComponents="{components}" NumberOfTuples="{len(values)}" format="binary">'
        f"{base64.b64encode(payload).decode()}</DataArray>"
    )


def point_cloud_xml(
    points: npt.NDArray[np.float64],
    point_data: dict[str, npt.NDArray],
    field_data: dict[str, npt.NDArray],
) -> str:
    """A VTK XML PolyData file (``.vtp``) of points, one vertex cell per point.

    Written directly (no VTK objects), so that a step costs little; the arrays are inline
    binary (base64), which keeps NaN and every bit of the values.

    Args:
        points: (P, 3) point coordinates.
        point_data: Arrays (P,) or (P, k) by name (float64, int64 or int32).
        field_data: Arrays (1,) by name, attached to the whole cloud.

    Returns:
        The file's text.
    """
    count = len(points)
    vertices = np.arange(count, dtype=np.int64)
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "  <PolyData>",
        "    <FieldData>",
        *(_data_array(name, values, "      ") for name, values in field_data.items()),
        "    </FieldData>",
        f'    <Piece NumberOfPoints="{count}" NumberOfVerts="{count}" NumberOfLines="0" '
        'NumberOfStrips="0" NumberOfPolys="0">',
        "      <PointData>",
        *(_data_array(name, values, "        ") for name, values in point_data.items()),
        "      </PointData>",
        "      <Points>",
        _data_array("Points", np.asarray(points, dtype=np.float64), "        "),
        "      </Points>",
        "      <Verts>",
        _data_array("connectivity", vertices, "        "),
        _data_array("offsets", vertices + 1, "        "),
        "      </Verts>",
        "    </Piece>",
        "  </PolyData>",
        "</VTKFile>",
        "",
    ]
    return "\n".join(lines)


class ContactPointSeries:
    """Write ``<stem>_contacts.pvd`` and one ``<stem>_contacts/NNNNNN.vtp`` per increment.

    The cost of a step does not grow with the run's length but for the collection's text
    (about 70 bytes per increment written), which is rewritten whole at each step so that
    it is always a complete XML file.

    Args:
        stem: Output stem; the files are ``<stem>_contacts.pvd`` and ``<stem>_contacts/``.

    Attributes:
        collection: The ``.pvd`` file.
        directory: The folder of the point clouds.
    """

    def __init__(self, stem: str | Path) -> None:
        stem = Path(stem)
        self.directory = stem.parent / f"{stem.name}_contacts"
        self.directory.mkdir(parents=True, exist_ok=True)
        self.collection = stem.parent / f"{stem.name}_contacts.pvd"
        self._lines: list[str] = []

    def write(
        self,
        contacts: ContactResults,
        *,
        increment: int,
        load_factor: float,
        time: float | None,
        time_value: float,
    ) -> Path:
        """Write the pairs of one increment and add them to the collection.

        Args:
            contacts: The increment's pairs.
            increment: Increment number (names the file; field data ``increment``).
            load_factor: Load factor reached (field data ``load_factor``).
            time: Simulated time (field data ``time``, NaN in statics).
            time_value: The time value of the collection entry (field data ``time_value``).

        Returns:
            The point cloud written.
        """
        count = len(contacts)
        points = np.zeros((count, 3))
        points[:, :2] = contacts.position
        point_data: dict[str, npt.NDArray] = {}
        if count:  # a model without pairs writes no point fields
            normal = np.zeros((count, 3))
            normal[:, :2] = contacts.normal
            for name in _POINT_FIELDS:
                values = normal if name == "normal" else getattr(contacts, name)
                dtype = np.int32 if name == "state" else np.float64
                point_data[name] = np.asarray(values, dtype=dtype)
        field_data = {
            "increment": np.array([increment], dtype=np.int64),
            "load_factor": np.array([float(load_factor)]),
            "time": np.array([np.nan if time is None else float(time)]),
            "time_value": np.array([float(time_value)]),
        }
        text = point_cloud_xml(points, point_data, field_data)
        name = f"{increment:06d}.vtp"
        path = self.directory / name
        temporary = self.directory / f".{increment:06d}.partial.vtp"
        temporary.write_text(text)
        os.replace(temporary, path)
        self._lines.append(
            f'    <DataSet timestep="{float(time_value)!r}" part="0" '
            f'file="{self.directory.name}/{name}"/>'
        )
        self._write_collection()
        return path

    def _write_collection(self) -> None:
        """Replace the collection by one listing every point cloud written (atomically)."""
        text = "\n".join(
            [
                '<?xml version="1.0"?>',
                '<VTKFile type="Collection" version="0.1">',
                "  <Collection>",
                *self._lines,
                "  </Collection>",
                "</VTKFile>",
                "",
            ]
        )
        temporary = self.collection.with_suffix(".pvd.partial")
        temporary.write_text(text)
        os.replace(temporary, self.collection)
