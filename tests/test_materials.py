"""Elastic material: admissible constants and the plane-strain / plane-stress laws."""

import math

import numpy as np
import pytest

from dda_fenicsx.materials import Elastic


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"E": 0.0, "nu": 0.3}, "E must be > 0"),
        ({"E": -1e9, "nu": 0.3}, "E must be > 0"),
        ({"E": 1e9, "nu": 0.5}, "plane-strain"),
        ({"E": 1e9, "nu": 0.7, "plane": "stress"}, "<= 0.5"),
        ({"E": 1e9, "nu": -1.0}, "> -1"),
        ({"E": math.nan, "nu": 0.3}, "finite"),
        ({"E": 1e9, "nu": 0.3, "density": -1.0}, "density"),
        ({"E": 1e9, "nu": 0.3, "plane": "axisymmetric"}, "plane must be"),
        ({"E": "stiff", "nu": 0.3}, "must be a number"),
    ],
)
def test_invalid_constants_are_named(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Elastic(**kwargs)


def test_plane_strain_matrix_inverts_to_compliance():
    material = Elastic(E=2.0e9, nu=0.3)
    D = material.matrix()
    # Plane strain: eps = (1+nu)/E [[1-nu, -nu, 0], [-nu, 1-nu, 0], [0, 0, 2]] sigma
    E, nu = 2.0e9, 0.3
    compliance = (1 + nu) / E * np.array([[1 - nu, -nu, 0], [-nu, 1 - nu, 0], [0, 0, 2]])
    np.testing.assert_allclose(D @ compliance, np.eye(3), atol=1e-12)


def test_plane_stress_matrix_inverts_to_compliance():
    E, nu = 2.0e9, 0.3
    D = Elastic(E=E, nu=nu, plane="stress").matrix()
    compliance = np.array([[1, -nu, 0], [-nu, 1, 0], [0, 0, 2 * (1 + nu)]]) / E
    np.testing.assert_allclose(D @ compliance, np.eye(3), atol=1e-12)
