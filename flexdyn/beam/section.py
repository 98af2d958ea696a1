"""Beam material, cross-section and the derived sectional properties.

Conventions (docs/architecture.md): the beam axis is the local x axis, x in [0, L]. Bending in
the local x-y plane has transverse displacement ``v`` (along local y) and stiffness ``EIz``
(second moment ``Iz`` about local z); bending in the x-z plane has displacement ``w`` and
stiffness ``EIy``. Twist about x is ``phi`` with stiffness ``GJ`` and polar mass moment per unit
length ``rhoIp``. A rectangle ``rect(B, H)`` has width B along local z and height H along local y,
so ``Iz = B H^3 / 12`` (bending through the height) and ``Iy = H B^3 / 12``.

Source: standard strength of materials (Gere & Timoshenko, *Mechanics of Materials*; Roark's
*Formulas for Stress and Strain* for the torsion constant of a rectangle).
SI units throughout: m, kg, Pa, kg/m^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from flexdyn.errors import NonPhysicalError, check_positive

# Boundary-condition names of the classical beam problems (assumed modes, FEM supports, the
# command line); torsion has no pinned variants.
BOUNDARY_CONDITIONS = ("clamped-free", "free-free", "clamped-clamped", "pinned-pinned",
                       "clamped-pinned")
TORSION_BOUNDARY_CONDITIONS = ("clamped-free", "free-free", "clamped-clamped")


@dataclass(frozen=True)
class Material:
    """Linear elastic isotropic material.

    Attributes
    ----------
    E : float
        Young's modulus [Pa] (> 0).
    rho : float
        Density [kg/m^3] (> 0).
    G : float, optional
        Shear modulus [Pa]; None: E / (2 (1 + nu)).
    nu : float
        Poisson ratio in (-1, 0.5), used only when ``G`` is not given.
    """

    E: float
    rho: float
    G: float | None = None
    nu: float = 0.33

    def __post_init__(self) -> None:
        check_positive("E", self.E)
        check_positive("rho", self.rho)
        if self.G is not None:
            check_positive("G", self.G)
        if not (-1.0 < self.nu < 0.5):
            raise NonPhysicalError(f"nu: expected Poisson ratio in (-1, 0.5), got {self.nu!r}",
                                   name="nu", expected="(-1, 0.5)", got=self.nu)

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G [Pa]."""
        return self.G if self.G is not None else self.E / (2.0 * (1.0 + self.nu))


ALUMINIUM = Material(E=71e9, rho=2700.0, G=26.7e9)
STEEL = Material(E=210e9, rho=7850.0, G=81e9)


@dataclass(frozen=True)
class Section:
    """Cross-section geometry; the polar moment Ip = Iy + Iz [m^4] gives the rotary inertia in
    torsion.

    Attributes
    ----------
    A : float
        Area [m^2].
    Iy, Iz : float
        Second moments about local y and z [m^4] (bending in x-z and x-y).
    J : float
        Torsion constant [m^4].
    kind : str
        Label of the shape (``"rect:BxH"``, ``"circle:D"``, ``"tube:DOxDI"`` or
        ``"explicit"``).
    """

    A: float
    Iy: float
    Iz: float
    J: float
    kind: str = "explicit"

    def __post_init__(self) -> None:
        for name in ("A", "Iy", "Iz", "J"):
            check_positive(name, getattr(self, name))

    @property
    def Ip(self) -> float:
        """Polar second moment Iy + Iz [m^4]."""
        return self.Iy + self.Iz

    @classmethod
    def rect(cls, B: float, H: float) -> Section:
        """Solid rectangle, width B along local z, height H along local y.

        Parameters
        ----------
        B : float
            Width along local z [m].
        H : float
            Height along local y [m].

        Notes
        -----

        Torsion constant from the series solution (Roark, Table 10.7):
        J = a b^3 [1/3 - 0.21 (b/a) (1 - (b/a)^4 / 12)], a = max(B, H), b = min(B, H).
        """
        check_positive("B", B)
        check_positive("H", H)
        a, b = max(B, H), min(B, H)
        J = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - (b / a) ** 4 / 12.0))
        return cls(A=B * H, Iy=H * B**3 / 12.0, Iz=B * H**3 / 12.0, J=J, kind=f"rect:{B}x{H}")

    @classmethod
    def circle(cls, D: float) -> Section:
        """Solid circle of diameter D: I = pi D^4 / 64, J = pi D^4 / 32.

        Parameters
        ----------
        D : float
            Diameter [m].
        """
        check_positive("D", D)
        I = math.pi * D**4 / 64.0
        return cls(A=math.pi * D**2 / 4.0, Iy=I, Iz=I, J=2.0 * I, kind=f"circle:{D}")

    @classmethod
    def tube(cls, DO: float, DI: float) -> Section:
        """Circular tube, outer diameter DO > inner diameter DI >= 0.

        Parameters
        ----------
        DO : float
            Outer diameter [m].
        DI : float
            Inner diameter [m] (0: a solid circle).
        """
        check_positive("DO", DO)
        if not (0.0 <= DI < DO):
            raise NonPhysicalError(f"tube: expected 0 <= DI < DO = {DO}, got DI = {DI}",
                                   name="DI", expected=f"[0, {DO})", got=DI)
        I = math.pi * (DO**4 - DI**4) / 64.0
        return cls(A=math.pi * (DO**2 - DI**2) / 4.0, Iy=I, Iz=I, J=2.0 * I,
                   kind=f"tube:{DO}x{DI}")

    @classmethod
    def parse(cls, text: str) -> Section:
        """Parse ``rect:BxH``, ``circle:D`` or ``tube:DOxDI`` (metres).

        Parameters
        ----------
        text : str
            The section string, e.g. ``"rect:0.02x0.005"``.
        """
        try:
            kind, _, dims = text.partition(":")
            values = [float(s) for s in dims.lower().split("x")]
            if kind == "rect" and len(values) == 2:
                return cls.rect(*values)
            if kind == "circle" and len(values) == 1:
                return cls.circle(*values)
            if kind == "tube" and len(values) == 2:
                return cls.tube(*values)
        except ValueError as exc:
            if isinstance(exc, NonPhysicalError):
                raise
        raise NonPhysicalError(
            f"section: expected rect:BxH, circle:D or tube:DOxDI, got {text!r}",
            name="section", expected="rect:BxH | circle:D | tube:DOxDI", got=text)


@dataclass(frozen=True)
class BeamProperties:
    """Uniform Euler-Bernoulli beam: everything the models need, per unit length.

    Attributes
    ----------
    length : float
        L [m].
    EIz : float
        Bending stiffness in the x-y plane (displacement v) [N m^2].
    rhoA : float
        Mass per unit length [kg/m].
    EIy : float, optional
        Bending stiffness in the x-z plane (displacement w) [N m^2]; None: planar beam.
    EA : float, optional
        Axial stiffness [N].
    GJ : float, optional
        Torsional stiffness [N m^2].
    rhoIp : float, optional
        Polar mass moment of inertia per unit length [kg m].
    """

    length: float
    EIz: float
    rhoA: float
    EIy: float | None = None
    EA: float | None = None
    GJ: float | None = None
    rhoIp: float | None = None

    def __post_init__(self) -> None:
        check_positive("length", self.length)
        check_positive("EIz", self.EIz)
        check_positive("rhoA", self.rhoA)
        for name in ("EIy", "EA", "GJ", "rhoIp"):
            value = getattr(self, name)
            if value is not None:
                check_positive(name, value)

    @classmethod
    def planar(cls, length: float, EI: float, rhoA: float,
               EA: float | None = None) -> BeamProperties:
        """Planar beam given directly by EI [N m^2] and rho A [kg/m].

        Parameters
        ----------
        length : float
            L [m].
        EI : float
            Bending stiffness in the x-y plane [N m^2].
        rhoA : float
            Mass per unit length [kg/m].
        EA : float, optional
            Axial stiffness [N].
        """
        return cls(length=length, EIz=EI, rhoA=rhoA, EA=EA)

    @classmethod
    def from_material(cls, length: float, material: Material, section: Section) -> BeamProperties:
        """Beam of a material and a cross-section: EI = E I, EA = E A, GJ = G J, rhoA = rho A,
        rhoIp = rho Ip.

        Parameters
        ----------
        length : float
            L [m].
        material : Material
            The material.
        section : Section
            The cross-section.
        """
        return cls(length=length, EIz=material.E * section.Iz, EIy=material.E * section.Iy,
                   EA=material.E * section.A, GJ=material.shear_modulus * section.J,
                   rhoA=material.rho * section.A, rhoIp=material.rho * section.Ip)

    @property
    def mass(self) -> float:
        """Total mass rho A L [kg]."""
        return self.rhoA * self.length

    @property
    def EI_weak(self) -> float:
        """Bending stiffness about the weak axis, min(EIz, EIy) [N m^2]."""
        return self.EIz if self.EIy is None else min(self.EIz, self.EIy)

    def weak_plane(self) -> str:
        """'v' when bending in x-y is the weak one (or the only one), else 'w'."""
        return "v" if self.EIy is None or self.EIz <= self.EIy else "w"

    def scaled(self, stiffness: float = 1.0) -> BeamProperties:
        """A copy with all stiffnesses multiplied by ``stiffness`` (rigid-limit studies).

        Parameters
        ----------
        stiffness : float
            Factor (> 0) on EIz, EIy, EA and GJ.
        """
        check_positive("stiffness", stiffness)

        def s(v: float | None) -> float | None:
            return None if v is None else v * stiffness

        return replace(self, EIz=self.EIz * stiffness, EIy=s(self.EIy), EA=s(self.EA),
                       GJ=s(self.GJ))

    def bending(self, plane: str) -> float:
        """EI of the plane 'v' (x-y) or 'w' (x-z) [N m^2].

        Parameters
        ----------
        plane : str
            ``"v"`` or ``"w"``.
        """
        if plane == "v":
            return self.EIz
        if plane == "w":
            if self.EIy is None:
                raise NonPhysicalError("EIy: expected an x-z bending stiffness, got None "
                                       "(planar beam)",
                                       name="EIy", expected="a value", got=None)
            return self.EIy
        raise NonPhysicalError(f"plane: expected 'v' or 'w', got {plane!r}", name="plane",
                               expected="'v' | 'w'", got=plane)
