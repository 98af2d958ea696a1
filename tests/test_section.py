"""Material, section and beam properties: closed-form section constants and named errors for
non-physical input."""

from __future__ import annotations

import math

import pytest

from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import NonPhysicalError


def test_rectangle_constants() -> None:
    s = Section.rect(0.05, 0.01)
    assert s.A == pytest.approx(5e-4, rel=1e-15)
    assert s.Iz == pytest.approx(0.05 * 0.01**3 / 12, rel=1e-15)  # weak axis: through H
    assert s.Iy == pytest.approx(0.01 * 0.05**3 / 12, rel=1e-15)
    # Roark: a b^3 (1/3 - 0.21 (b/a)(1 - (b/a)^4/12)), a = 0.05, b = 0.01
    assert s.J == pytest.approx(0.05 * 1e-6 * (1 / 3 - 0.21 * 0.2 * (1 - 0.2**4 / 12)), rel=1e-12)


def test_circle_and_tube() -> None:
    c = Section.circle(0.02)
    assert c.Iz == pytest.approx(math.pi * 0.02**4 / 64) and c.J == pytest.approx(2 * c.Iz)
    t = Section.tube(0.02, 0.016)
    assert t.A == pytest.approx(math.pi * (0.02**2 - 0.016**2) / 4)
    assert Section.parse("tube:0.02x0.016") == t
    assert Section.parse("rect:0.05x0.01") == Section.rect(0.05, 0.01)


def test_beam_from_material() -> None:
    p = BeamProperties.from_material(0.45, Material(E=71e9, rho=2700.0, G=26.7e9),
                                     Section.rect(0.05, 0.01))
    assert p.EIz == pytest.approx(71e9 * 0.05 * 0.01**3 / 12)
    assert p.mass == pytest.approx(2700 * 5e-4 * 0.45)
    assert p.weak_plane() == "v" and p.EI_weak == p.EIz
    stiff = p.scaled(1e6)
    assert stiff.EIz == pytest.approx(1e6 * p.EIz) and stiff.rhoA == p.rhoA


@pytest.mark.parametrize("make", [
    lambda: Material(E=-1.0, rho=2700.0),
    lambda: Material(E=71e9, rho=0.0),
    lambda: Material(E=71e9, rho=2700.0, nu=0.7),
    lambda: Section.rect(0.0, 0.01),
    lambda: Section.circle(-0.01),
    lambda: Section.tube(0.01, 0.02),
    lambda: Section(A=-1e-4, Iy=1e-8, Iz=1e-8, J=1e-8),
    lambda: Section.parse("square:0.01"),
    lambda: BeamProperties(length=0.0, EIz=1.0, rhoA=1.0),
    lambda: BeamProperties(length=1.0, EIz=float("nan"), rhoA=1.0),
    lambda: BeamProperties(length=1.0, EIz=1.0, rhoA=-2.0),
    lambda: BeamProperties.planar(1.0, 1.0, 1.0).bending("w"),
], ids=["E", "rho", "nu", "rect", "circle", "tube", "area", "parse", "length", "EI_nan",
        "rhoA", "no_w_plane"])
def test_non_physical_input_raises_named_error(make) -> None:  # noqa: ANN001
    with pytest.raises(NonPhysicalError) as info:
        make()
    assert "expected" in str(info.value) and "got" in str(info.value)
