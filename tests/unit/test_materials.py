"""Elastic material: admissible constants and the plane-strain / plane-stress laws."""

import math
import warnings

import numpy as np
import pytest

from dda_fenicsx.materials import Elastic, Joint, MohrCoulomb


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


@pytest.mark.parametrize(
    "make, fragment, degrees",
    [
        (lambda: Joint(friction_angle=math.radians(30.0)), "Joint friction_angle = 0.523599", 30),
        (
            lambda: Joint(friction_angle=30.0, dilation_angle=math.radians(5.0)),
            "Joint dilation_angle = 0.0872665",
            5,
        ),
        (
            lambda: MohrCoulomb(E=1e8, nu=0.3, cohesion=1e4, friction_angle=math.radians(20.0)),
            "MohrCoulomb friction_angle = 0.349066",
            20,
        ),
    ],
    ids=["joint friction", "joint dilation", "Mohr-Coulomb friction"],
)
def test_an_angle_in_radians_by_mistake_warns_once(make, fragment, degrees):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        make()
    assert len(caught) == 1
    assert caught[0].category is UserWarning
    message = str(caught[0].message)
    assert message.startswith(fragment + ":")
    assert f"angles are in degrees: did you mean {degrees:.1f}?" in message
    assert caught[0].filename == __file__  # it points at the line that made the joint


@pytest.mark.parametrize("angle", [0.0, 1.6, 30.0, 89.0])
def test_angles_in_degrees_do_not_warn(angle):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Joint(friction_angle=angle, dilation_angle=angle)
        MohrCoulomb(E=1e8, nu=0.3, cohesion=1e4, friction_angle=angle)
