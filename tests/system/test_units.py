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


def test_an_input_range_across_a_converted_connection_is_checked_in_the_sources_unit():
    """Source in m declared [0, 0.01], input in mm declared [0, 5], dst = 1000 src: the input's range is
    [0, 0.005] m, narrower than the source's, so it is checked; with the input's range [0, 20] mm = [0, 0.02] m
    the source stays inside and nothing is checked. 5 / 1000 is one rounding (half an ulp): equality to 1e-18."""
    from orchestrator.engine.transfer import _narrower_range
    from orchestrator.system.wiring import Link

    src = SimpleNamespace(name="P", unit="m", min=0.0, max=0.01)

    def link(hi_mm):
        dst = SimpleNamespace(name="P", unit="mm", min=0.0, max=hi_mm)
        return Link("scenario", src, "plant", dst, "Real", 1000.0, 0.0)

    lo, hi = _narrower_range(link(5.0))
    assert lo == 0.0 and abs(hi - 0.005) <= 1e-18
    assert _narrower_range(link(20.0)) is None
    # a conversion that turns the scale round (dst = -src) keeps lo <= hi
    dst = SimpleNamespace(name="x", unit="", min=-1.0, max=2.0)
    assert _narrower_range(Link("a", SimpleNamespace(name="y", unit="", min=None, max=None), "b", dst, "Real", -1.0,
                                0.0)) == (-2.0, 1.0)
