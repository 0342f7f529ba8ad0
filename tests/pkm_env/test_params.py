import dataclasses

import numpy as np
import pytest

from pkm_env import InvalidInputError, Robot, RobotParams


def test_prototype_values_match_spec():
    p = RobotParams()
    assert (p.h, p.a, p.l2, p.l3) == (0.0597, 0.2598, 0.191, 0.232)
    assert p.zeta_max == 0.30 and p.effort_limits == (0.9, 0.9, 0.9, 500.0, 500.0, 500.0)
    assert p.speed_limits[3:] == (0.17,) * 3 and p.drive_mass_zeta == 430.0
    # the guides form an equilateral triangle of side 900 mm tangent to the circle of radius a
    assert 2 * np.sqrt(3) * p.a == pytest.approx(0.9, abs=1e-4)
    assert RobotParams.prototype() == p and Robot().params == p


def test_links_only_has_no_drive_inertia():
    p = RobotParams.links_only()
    assert p.drive_mass_zeta == 0.0 and p.drive_inertia_theta == 0.0 and p.l2 == RobotParams().l2


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RobotParams().h = 1.0


@pytest.mark.parametrize("field,value", [("l2", -0.1), ("h", 0.0), ("m3", float("nan")), ("zeta_max", -1),
                                         ("drive_mass_zeta", -1.0), ("s2", 0.5)])
def test_invalid_scalar_names_the_field(field, value):
    with pytest.raises(InvalidInputError, match=field):
        RobotParams(**{field: value})


@pytest.mark.parametrize("field,value", [("effort_limits", (1.0,) * 5), ("effort_limits", (0.0,) * 6),
                                         ("sigma", (1, 0, 1)), ("speed_limits", (1.0, 1, 1, 1, 1, -1))])
def test_invalid_tuple_names_the_field(field, value):
    with pytest.raises(InvalidInputError, match=field):
        RobotParams(**{field: value})


def test_unknown_preset_lists_valid_ones():
    with pytest.raises(InvalidInputError, match="links_only"):
        RobotParams.preset("nope")
    assert Robot("links_only").params == RobotParams.links_only()
