"""Thin bonded piezoelectric patches on Euler-Bernoulli beams: actuators, sensors, materials.

Model: the laminar thin-patch model of Crawley & de Luis (1987), "Use of piezoelectric
actuators as elements of intelligent structures", AIAA J. 25(10), and Preumont, *Vibration
Control of Active Structures*, 3rd ed. (2011), ch. 4: a perfectly bonded patch of thickness
t_p, width b_p and modulus E_p over [x1, x2] on one face of a beam, uniaxial d31 coupling, the
electric field uniform through the patch thickness, the patch strain that of the beam at the
patch's mid-plane (Euler-Bernoulli kinematics through the laminate).

Actuator. A voltage V gives the patch the free in-plane strain Lambda = d31 s V / t_p (s the
poling sign, below). Its strain energy 1/2 int E_p (eps - Lambda)^2 dV with eps = -z_m w''
(z_m the signed distance from the neutral axis of the patched section to the patch mid-plane)
adds the work term -g_a V [w'(x2) - w'(x1)] to the potential, so the patch acts as a pair of
opposite bending moments g_a V at its ends, and on modal coordinates eta (w = Psi eta) as the
generalised force

    f = g_a V [Psi'(x2) - Psi'(x1)],      g_a = -E_p b_p d31 s z_m   [N m / V].

Sensor. With the electrodes short-circuited (charge amplifier), D3 = d31 E_p eps at the patch
mid-plane, and the charge collected on the electrodes is

    Q = g_s [w'(x2) - w'(x1)],            g_s = -E_p b_p d31 s z_m = g_a   [C / rad],

the current i = dQ/dt and the voltage V_s = Q / C_p, C_p = eps33^T b_p (x2 - x1) / t_p the
patch capacitance. A patch is reciprocal: its sensor constant equals its actuator constant,
so the voltage-to-charge transfer between two patches is symmetric (G_jk = G_kj). The
electromechanical back-coupling (the open-circuit stiffening of order k31^2 and the charge a
voltage puts on the patch's own capacitance) is neglected: actuators are voltage driven,
sensors read strain only.

Sign convention (stated once, used everywhere). ``face`` is the side of the beam the patch is
bonded to: "+y" / "-y" (bending in x-y, displacement v, the patch mid-plane at
y = +/-(h_y / 2 + t_p / 2)) or "+z" / "-z" (bending in x-z, displacement w). V is the potential
of the outer electrode (away from the beam) relative to the inner (bonded) one; ``poling``
s = +1 when the poling vector points outward, -1 inward. For PZT (d31 < 0) on the +y face,
poled outward, V > 0 contracts the patch, g_a > 0 and the beam curves towards +y (v'' > 0).
:func:`collocated_pair` poles the sensor (opposite face) so that g_s has the sign of g_a: all
residues of its charge/voltage transfer function are then POSITIVE.

Neutral axis. With the patch stiffness included, z_m is measured from the neutral axis of the
composite (host + every patch covering the span) section, y_na = sum(E A y) / sum(E A), and
the patched segment's bending stiffness is the composite EI about that axis; a symmetric pair
leaves the axis on the host's mid-plane. With it neglected, z_m = h / 2 + t_p / 2 and the
segment keeps the host's EI (``include_mass`` separately adds the patch's mass).

Twist. :class:`TwistPair`: two patches on the +y and -y faces whose material has an in-plane
shear coefficient d36 (e.g. a directionally attached anisotropic patch at 45 degrees:
d36 = d31 - d32), driven in antiphase. Thin-strip (Saint-Venant, b >> h) torsion gives the
shear strain gamma_xz = 2 y phi' through the thickness; the energy argument above then gives
a torque pair g_t V at the ends, f = g_t V [Psi_phi(x2) - Psi_phi(x1)], and the summed charge
Q = g_t [phi(x2) - phi(x1)], with

    g_t = 4 G_p b_p z_m d36,     z_m = h_y / 2 + t_p / 2   [N m / V],

G_p the patch shear modulus (the patch's torsional stiffness is neglected).

Materials: manufacturer datasheet values (see each constant). SI units throughout: m, Pa,
kg/m^3, m/V (= C/N), F/m, V, C.

Floating-frame bodies: :meth:`PatchedBeam.body_force` maps voltages to the body's generalised
force through its basis; the body's mass points carry the host's rhoA unless the body is
given :meth:`PatchedBeam.line_density` (``FloatingBeam(..., line_density=...)``, as the
flexible-arm links are); the patch stiffness enters FEM sections (FEM bases) or
:class:`PatchedBasis` (Rayleigh-Ritz on any other basis).

Usage (a cantilever with a collocated pair, its model and two laws)::

    act, sen = collocated_pair(PZT_5H, 0.02, 0.12, thickness=0.5e-3, width=0.03)
    patched = PatchedBeam(props, [act, sen], depth_y=2e-3)
    basis = FEMBasis(patched.fem_beam(50, bc="clamped-free"), 10)
    model = PiezoBeamModel(basis, patched, damping=0.01)        # electromechanical.py
    dvf = DirectVelocityFeedback.for_model(model, gain)          # control/vibration_feedback
    zeta, lam = dvf.modal_damping(model)                         # MAC-matched closed loop
    run = simulate_sampled(model, dvf, x0, dt=1e-4, duration=2.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.basis import ModalBasis
from flexdyn.beam.fem import FEMBeam, mesh_with_nodes_at
from flexdyn.beam.section import BeamProperties
from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative, check_positive

FloatArray = NDArray[np.float64]

EPS0 = 8.8541878128e-12  # vacuum permittivity [F/m]
FACES = ("+y", "-y", "+z", "-z")


@dataclass(frozen=True)
class PiezoMaterial:
    """A piezoelectric material (poled along 3, the patch normal; 1 along the beam axis).

    Attributes
    ----------
    name: label.
    E: Young's modulus at constant field, 1 / s11^E [Pa].
    d31: transverse piezoelectric coefficient [m/V] (= C/N), signed (negative for PZT).
    rho: density [kg/m^3].
    eps33: permittivity at constant stress eps33^T [F/m].
    k31: coupling factor (information only: the back-coupling it measures is neglected).
    G: shear modulus [Pa] (twist pairs), ``None`` when not given.
    source: where the values come from.
    """

    name: str
    E: float
    d31: float
    rho: float
    eps33: float
    k31: float | None = None
    G: float | None = None
    source: str = "user"

    def __post_init__(self) -> None:
        check_positive("E", self.E)
        check_positive("rho", self.rho)
        check_positive("eps33", self.eps33)
        if not (math.isfinite(self.d31) and self.d31 != 0.0):
            raise NonPhysicalError(f"d31: expected a finite non-zero value, got {self.d31!r}",
                                   name="d31", expected="!= 0", got=self.d31)
        if self.G is not None:
            check_positive("G", self.G)


_MORGAN = ("Morgan Electro Ceramics (formerly Vernitron) datasheet values, tabulated in "
           "Berlincourt, Krueger & Near, 'Properties of Morgan electro ceramic ceramics', "
           "Technical Publication TP-226")
# PZT-5H: s11^E = 16.5e-12 m^2/N, s12^E = -4.78e-12, d31 = -274 pC/N, eps33^T / eps0 = 3400,
# rho = 7500 kg/m^3, k31 = 0.39; G = 1 / s66^E, s66^E = 2 (s11^E - s12^E).
PZT_5H = PiezoMaterial("PZT-5H", E=1.0 / 16.5e-12, d31=-274e-12, rho=7500.0,
                       eps33=3400.0 * EPS0, k31=0.39, G=1.0 / (2.0 * (16.5e-12 + 4.78e-12)),
                       source=_MORGAN)
# PZT-5A: s11^E = 16.4e-12, s12^E = -5.74e-12, d31 = -171 pC/N, eps33^T / eps0 = 1700,
# rho = 7750, k31 = 0.34.
PZT_5A = PiezoMaterial("PZT-5A", E=1.0 / 16.4e-12, d31=-171e-12, rho=7750.0,
                       eps33=1700.0 * EPS0, k31=0.34, G=1.0 / (2.0 * (16.4e-12 + 5.74e-12)),
                       source=_MORGAN)
# PVDF film: d31 = 23 pC/N, Young's modulus 2-4 GPa (mid value taken), rho = 1780,
# eps = 106-113 pF/m (110 taken), k31 = 0.12.
PVDF = PiezoMaterial("PVDF", E=3.0e9, d31=23e-12, rho=1780.0, eps33=110e-12, k31=0.12,
                     source="Measurement Specialties, Piezo Film Sensors Technical Manual "
                            "(1999), table 1")
MATERIALS = {m.name: m for m in (PZT_5H, PZT_5A, PVDF)}


def _check_span(x1: float, x2: float) -> None:
    check_nonnegative("x1", x1)
    if not (float(x2) > float(x1)) or not math.isfinite(x2):
        raise NonPhysicalError(f"x2: expected x2 > x1 = {x1}, got {x2!r}", name="x2",
                               expected=f"> {x1}", got=x2)


def _check_limit(limit: float | None) -> None:
    if limit is not None and not (float(limit) > 0.0):
        raise NonPhysicalError(f"voltage_limit: expected a value > 0 V, got {limit!r}",
                               name="voltage_limit", expected="> 0", got=limit)


@dataclass(frozen=True)
class Patch:
    """A thin patch over [x1, x2] [m] on one face, thickness t [m], width b [m].

    ``face`` and ``poling`` as in the module docstring; ``voltage_limit`` [V] (> 0) the
    symmetric saturation |V| <= limit of an actuator, ``None`` for none; ``name`` a label.
    """

    material: PiezoMaterial
    x1: float
    x2: float
    thickness: float
    width: float
    face: str = "+y"
    poling: int = 1
    voltage_limit: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        check_positive("thickness", self.thickness)
        check_positive("width", self.width)
        _check_span(self.x1, self.x2)
        if self.face not in FACES:
            raise NonPhysicalError(f"face: expected one of {FACES}, got {self.face!r}",
                                   name="face", expected=FACES, got=self.face)
        if self.poling not in (1, -1):
            raise NonPhysicalError(f"poling: expected +1 or -1, got {self.poling!r}",
                                   name="poling", expected="+1 | -1", got=self.poling)
        _check_limit(self.voltage_limit)

    @property
    def plane(self) -> str:
        """Bending plane the patch acts in: 'v' (faces +/-y) or 'w' (faces +/-z)."""
        return "v" if self.face[1] == "y" else "w"

    @property
    def side(self) -> int:
        """+1 on the + face, -1 on the - face."""
        return 1 if self.face[0] == "+" else -1

    @property
    def span(self) -> float:
        """Patch length l_p = x2 - x1 [m]."""
        return self.x2 - self.x1

    @property
    def centre(self) -> float:
        """x_c = (x1 + x2) / 2 [m]."""
        return 0.5 * (self.x1 + self.x2)

    @property
    def capacitance(self) -> float:
        """C_p = eps33^T b_p l_p / t_p [F]."""
        return self.material.eps33 * self.width * self.span / self.thickness

    def saturate(self, V: ArrayLike) -> FloatArray:
        """V clipped to [-voltage_limit, voltage_limit] (unchanged without a limit)."""
        v = np.asarray(V, dtype=float)
        if self.voltage_limit is None:
            return v
        return np.clip(v, -self.voltage_limit, self.voltage_limit)


@dataclass(frozen=True)
class TwistPair:
    """Twist actuator/sensor pair over [x1, x2] on the +/-y faces (module docstring).

    ``d36`` [m/V]: the patches' in-plane shear coefficient; the material must give G.
    """

    material: PiezoMaterial
    x1: float
    x2: float
    thickness: float
    width: float
    d36: float
    voltage_limit: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        check_positive("thickness", self.thickness)
        check_positive("width", self.width)
        _check_span(self.x1, self.x2)
        if self.material.G is None:
            raise NonPhysicalError(f"material.G: a twist pair needs the shear modulus of "
                                   f"{self.material.name}, got None", name="G",
                                   expected="> 0", got=None)
        if not (math.isfinite(self.d36) and self.d36 != 0.0):
            raise NonPhysicalError(f"d36: expected a finite non-zero value, got {self.d36!r}",
                                   name="d36", expected="!= 0", got=self.d36)
        _check_limit(self.voltage_limit)

    plane = "phi"

    @property
    def span(self) -> float:
        return self.x2 - self.x1

    @property
    def capacitance(self) -> float:
        """The two patches in parallel: 2 eps33^T b_p l_p / t_p [F]."""
        return 2.0 * self.material.eps33 * self.width * self.span / self.thickness

    def saturate(self, V: ArrayLike) -> FloatArray:
        v = np.asarray(V, dtype=float)
        return v if self.voltage_limit is None else np.clip(v, -self.voltage_limit,
                                                            self.voltage_limit)


def collocated_pair(material: PiezoMaterial, x1: float, x2: float, thickness: float,
                    width: float, plane: str = "v", voltage_limit: float | None = None
                    ) -> tuple[Patch, Patch]:
    """(actuator, sensor): equal patches over the same span on opposite faces (+ face for the
    actuator, poled outward; the sensor poled inward so that g_s has the sign of g_a)."""
    axis = {"v": "y", "w": "z"}.get(plane)
    if axis is None:
        raise NonPhysicalError(f"plane: expected 'v' or 'w', got {plane!r}", name="plane",
                               expected="'v' | 'w'", got=plane)
    act = Patch(material, x1, x2, thickness, width, face="+" + axis, poling=1,
                voltage_limit=voltage_limit, name="actuator")
    sen = Patch(material, x1, x2, thickness, width, face="-" + axis, poling=-1,
                name="sensor")
    return act, sen


@dataclass(frozen=True)
class CompositeSection:
    """Section of one segment: host + the patches covering it (module docstring).

    ``props`` the composite BeamProperties; ``y_na``, ``z_na`` [m] the neutral-axis offsets
    from the host's mid-plane in the two bending planes; ``patches`` the covering indices.
    """

    props: BeamProperties
    y_na: float
    z_na: float
    patches: tuple[int, ...]


AnyPatch = Patch | TwistPair


class PatchedBeam:
    """A beam with bonded patches: composite sections, gains, modal input/output matrices.

    Parameters
    ----------
    props: the host beam's sections (its length is L). ``None``: no host (zero thickness,
        stiffness and mass; the patches must then cover [0, L] and ``length`` be given).
    patches: :class:`Patch` and :class:`TwistPair` objects, indexed in this order.
    depth_y: host depth along y [m] (faces +/-y at y = +/- depth_y / 2), >= 0.
    depth_z: host width along z [m] (faces +/-z), needed only for patches on +/-z faces.
    include_stiffness: add each patch's stiffness to its segment and measure z_m from the
        composite neutral axis (else z_m from the host mid-plane, host EI kept).
    include_mass: add each patch's mass rho_p b_p t_p (and its polar inertia) to its segment.
    length: L [m] when ``props`` is None.

    Patches may overlap only as whole spans (a patch's span is covered by the same set of
    patches everywhere), so each patch's gain is one number. The host's EA must be given when
    a patch stiffness shifts the neutral axis.
    """

    def __init__(self, props: BeamProperties | None, patches: Sequence[AnyPatch], *,
                 depth_y: float, depth_z: float | None = None, include_stiffness: bool = True,
                 include_mass: bool = True, length: float | None = None) -> None:
        self.host = props
        if props is None:
            if length is None:
                raise NonPhysicalError("length: expected the beam length when there is no "
                                       "host, got None", name="length", expected="> 0",
                                       got=None)
            self.length = check_positive("length", length)
        else:
            self.length = props.length
        self.patches = tuple(patches)
        if not self.patches:
            raise ShapeError("patches: expected at least one patch, got none", name="patches",
                             expected=">= 1", got=0)
        self.depth_y = check_nonnegative("depth_y", depth_y)
        self.depth_z = None if depth_z is None else check_nonnegative("depth_z", depth_z)
        self.include_stiffness = bool(include_stiffness)
        self.include_mass = bool(include_mass)
        L = self.length
        for k, p in enumerate(self.patches):
            if not isinstance(p, Patch | TwistPair):
                raise NonPhysicalError(f"patches[{k}]: expected a Patch or TwistPair, got "
                                       f"{type(p).__name__}", name="patches",
                                       expected="Patch | TwistPair", got=type(p).__name__)
            if p.x2 > L * (1 + 1e-12):
                raise NonPhysicalError(f"patches[{k}].x2: expected the patch inside the beam "
                                       f"[0, {L}], got [{p.x1}, {p.x2}]", name="x2",
                                       expected=f"<= {L}", got=p.x2)
            if isinstance(p, Patch) and p.plane == "w" and self.depth_z is None:
                raise NonPhysicalError(f"depth_z: patches[{k}] sits on face {p.face}; "
                                       "expected the host width along z, got None",
                                       name="depth_z", expected=">= 0", got=None)
        edges = sorted({0.0, L} | {float(p.x1) for p in self.patches}
                       | {min(float(p.x2), L) for p in self.patches})
        self.edges = np.asarray(edges)
        mids = 0.5 * (self.edges[:-1] + self.edges[1:])
        self.segment_sections = [self._composite(x) for x in mids]
        if props is None and any(not s.patches for s in self.segment_sections):
            raise NonPhysicalError("patches: without a host every point of [0, L] must be "
                                   "covered by a patch, got gaps", name="patches",
                                   expected="full coverage", got=[(p.x1, p.x2)
                                                                  for p in self.patches])
        self.gains = np.array([self._gain(k) for k in range(len(self.patches))])
        self.capacitances = np.array([p.capacitance for p in self.patches])
        self._cache: dict[tuple[int, tuple[int, ...]], tuple[ModalBasis, FloatArray]] = {}
        self._body_cache: dict[tuple[int, tuple[int, ...]], tuple[Any, FloatArray,
                                                                  FloatArray]] = {}

    # --- sections ---------------------------------------------------------------------------
    def _offset(self, p: Patch) -> tuple[float, float]:
        """(y, z) of a patch's mid-plane centre from the host axis [m]."""
        if p.plane == "v":
            return p.side * (self.depth_y + p.thickness) / 2.0, 0.0
        assert self.depth_z is not None
        return 0.0, p.side * (self.depth_z + p.thickness) / 2.0

    def _layers(self, k: int) -> list[tuple[float, float, float, float, float, float]]:
        """(E, A, y, z, I_own_z, I_own_y) of the layers of patch k (a twist pair: two)."""
        p = self.patches[k]
        A = p.width * p.thickness
        if isinstance(p, TwistPair):
            y = (self.depth_y + p.thickness) / 2.0
            Iz, Iy = p.width * p.thickness**3 / 12.0, p.thickness * p.width**3 / 12.0
            return [(p.material.E, A, y, 0.0, Iz, Iy), (p.material.E, A, -y, 0.0, Iz, Iy)]
        y, z = self._offset(p)
        if p.plane == "v":
            Iz, Iy = p.width * p.thickness**3 / 12.0, p.thickness * p.width**3 / 12.0
        else:
            Iz, Iy = p.thickness * p.width**3 / 12.0, p.width * p.thickness**3 / 12.0
        return [(p.material.E, A, y, z, Iz, Iy)]

    def _composite(self, x: float) -> CompositeSection:
        cover = tuple(k for k, p in enumerate(self.patches) if p.x1 <= x <= p.x2)
        h = self.host
        EIz0 = 0.0 if h is None else h.EIz
        EIy0 = 0.0 if h is None or h.EIy is None else h.EIy
        EA0 = 0.0 if h is None or h.EA is None else h.EA
        rhoA0 = 0.0 if h is None else h.rhoA
        rhoIp0 = 0.0 if h is None or h.rhoIp is None else h.rhoIp
        layers = [(k, lay) for k in cover for lay in self._layers(k)]
        if not self.include_stiffness:
            EIz, EIy, EA, y_na, z_na = EIz0, EIy0, EA0, 0.0, 0.0
        else:
            EA = EA0 + sum(E * A for _, (E, A, *_r) in layers)
            Sy = sum(E * A * y for _, (E, A, y, *_r) in layers)
            Sz = sum(E * A * z for _, (E, A, _y, z, *_r) in layers)
            if layers and (abs(Sy) > 0 or abs(Sz) > 0) and EA0 == 0.0 and h is not None:
                raise NonPhysicalError("EA: a patch stiffness shifts the neutral axis; "
                                       "expected the host's axial stiffness EA, got None",
                                       name="EA", expected="> 0", got=None)
            y_na = Sy / EA if EA > 0 else 0.0
            z_na = Sz / EA if EA > 0 else 0.0
            EIz = EIz0 + EA0 * y_na**2 + sum(E * (Iz + A * (y - y_na) ** 2)
                                              for _, (E, A, y, _z, Iz, _Iy) in layers)
            EIy = EIy0 + EA0 * z_na**2 + sum(E * (Iy + A * (z - z_na) ** 2)
                                              for _, (E, A, _y, z, _Iz, Iy) in layers)
        rhoA, rhoIp = rhoA0, rhoIp0
        if self.include_mass:
            for k, (_E, A, y, z, Iz, Iy) in layers:
                rho = self.patches[k].material.rho
                rhoA += rho * A
                rhoIp += rho * (Iz + Iy + A * (y**2 + z**2))
        base = h if h is not None else BeamProperties(length=self.length, EIz=1.0, rhoA=1.0)
        fields: dict[str, Any] = {"EIz": EIz, "rhoA": rhoA}
        if base.EIy is not None or (h is None and EIy > 0):
            fields["EIy"] = EIy
        if base.EA is not None or (h is None and EA > 0):
            fields["EA"] = EA
        if base.rhoIp is not None:
            fields["rhoIp"] = rhoIp
        return CompositeSection(replace(base, **fields), y_na, z_na, cover)

    def _gain(self, k: int) -> float:
        p = self.patches[k]
        i = int(np.searchsorted(self.edges, p.x1, side="right")) - 1
        j = int(np.searchsorted(self.edges, min(p.x2, self.length), side="left"))
        covers = {self.segment_sections[s].patches for s in range(i, j)}
        if len(covers) != 1:
            raise NonPhysicalError(f"patches[{k}]: overlapping patches must share whole "
                                   f"spans; [{p.x1}, {p.x2}] is covered by different sets "
                                   f"{sorted(covers)}", name="patches",
                                   expected="whole-span overlaps", got=sorted(covers))
        sec = self.segment_sections[i]
        if isinstance(p, TwistPair):
            assert p.material.G is not None
            z_m = (self.depth_y + p.thickness) / 2.0
            return 4.0 * p.material.G * p.width * z_m * p.d36
        y, z = self._offset(p)
        z_m = (y - sec.y_na) if p.plane == "v" else (z - sec.z_na)
        return -p.material.E * p.width * p.material.d31 * p.poling * z_m

    def neutral_axis(self, k: int) -> float:
        """Offset [m] of the neutral axis of patch k's segment from the host mid-plane, in the
        patch's bending plane (0 without the patch stiffness or for a symmetric pair)."""
        p = self.patches[k]
        sec = self._segment_of(p)
        return sec.z_na if getattr(p, "plane", "v") == "w" else sec.y_na

    def _segment_of(self, p: AnyPatch) -> CompositeSection:
        i = int(np.searchsorted(self.edges, p.x1, side="right")) - 1
        return self.segment_sections[i]

    def section_at(self, x: float) -> BeamProperties:
        """Composite section at x [m] (the segment to the right at an edge)."""
        i = int(np.clip(np.searchsorted(self.edges, x, side="right") - 1, 0,
                        len(self.segment_sections) - 1))
        return self.segment_sections[i].props

    def line_density(self, x: ArrayLike) -> FloatArray:
        """Mass per unit length [kg/m] at the stations x (m,) [m]: the composite section's
        rhoA (host + the covering patches when ``include_mass``), the segment to the right at
        an edge.

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].

        Returns
        -------
        ndarray, shape (m,)
            rho A [kg/m].
        """
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        i = np.clip(np.searchsorted(self.edges, xs, side="right") - 1, 0,
                    len(self.segment_sections) - 1)
        rho = np.array([s.props.rhoA for s in self.segment_sections])
        return rho[i]

    def ritz_basis(self, basis: ModalBasis, quad_order: int = 12) -> PatchedBasis:
        """The shapes of ``basis`` (e.g. the host's assumed modes) with the patches' mass and
        bending stiffness added by Rayleigh-Ritz integrals over the patched segments
        (:class:`PatchedBasis`).

        Parameters
        ----------
        basis : ModalBasis
            The host beam's basis (its stiffness and mass are the host's).
        quad_order : int
            Gauss points per patched segment.

        Returns
        -------
        PatchedBasis
            The same shapes, stiffness and mass of the patched beam.
        """
        return PatchedBasis(basis, self, quad_order)

    # --- FEM --------------------------------------------------------------------------------
    def fem_beam(self, n_elements: int, bc: str | None = "clamped-free",
                 kind: str = "planar") -> FEMBeam:
        """FEMBeam with a node at every patch edge and each element's composite section.

        ``n_elements`` sets the mesh density (:func:`mesh_with_nodes_at`: the equal mesh when
        the edges lie on it, which keeps FEM bases usable).
        """
        nodes = mesh_with_nodes_at(self.length, self.edges, n_elements)
        mids = 0.5 * (nodes[:-1] + nodes[1:])
        sections = [self.section_at(float(x)) for x in mids]
        base = self.host if self.host is not None else sections[0]
        return FEMBeam(base, None, kind=kind, bc=bc, sections=sections, nodes=nodes)

    def fem_load(self, beam: FEMBeam, k: int) -> FloatArray:
        """Nodal load vector (ndof,) of patch k per volt on ``beam`` [N m / V]: moments
        -/+ g at the x1 / x2 nodes (theta_z; theta_y with the theta_y = -w' sign; theta_x
        for a twist pair)."""
        p = self.patches[k]
        g = self.gains[k]
        f = np.zeros(beam.ndof)
        if isinstance(p, TwistPair):
            name, sign = "theta_x", 1.0
        elif p.plane == "v":
            name, sign = "theta_z", 1.0
        else:
            name, sign = "theta_y", -1.0
        f[beam.dof_index(beam.node_at(p.x1), name)] -= sign * g
        f[beam.dof_index(beam.node_at(min(p.x2, self.length)), name)] += sign * g
        return f

    # --- modal ------------------------------------------------------------------------------
    def _delta(self, basis: ModalBasis, p: AnyPatch) -> FloatArray:
        """Psi'(x2) - Psi'(x1) (bending; Psi(x2) - Psi(x1) for twist), shape (n,)."""
        comp = "phi" if isinstance(p, TwistPair) else p.plane
        deriv = 0 if isinstance(p, TwistPair) else 1
        x = np.array([p.x1, min(p.x2, basis.length)])
        S = basis.shapes(x, comp, deriv)
        return S[1] - S[0]

    def input_matrix(self, basis: ModalBasis | Any,
                     patches: Sequence[int] | None = None) -> FloatArray:
        """B (n, m): column k = g_k [Psi'(x2) - Psi'(x1)] for the patches ``patches`` (default
        all) on any :class:`ModalBasis` or floating-frame body (its ``basis``) [N m / V per
        modal coordinate]."""
        basis = _basis_of(basis)
        if basis.length != self.length:
            raise NonPhysicalError(f"basis: expected a beam of length {self.length}, got "
                                   f"{basis.length}", name="basis", expected=self.length,
                                   got=basis.length)
        idx = tuple(range(len(self.patches))) if patches is None else tuple(patches)
        key = (id(basis), idx)
        hit = self._cache.get(key)
        if hit is not None and hit[0] is basis:  # bases are immutable once built
            return hit[1].copy()
        Bm = np.stack([self.gains[k] * self._delta(basis, self.patches[k]) for k in idx],
                      axis=1)
        self._cache[key] = (basis, Bm)
        return Bm.copy()

    def output_matrix(self, basis: ModalBasis | Any,
                      patches: Sequence[int] | None = None) -> FloatArray:
        """C (m, n): sensor charges Q = C eta [C] (the transpose of :meth:`input_matrix`)."""
        return self.input_matrix(basis, patches).T

    def body_input_matrix(self, body: Any, patches: Sequence[int] | None = None
                          ) -> FloatArray:
        """(body.nv, m) map from the patch voltages to a floating-frame body's generalised
        force: zero rows on the rigid (frame) coordinates, the moment pairs being
        self-equilibrated, and :meth:`input_matrix` on the modal rates (the last n)."""
        idx = tuple(range(len(self.patches))) if patches is None else tuple(patches)
        key = (id(body), idx)
        hit = self._body_cache.get(key)
        if hit is not None and hit[0] is body:
            return hit[1]
        Bb = np.zeros((body.nv, len(idx)))
        Bb[body.nv - body.n:] = self.input_matrix(body, idx)
        lim = np.array([np.inf if self.patches[k].voltage_limit is None
                        else self.patches[k].voltage_limit for k in idx])
        Bb.setflags(write=False)
        self._body_cache[key] = (body, Bb, lim)
        return Bb

    def body_force(self, body: Any, V: ArrayLike, patches: Sequence[int] | None = None
                   ) -> FloatArray:
        """Generalised force (body.nv,) of the patch voltages V (m,) [V] on a floating-frame
        body (:meth:`body_input_matrix`), each voltage saturated at its patch's limit."""
        idx = tuple(range(len(self.patches))) if patches is None else tuple(patches)
        Bb = self.body_input_matrix(body, idx)
        lim = self._body_cache[(id(body), idx)][2]
        Va = np.asarray(V, dtype=float).reshape(-1)
        if Va.shape != (len(idx),):
            raise ShapeError(f"V: expected shape ({len(idx)},), got {Va.shape}", name="V",
                             expected=(len(idx),), got=Va.shape)
        return Bb @ np.minimum(np.maximum(Va, -lim), lim)


class PatchedBasis(ModalBasis):
    """The shapes of a host basis with the patches' mass and stiffness added (Rayleigh-Ritz).

    On each segment of the :class:`PatchedBeam` the composite section differs from the
    host's by dEI = EI_c - EI_h (the composite about its neutral axis, when
    ``include_stiffness``) and d(rhoA) (when ``include_mass``); the Ritz integrals over the
    shapes Psi of the parent basis give

        K = K_h + sum_seg int dEI Psi''^T Psi'' dx,      M = M_h + sum_seg int d(rhoA) Psi^T Psi dx,

    by Gauss-Legendre quadrature between the breakpoints inside each segment. The
    shapes are not re-solved: with the host's assumed modes the patched beam's modes are
    approximated in the span of the host's (Rayleigh-Ritz; the error falls as modes are
    added). ``breakpoints`` join the parent's and the patch edges, so a floating-frame body's
    quadrature of :meth:`PatchedBeam.line_density` is piecewise smooth.

    Parameters
    ----------
    parent : ModalBasis
        Host basis (its stiffness and mass those of the bare host and its boundary bodies).
    patched : PatchedBeam
        The patches (same length); bending in plane 'v' only.
    quad_order : int
        Gauss points per patched segment (>= 2).
    """

    def __init__(self, parent: ModalBasis, patched: PatchedBeam, quad_order: int = 12) -> None:
        from flexdyn.beam.basis import gauss_points

        if abs(parent.length - patched.length) > 1e-12 * patched.length:
            raise NonPhysicalError(f"basis: expected a beam of length {patched.length}, got "
                                   f"{parent.length}", name="basis", expected=patched.length,
                                   got=parent.length)
        if patched.host is None:
            raise NonPhysicalError("patched: a Ritz basis needs the host section, got None",
                                   name="props", expected="BeamProperties", got=None)
        if int(quad_order) < 2:
            raise NonPhysicalError(f"quad_order: expected >= 2, got {quad_order}",
                                   name="quad_order", expected=">= 2", got=quad_order)
        for k, p in enumerate(patched.patches):
            if not (isinstance(p, Patch) and p.plane == "v"):
                raise NonPhysicalError(f"patches[{k}]: a Ritz basis takes bending patches on "
                                       f"the +/-y faces, got {p!r}", name="patches",
                                       expected="Patch on '+y' | '-y'", got=repr(p))
        self.parent = parent
        self.patched = patched
        self.props = parent.props
        self.n = parent.n
        self.components = parent.components
        self.breakpoints = np.union1d(np.asarray(parent.breakpoints, float), patched.edges)
        self.frequencies_hz = None
        K = np.array(parent.stiffness, dtype=float)
        M = np.array(parent.mass, dtype=float)
        host = patched.host
        for k, sec in enumerate(patched.segment_sections):
            if not sec.patches:
                continue
            dEI = sec.props.EIz - host.EIz
            dm = sec.props.rhoA - host.rhoA
            a, b = patched.edges[k], patched.edges[k + 1]
            cuts = self.breakpoints[(self.breakpoints >= a) & (self.breakpoints <= b)]
            x, w = gauss_points(cuts, int(quad_order))
            if dEI:
                S2 = parent.shapes(x, "v", 2)
                K += dEI * (S2 * w[:, None]).T @ S2
            if dm:
                S0 = parent.shapes(x, "v", 0)
                M += dm * (S0 * w[:, None]).T @ S0
        self.stiffness = 0.5 * (K + K.T)
        self.mass = 0.5 * (M + M.T)

    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> FloatArray:
        return self.parent.shapes(x, component, deriv)


def _basis_of(obj: Any) -> ModalBasis:
    if isinstance(obj, ModalBasis):
        return obj
    b = getattr(obj, "basis", None)
    if isinstance(b, ModalBasis):
        return b
    raise NonPhysicalError(f"basis: expected a ModalBasis or a floating-frame body, got "
                           f"{type(obj).__name__}", name="basis", expected="ModalBasis",
                           got=type(obj).__name__)


def cantilever_tip_deflection_per_volt(gain: float, x1: float, x2: float, length: float,
                                       EI: float) -> float:
    """Static tip deflection per volt [m/V] of a cantilever (clamped at x = 0) under the
    moment pair g V over [x1, x2]: curvature g / EI inside the patch, zero outside, so
    w(L) = g l_p (L - x_c) / EI (l_p = x2 - x1, x_c the patch centre; EI of the patched
    segment)."""
    return gain * (x2 - x1) * (length - 0.5 * (x1 + x2)) / EI
