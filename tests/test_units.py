"""Unit expressions and SSP unit conversion (orchestrator/system/units.py) against closed forms.

The numbers: 1 rad = 180/pi deg, 1 rad/s = 30/pi rpm (60 s per minute, 2 pi rad per revolution),
1 m = 1000 mm, T[K] = T[degC] + 273.15; every unit the project's FMUs declare
(sftc_fmu/units.py) must parse to its declared base-unit exponents with factor 1, and each of
its display units must convert with the display factor written there.
"""
import math
from types import SimpleNamespace

import pytest

from orchestrator.system.units import BASE, IncompatibleUnits, conversion, parse_unit, resolve
from sftc_fmu.units import UNITS


@pytest.mark.parametrize("name", sorted(UNITS))
def test_every_project_unit_parses_to_its_declared_base_units(name):
    exps, displays = UNITS[name]
    info = parse_unit(name)
    assert info.exponents == tuple(exps.get(b, 0) for b in BASE)
    assert (info.factor, info.offset) == (1.0, 0.0)
    for display, (factor, offset) in displays.items():
        scale, off = conversion(name, None, display, None)
        # FMI display units: display = factor * value + offset; the product of two or three rounded factors
        # (prefix, symbol, exponent) agrees with the written factor to a few ulp
        assert scale == pytest.approx(factor, rel=4e-16) and off == offset


def test_closed_form_conversions():
    assert conversion("rad", None, "deg", None) == pytest.approx((180.0 / math.pi, 0.0), rel=1e-15)
    assert conversion("rad/s", None, "rpm", None) == pytest.approx((30.0 / math.pi, 0.0), rel=1e-15)
    assert conversion("m", None, "mm", None) == pytest.approx((1000.0, 0.0), rel=1e-15)
    assert conversion("degC", None, "K", None) == (1.0, 273.15)
    assert conversion("N.m", None, "J", None) == (1.0, 0.0)  # one quantity, one factor: no conversion


def test_incompatible_units_name_both_dimensions():
    with pytest.raises(IncompatibleUnits, match=r"'m' is m and 'N\.m' is kg\.m2\.s-2 in SI base units"):
        conversion("m", None, "N.m", None)
    with pytest.raises(IncompatibleUnits, match=r"unit 'furlong' is neither defined"):
        conversion("furlong", None, "m", None)


def test_an_fmus_unit_definitions_take_precedence_over_the_expression():
    """FMI 2.0 BaseUnit: base = factor * value + offset; an FMU may define any name."""
    base = SimpleNamespace(kg=0, m=0, s=0, A=0, K=0, mol=0, cd=0, rad=1, factor=math.pi / 180.0, offset=0.0)
    md = SimpleNamespace(unitDefinitions=[SimpleNamespace(name="degree", baseUnit=base)])
    assert resolve("degree", md).factor == math.pi / 180.0
    assert resolve("degree", None) is None
    scale, offset = conversion("degree", md, "rad", None)
    assert (scale, offset) == (math.pi / 180.0, 0.0)
