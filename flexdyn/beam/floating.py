"""Floating-frame flexible bodies: an Euler-Bernoulli beam on a moving reference frame.

Kinematics
----------
A frame F has the pose (planar: position (x, y) and angle theta; spatial: position p and
rotation R). The material point at axial coordinate s in [0, L] (the basis coordinate) sits in F at

    r(s, eta) = (s - s_origin - u_f(s, eta),  v(s, eta),  w(s, eta)),
    v = Phi_v(s) eta,  w = Phi_w(s) eta,
    u_f(s, eta) = 1/2 eta^T S(s) eta,
    S_ij(s) = int_{s_ref}^{s} (phi_vi' phi_vj' + phi_wi' phi_wj') dx,

i.e. the beam is inextensible and u_f is the axial foreshortening caused by the transverse
deflection, measured from the station ``s_ref`` whose axial position is fixed in F; the frame origin
is the station ``s_origin``. Point positions in the world are p_g = p + R r_g.

The cross-section at s carries a rotation R_local(theta_s) relative to F with the rotation vector
of small-angle beam theory theta_s = (phi(s), -w'(s), v'(s)) (twist, then the two bending slopes).
It is realised as R_local = Rz(v') Ry(-w') Rx(phi) (``pin.rpy.rpyToMatrix(phi, -w', v')``), which
equals exp(theta_s) to first order and whose angular velocity and its time derivative are exact
(``pin.rpy.computeRpyJacobian`` / ``...TimeDerivative``), so poses, Jacobians, accelerations and
energies of points are mutually exact. In the plane this is the angle theta + v'(s).

Dynamics
--------
The body is a set of mass points (piecewise Gauss points of ``basis.breakpoints``, mass
rhoA w_g, or rhoA(x_g) w_g for a section that varies along the beam: ``line_density``) plus an
optional rigid tip body (mass and rotary inertia) at s = L and, in 3-D, torsional
rotors: each slice carries the polar moment rhoIp w_g about F's x axis with angular velocity
omega_F + phi_dot e_x (the tilt of a slice by the bending slopes is neglected in its rotary inertia,
as Euler-Bernoulli theory neglects the rotary inertia of bending; the inertia rhoIp e_x e_x^T is
symmetric about x, so this rotor is an exact rigid body of its own). With the exact point
kinematics, Kane's method (d'Alembert's principle with the generalised speeds v) gives

    M(q) = sum_g m_g J_g^T J_g + sum_b J_b^T I_b J_b,
    b(q, v) = sum_g m_g J_g^T (Jdot_g v) + sum_b J_b^T (I_b Jdot_b v + w_b x I_b w_b)
              + K eta + D etadot - Q_gravity,                     M(q) a + b(q, v) = Q,

(Kane, Ryan & Banerjee, "Dynamics of a cantilever beam attached to a moving base", J. Guidance
10(2), 1987; Sharf, "Geometrically non-linear beam element for dynamics simulation of multibody
systems", Int. J. Numer. Meth. Eng. 39, 1996). The model is exactly Lagrangian for its own
kinematics, so energy is conserved to integrator accuracy, and the centrifugal (geometric)
stiffening appears by itself through the foreshortening term: in a frame spinning at Omega the
centrifugal potential -1/2 Omega^2 sum m |r|^2 contains +Omega^2 sum m (R_hub + s) u_f, which is
the K_G(Omega) of the rotating-beam literature. No rate-dependent stiffness is added by hand.
Elastic force K eta (K = ``basis.stiffness``), modal damping D etadot (power etadot^T D etadot),
gravity as the sum of the point weights (exact potential).

The body's own quadrature (not ``basis.mass``) gives its inertia; when the basis was built with a
tip body (e.g. ``AnalyticBasis(..., tip_mass=...)``), give the same tip to the floating body.

Frame choices (what the basis's boundary conditions mean)
---------------------------------------------------------
- Root-attached frame (clamped beams, flexible links): clamped-free basis, ``s_ref = s_origin =
  0``; F is the root section's frame (the joint/link frame), v(0) = v'(0) = 0.
- Chord frame through two points (a beam held at both ends, S0): a basis with v(0) = v(L) = 0
  (e.g. pinned-pinned modes, plus any constraint modes with zero end displacement), ``s_ref =
  s_origin = L/2``; F's origin is at mid-span and its x axis runs through the two ends: S0's frame
  X = (x0, y0, theta) with eta(-L/2) = eta(L/2) = 0.
- Mean axes (Canavin & Likins, J. Spacecraft 14(12), 1977) are NOT implemented as such: their
  conditions are implicit, deformation-dependent constraints on the frame. To first order they are
  met by a free-free basis (elastic modes mass-orthogonal to the rigid ones) with ``s_origin =
  s_ref = L/2``, which this class supports; the remaining second-order coupling is kept exactly by
  the kinematics above, which is all the energy-consistent model needs.

Coordinates
-----------
Planar :class:`FloatingBeam`: q = (x, y, theta, eta), v = (xdot, ydot, thetadot, etadot) with the
translational velocity in WORLD axes; nq = nv = 3 + n; gravity default (0, -9.81) m/s^2.

Spatial :class:`FloatingBeam3D`: q = (p (3, world), quaternion (x, y, z, w: Pinocchio/Eigen
order), eta), v = (pdot (3, world), omega (3, in F's local axes), etadot); nq = 7 + n, nv = 6 + n;
``integrate``, ``difference``, ``neutral``; gravity default (0, 0, -9.81) m/s^2.

Terms (planar body): the sums over the mass points in M, bias and the potential energy are
polynomials in eta of degree <= 4; ``FloatingBeam(..., terms="invariants")`` (the default,
:data:`DEFAULT_TERMS`) evaluates them from modal inertia invariants precomputed once per basis
(:mod:`flexdyn.beam.invariants`: O(n^4) per evaluation, independent of the number of mass
points), ``terms="points"`` sums over the points at every call (O(P n^2), the reference). The
same model either way, equal to round-off (tests/test_invariants.py); the invariants are the
cheaper evaluation up to about 12-16 modes on 50-100 points (bench/results/floating.json).
The spatial body likewise (``FloatingBeam3D(..., terms=...)``): its mass-point sums from
:mod:`flexdyn.beam.spatial_invariants`; its tip body's rotary term (through the rpy map of
the tip slopes) and the torsional rotors are single rigid bodies added as they are.

Backends (planar body): ``FloatingBeam(..., backend="numba")`` (the default,
:data:`DEFAULT_BACKEND`) computes ``mass_matrix``, ``bias``, ``forward_dynamics`` and
``planar_terms`` with the compiled kernel :func:`flexdyn.beam.floating_kernels.beam_terms` (the
equations above, from the invariants or accumulated block by block over the mass points;
constants packed once at construction); ``backend="numpy"`` is the REFERENCE implementation
(vectorised numpy: :mod:`flexdyn.beam.invariants`, or the methods ``_kin``, ``_M``, ``_b``).
They agree to round-off (tests/test_kernels.py). The point functions and momentum always use
the numpy point code. The spatial body's ``backend="numba"`` (default) uses
:func:`flexdyn.beam.spatial_kernels.evaluate` (invariants; also the attachment points' poses,
Jacobians and Jdot v for the spatial assembly), tested against the numpy reference in
tests/test_spatial_compiled.py.

Point functions take the station ``s`` as a float [m] or as the name of a point registered with
``points=`` / ``add_point`` (precomputed shapes: no shape evaluation on the hot path). Arrays
returned by :func:`mass_matrix` and :func:`bias` are owned by ``data`` and overwritten by the next
call: copy them to keep them. SI units throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam import floating_kernels as _fk
from flexdyn.beam import invariants as _inv
from flexdyn.beam import spatial_invariants as _sinv
from flexdyn.beam import spatial_kernels as _sk
from flexdyn.beam.basis import ModalBasis, gauss_points
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnknownFrameError,
    check_nonnegative,
    check_shape,
)

Array = NDArray[np.float64]

__all__ = [
    "FloatingBeam", "FloatingBeam3D", "FloatingBeamData", "FloatingBeam3DData",
    "mass_matrix", "bias", "forward_dynamics", "kinetic_energy", "potential_energy",
    "dissipation_power", "momentum", "point_pose", "point_jacobian", "point_bias", "point_force",
    "foreshortening_matrices", "BACKENDS", "DEFAULT_BACKEND", "TERMS", "DEFAULT_TERMS",
]

BACKENDS = ("numpy", "numba")
DEFAULT_BACKEND = "numba"  # FloatingBeam(..., backend=...): "numpy" is the reference path
TERMS = ("invariants", "points")
DEFAULT_TERMS = "invariants"  # FloatingBeam(..., terms=...): "points" is the point-sum reference


def resolve_backend(backend: str | None, default: str | None = None) -> str:
    """``backend`` (None: ``default``, itself None: this module's :data:`DEFAULT_BACKEND` at call
    time) checked against :data:`BACKENDS` (NonPhysicalError naming the choices otherwise);
    shared by the beams and the planar assembly."""
    if backend is None:
        backend = DEFAULT_BACKEND if default is None else default
    if backend not in BACKENDS:
        raise NonPhysicalError(f"backend: expected one of {BACKENDS}, got {backend!r}",
                               name="backend", expected=BACKENDS, got=backend)
    return backend

def resolve_terms(terms: str | None) -> str:
    """``terms`` (None: this module's :data:`DEFAULT_TERMS` at call time) checked against
    :data:`TERMS` (NonPhysicalError naming the choices otherwise)."""
    if terms is None:
        terms = DEFAULT_TERMS
    if terms not in TERMS:
        raise NonPhysicalError(f"terms: expected one of {TERMS}, got {terms!r}",
                               name="terms", expected=TERMS, got=terms)
    return terms


_S_TOL = 1e-12  # relative slack on s outside [0, L] accepted as round-off
_CACHE_MAX = 64  # stations evaluated on the fly and kept (float s)


# --------------------------------------------------------------------------------------------
# shared precomputation
# --------------------------------------------------------------------------------------------

def foreshortening_matrices(basis: ModalBasis, s: ArrayLike, s_ref: float,
                            components: tuple[str, ...] = ("v", "w"),
                            order: int = 8) -> Array:
    """S(s) = int_{s_ref}^{s} sum_c phi_c'(x)^T phi_c'(x) dx for each station, shape (len(s), n, n).

    Signed integral (negative orientation for s < s_ref), done piecewise with ``order``-point
    Gauss rules on the pieces of [s_ref, s] cut at ``basis.breakpoints`` (exact for the cubic
    Hermite FEM shapes, spectrally accurate for analytic modes). u_f(s) = eta^T S(s) eta / 2.
    """
    sa = np.atleast_1d(np.asarray(s, dtype=float))
    xi, wi = np.polynomial.legendre.leggauss(int(order))
    bp = np.asarray(basis.breakpoints, dtype=float)
    nodes: list[Array] = []
    weights: list[Array] = []
    owner: list[Array] = []
    for k, sk in enumerate(sa):
        lo, hi = min(sk, s_ref), max(sk, s_ref)
        if hi <= lo:
            continue
        sign = 1.0 if sk >= s_ref else -1.0
        edges = np.concatenate(([lo], bp[(bp > lo) & (bp < hi)], [hi]))
        a, b = edges[:-1, None], edges[1:, None]
        nodes.append((0.5 * (a + b) + 0.5 * (b - a) * xi[None, :]).ravel())
        weights.append((sign * 0.5 * (b - a) * wi[None, :]).ravel())
        owner.append(np.full(nodes[-1].size, k))
    S = np.zeros((sa.size, basis.n, basis.n))
    if not nodes:
        return S
    x, w, o = np.concatenate(nodes), np.concatenate(weights), np.concatenate(owner)
    for comp in components:
        if comp not in basis.components:
            continue
        d = basis.shapes(x, comp, 1)
        np.add.at(S, o, np.einsum("k,ki,kj->kij", w, d, d))
    return S


@dataclass(frozen=True)
class _Stations:
    """Shape tables at P stations (read-only arrays)."""

    s: Array  # (P,)
    a: Array  # (P,) s - s_origin
    phi_v: Array  # (P, n)
    phi_w: Array  # (P, n)
    dphi_v: Array  # (P, n)  v'
    dphi_w: Array  # (P, n)  w'
    phi_t: Array  # (P, n)  twist
    S: Array  # (P, n, n)
    S_flat: Array  # (P * n, n)


def _stations(basis: ModalBasis, s: Array, s_ref: float, s_origin: float,
              components: tuple[str, ...], order: int,
              foreshortening: bool = True) -> _Stations:
    n = basis.n

    def shp(comp: str, d: int) -> Array:
        if comp in components and comp in basis.components:
            return np.ascontiguousarray(basis.shapes(s, comp, d), dtype=float)
        return np.zeros((s.size, n))

    fc = tuple(c for c in components if c in ("v", "w")) if foreshortening else ()
    S = foreshortening_matrices(basis, s, s_ref, fc, order)
    arrays = dict(s=s.copy(), a=s - s_origin, phi_v=shp("v", 0), phi_w=shp("w", 0),
                  dphi_v=shp("v", 1), dphi_w=shp("w", 1), phi_t=shp("phi", 0), S=S,
                  S_flat=S.reshape(s.size * n, n))
    for value in arrays.values():
        value.setflags(write=False)
    return _Stations(**arrays)


def _check_s(name: str, s: float, length: float) -> float:
    v = float(s)
    if not (-_S_TOL * length <= v <= length * (1.0 + _S_TOL)):
        raise NonPhysicalError(f"{name}: expected a station in [0, {length}] m, got {s!r}",
                               name=name, expected=f"[0, {length}]", got=s)
    return min(max(v, 0.0), length)


def _as_vector(name: str, value: ArrayLike, size: int) -> Array:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        check_shape(name, arr, (size,))
    if not math.isfinite(arr.sum()):  # NaN/inf propagate into the sum (|x| > 1e307 rejected too)
        raise NonPhysicalError(f"{name}: expected finite values, got {arr}", name=name,
                               expected="finite", got=arr)
    return arr


def _kvec(x: Array) -> Array:
    """x as a C-contiguous, writable float64 array (no copy when it already is one): the one
    array type the compiled kernels are specialised for."""
    if not (x.__class__ is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous
            and x.flags.writeable):
        x = np.array(x, dtype=np.float64, order="C")
    return x


def _solve(M: Array, rhs: Array) -> Array:
    try:
        return np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "mass matrix: expected non-singular M, got a singular one (spatial body without "
            "rotary inertia about its axis?)", expected="SPD", got="singular") from None


class _FloatingBase:
    """Construction shared by the planar and spatial bodies (see the module docstring)."""

    _components: tuple[str, ...] = ("v",)
    _dim = 2
    foreshortening = True  # S(s) kept (FloatingBeam(..., foreshortening=False) drops it)

    def __init__(self, basis: ModalBasis, *, s_ref: float = 0.0, s_origin: float = 0.0,
                 tip_mass: float = 0.0, tip_inertia: Any = 0.0, damping: ArrayLike | None = None,
                 gravity: ArrayLike | None = None, points: Mapping[str, float] | None = None,
                 quad_order: int | None = None,
                 line_density: Callable[[Array], Array] | None = None) -> None:
        if not isinstance(basis, ModalBasis):
            raise NonPhysicalError(f"basis: expected a ModalBasis, got {type(basis).__name__}",
                                   name="basis", expected="ModalBasis", got=type(basis).__name__)
        self.basis = basis
        self.props = basis.props
        self.n = int(basis.n)
        L = float(basis.length)
        self.length = L
        bp = np.asarray(basis.breakpoints, dtype=float)
        if bp.ndim != 1 or bp.size < 2 or abs(bp[0]) > _S_TOL * L or abs(bp[-1] - L) > _S_TOL * L:
            raise ShapeError(f"basis.breakpoints: expected a sorted array from 0 to L = {L}, "
                             f"got {bp}", name="breakpoints", expected=f"[0 .. {L}]", got=bp)
        if not any(c in basis.components for c in self._components):
            raise NonPhysicalError(f"basis.components: expected at least one of "
                                   f"{self._components}, got {basis.components}",
                                   name="components", expected=self._components,
                                   got=basis.components)
        self.s_ref = _check_s("s_ref", s_ref, L)
        self.s_origin = _check_s("s_origin", s_origin, L)
        self.tip_mass = check_nonnegative("tip_mass", tip_mass)
        n_int = bp.size - 1
        if quad_order is None:
            quad_order = max(6, -(-(2 * self.n + 12) // n_int))
        if int(quad_order) < 2:
            raise NonPhysicalError(f"quad_order: expected >= 2, got {quad_order}",
                                   name="quad_order", expected=">= 2", got=quad_order)
        self.quad_order = int(quad_order)

        K = np.asarray(basis.stiffness, dtype=float)
        check_shape("basis.stiffness", K, (self.n, self.n))
        self.K = K.copy()
        if damping is None:
            self.D: Array | None = None
        else:
            D = np.asarray(damping, dtype=float)
            check_shape("damping", D, (self.n, self.n))
            self.D = D.copy()
            self.D.setflags(write=False)
        self.K.setflags(write=False)
        g_default = np.zeros(self._dim)
        g_default[-1 if self._dim == 3 else 1] = -9.81
        self.gravity = (g_default if gravity is None
                        else _as_vector("gravity", gravity, self._dim).copy())
        self.gravity.setflags(write=False)

        # mass points: Gauss points of the beam, then the tip mass at s = L
        xg, wg = gauss_points(bp, self.quad_order)
        if line_density is None:
            dens = float(self.props.rhoA) * wg
        else:
            dens = np.asarray(line_density(xg), dtype=float).reshape(-1) * wg
            if dens.shape != wg.shape or not np.all(np.isfinite(dens)) or np.any(dens < 0):
                raise NonPhysicalError("line_density: expected finite values >= 0 [kg/m] at "
                                       f"the {wg.size} mass points, got {dens!r}",
                                       name="line_density", expected=">= 0", got=dens)
        s_pts = np.concatenate((xg, [L]))
        m_pts = np.concatenate((dens, [self.tip_mass]))
        self._mass_points = _stations(basis, s_pts, self.s_ref, self.s_origin,
                                      self._components, self.quad_order, self.foreshortening)
        self.m = m_pts
        self.m.setflags(write=False)
        self._gauss_w = wg
        self.mass_total = float(m_pts.sum())
        self._tip = _stations(basis, np.array([L]), self.s_ref, self.s_origin,
                              self._components, self.quad_order, self.foreshortening)
        self._points: dict[str, _Stations] = {}
        self._cache: dict[float, _Stations] = {}
        self._point_tables: dict[tuple, tuple] = {}  # stacked station tables for planar_terms
        for name, s in (points or {}).items():
            self.add_point(name, s)
        self._init_inertia(tip_inertia)

    def _init_inertia(self, tip_inertia: Any) -> None:
        raise NotImplementedError

    # -- dynamics shared by both bodies (subclasses give _kin, _M via _mass_at, _b) -------------
    def bias(self, data: Any, q: ArrayLike, v: ArrayLike) -> Array:
        """Velocity terms + K eta + D etadot - gravity force, (nv,): M a + bias = Q.

        Parameters
        ----------
        data : object
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates of the body.
        v : array_like, shape (nv,)
            Velocities of the body.
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        return self._b(data, q, v, self._kin(data, q))

    def forward_dynamics(self, data: Any, q: ArrayLike, v: ArrayLike, Q: ArrayLike) -> Array:
        """a = M^-1 (Q - bias), (nv,).

        Parameters
        ----------
        data : object
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates of the body.
        v : array_like, shape (nv,)
            Velocities of the body.
        Q : array_like, shape (nv,)
            Generalised force.
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        Q = _as_vector("Q", Q, self.nv)
        kin = self._kin(data, q)
        rhs = Q - self._b(data, q, v, kin)
        return _solve(self._mass_at(data, q, kin), rhs)

    # -- stations ---------------------------------------------------------------------------
    def add_point(self, name: str, s: float) -> str:
        """Register the material point ``s`` [m] under ``name`` (shapes precomputed once).

        Registering does not change the dynamics; returns ``name``.

        Parameters
        ----------
        name : str
            Name of the point.
        s : float
            Station [m] in [0, L].
        """
        s = _check_s(f"point {name!r}", s, self.length)
        self._points[str(name)] = _stations(self.basis, np.array([s]), self.s_ref,
                                            self.s_origin, self._components, self.quad_order,
                                            self.foreshortening)
        return str(name)

    @property
    def point_names(self) -> tuple[str, ...]:
        """Names of the registered points."""
        return tuple(self._points)

    def station(self, s: float | str) -> _Stations:
        """Shape tables of a registered point name or a station s [m] (cached).

        Parameters
        ----------
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        if isinstance(s, str):
            try:
                return self._points[s]
            except KeyError:
                raise UnknownFrameError(f"point: expected one of {sorted(self._points)}, got "
                                        f"{s!r}", frame=s, valid=sorted(self._points)) from None
        key = float(s)
        st = self._cache.get(key)
        if st is None:
            sv = _check_s("s", key, self.length)
            st = _stations(self.basis, np.array([sv]), self.s_ref, self.s_origin,
                           self._components, self.quad_order, self.foreshortening)
            if len(self._cache) >= _CACHE_MAX:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = st
        return st


# --------------------------------------------------------------------------------------------
# planar body
# --------------------------------------------------------------------------------------------

class FloatingBeamData:
    """Work arrays of a :class:`FloatingBeam` (allocate once with ``body.create_data()``)."""

    def __init__(self, body: FloatingBeam) -> None:
        nv, P, n = body.nv, body.m.size, body.n
        self.M = np.zeros((nv, nv))
        self.b = np.zeros(nv)
        self.Se = np.zeros((P, n))
        self.Sd = np.zeros((P, n))
        # point Jacobians in F axes, J[k, g] (k = x, y), translational columns = identity
        self.J = np.zeros((2, P, nv))
        self.J[0, :, 0] = 1.0
        self.J[1, :, 1] = 1.0
        self.J[1, :, 3:] = body._mass_points.phi_v
        self.Jf = self.J.reshape(2 * P, nv)
        self.mJ = np.zeros((2 * P, nv))
        self.c = np.zeros((2, P))
        # compiled-kernel work: point terms with no points (mass_matrix / bias)
        self.pose0 = np.zeros((0, 3))
        self.PJ0 = np.zeros((0, 3, nv))
        self.pbias0 = np.zeros((0, 3))
        self.v0 = np.zeros(nv)


class FloatingBeam(_FloatingBase):
    """Planar floating-frame beam (bending component ``"v"`` of the basis).

    Parameters
    ----------
    basis : ModalBasis
        Modal basis (its ``"v"`` component is used), n modes.
    s_ref : float
        Station [m] whose axial position is fixed in F (root 0 for a cantilever, L/2 for the
        chord frame).
    s_origin : float
        Station [m] at the frame origin (0: root frame, L/2: chord/mid-span frame).
    tip_mass : float
        Rigid tip mass [kg] at s = L.
    tip_inertia : float
        Rotary inertia [kg m^2] of the tip body about z at s = L; its angle is theta +
        v'(L).
    damping : ndarray, shape (n, n), optional
        (n, n) modal damping matrix D [N m s per unit eta], force -D etadot; None = 0.
    gravity : array_like, shape (2,)
        (2,) world gravity [m/s^2], default (0, -9.81).
    points : dict of str to float, optional
        {name: s} material points to precompute (attachments).
    quad_order : int, optional
        Gauss points per breakpoint interval (default max(6, ceil((2 n + 12) / n_int))).
    line_density : callable, optional
        ``line_density(x) -> (P,)`` mass per unit length [kg/m] at the stations x (P,) [m]
        (a beam whose section varies, e.g. with bonded patches, constant between the basis's
        breakpoints); None: the uniform ``basis.props.rhoA``.
    foreshortening : bool
        Keep the axial foreshortening u_f = eta^T S eta / 2 (default). False sets S = 0 (r =
        (s - s_origin, v)): the centrifugal stiffening disappears while the rotating-frame
        softening (-thetadot^2 r) stays. This flag exists only to demonstrate why the
        stiffening matters (the hub-spinup scenario); the model without it is wrong for
        rotating beams.
    terms : str, optional
        How the sums over the mass points are evaluated (:data:`TERMS`; None:
        :data:`DEFAULT_TERMS`): ``"invariants"`` from the modal inertia invariants computed
        once (:mod:`flexdyn.beam.invariants`: polynomial in eta, O(n^4) per evaluation),
        ``"points"`` by summing over the mass points at every call (O(P n^2), the
        reference). The same model either way (equal to round-off); the point functions are
        not affected.

    backend : str, optional
        ``"numba"`` (compiled kernels) or ``"numpy"`` (the reference path); None: the
        package default.
    **kwargs
        ``s_ref``, ``s_origin``, ``tip_mass``, ``tip_inertia``, ``damping``, ``gravity``,
        ``points``, ``quad_order`` and ``line_density`` above (shared with :class:`FloatingBeam3D`).

    Notes
    -----
    Coordinates: q = (x, y, theta, eta), v = qdot (translational velocity in world axes);
    ``nq = nv = 3 + n``. Equations: module docstring.
    """

    _components = ("v",)
    _dim = 2

    def __init__(self, basis: ModalBasis, *, foreshortening: bool = True,
                 backend: str | None = None, terms: str | None = None, **kwargs: Any) -> None:
        self.backend = resolve_backend(backend)
        self.terms = resolve_terms(terms)
        self.foreshortening = bool(foreshortening)
        super().__init__(basis, **kwargs)
        mp = self._mass_points
        self.invariants: _inv.PlanarInvariants | None = (
            _inv.planar_invariants(self.m, mp.a, mp.phi_v, mp.S, self._C_const)
            if self.terms == "invariants" else None)
        # constants of the compiled kernels, packed once (one flat float64 array)
        self._kc = self.kernel_constants()
        self._kpt0 = _fk.pack_points(np.zeros((0, self.n, self.n)), np.zeros(0),
                                     np.zeros((0, self.n)), np.zeros((0, self.n)))

    def _init_inertia(self, tip_inertia: Any) -> None:
        self.tip_inertia = check_nonnegative("tip_inertia", tip_inertia)
        self.nq = self.nv = 3 + self.n
        j_ang = np.concatenate(([0.0, 0.0, 1.0], self._tip.dphi_v[0]))  # tip angle rate row
        self._C_const = self.tip_inertia * np.outer(j_ang, j_ang)
        self._m2 = np.tile(self.m, 2)[:, None]
        self._m2flat = np.tile(self.m, 2)

    def create_data(self) -> FloatingBeamData:
        """Work arrays for this body."""
        return FloatingBeamData(self)

    def neutral(self) -> Array:
        """Zero configuration (nq,)."""
        return np.zeros(self.nq)

    def integrate(self, q: ArrayLike, dv: ArrayLike) -> Array:
        """q + dv (the planar configuration space is a vector space), (nq,).

        Parameters
        ----------
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        dv : array_like, shape (nv,)
            Increment of the coordinates.
        """
        return _as_vector("q", q, self.nq) + _as_vector("dv", dv, self.nv)

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Array:
        """q1 - q0, (nv,).

        Parameters
        ----------
        q0 : array_like, shape (nq,)
            Start configuration.
        q1 : array_like, shape (nq,)
            End configuration.
        """
        return _as_vector("q1", q1, self.nq) - _as_vector("q0", q0, self.nq)

    # -- kernels ----------------------------------------------------------------------------
    def _kin(self, data: FloatingBeamData, q: Array) -> tuple[Array, Array, Array, float, float]:
        """Se = S eta (P, n), point coordinates in F (rx, ry) (P,), cos and sin of theta; fills
        the F-axes point Jacobians data.J (columns: identity, E r, B = (-S eta, Phi))."""
        mp = self._mass_points
        eta = q[3:]
        Se = np.matmul(mp.S_flat, eta, out=data.Se.reshape(-1)).reshape(mp.s.size, self.n)
        rx = mp.a - 0.5 * (Se @ eta)
        ry = mp.phi_v @ eta
        J = data.J
        J[0, :, 2] = -ry
        J[1, :, 2] = rx
        np.negative(Se, out=J[0, :, 3:])
        return Se, rx, ry, math.cos(q[2]), math.sin(q[2])

    def _M(self, data: FloatingBeamData, kin: tuple) -> Array:
        """M = T (sum_g m_g J_g^T J_g + tip rotary) T^T, T = diag(R, I)."""
        c, s = kin[3], kin[4]
        np.multiply(self._m2, data.Jf, out=data.mJ)
        M = np.matmul(data.Jf.T, data.mJ, out=data.M)
        M += self._C_const
        R = np.array([[c, -s], [s, c]])
        M[0:2, 2:] = R @ M[0:2, 2:]
        M[2:, 0:2] = M[0:2, 2:].T
        return M

    def _b(self, data: FloatingBeamData, q: Array, v: Array, kin: tuple,
           gravity: bool = True, elastic: bool = True) -> Array:
        mp = self._mass_points
        Se, rx, ry, c, s = kin
        etad, thd = v[3:], v[2]
        Sd = np.matmul(mp.S_flat, etad, out=data.Sd.reshape(-1)).reshape(mp.s.size, self.n)
        rd = data.J[:, :, 3:] @ etad  # (2, P) F-axes deformation velocity
        # classical acceleration bias of the points in F axes: 2 thd E rdot - thd^2 r + Bdot etad
        ca = data.c
        ca[0] = (-2.0 * thd) * rd[1] - (thd * thd) * rx - Sd @ etad
        ca[1] = (2.0 * thd) * rd[0] - (thd * thd) * ry
        if gravity:
            g = self.gravity
            ca[0] -= c * g[0] + s * g[1]  # R^T g
            ca[1] -= -s * g[0] + c * g[1]
        b = np.matmul(self._m2flat * ca.reshape(-1), data.Jf, out=data.b)
        b0 = b[0]
        b[0] = c * b0 - s * b[1]
        b[1] = s * b0 + c * b[1]
        if elastic:
            b[3:] += self.K @ q[3:]
            if self.D is not None:
                b[3:] += self.D @ etad
        return b

    # -- compiled path (backend "numba"; the numpy methods above are the reference) ----------
    def kernel_constants(self, Madd: Array | None = None, badd: Array | None = None) -> Array:
        """The body's constants packed for the compiled kernels
        (:func:`flexdyn.beam.floating_kernels.pack_body`); ``Madd`` (nv, nv) and ``badd``
        (nv,) are constant terms added to M and bias (e.g. a rigid hub on the frame).

        Parameters
        ----------
        Madd : ndarray, shape (nv, nv), optional
            Constant mass added to M [kg, kg m, kg m^2].
        badd : ndarray, shape (nv,), optional
            Constant force added to the bias [N, N m].
        """
        if self.invariants is not None:
            return _fk.pack_invariants(self.invariants, self.K, self.D, self.gravity, Madd,
                                       badd)
        mp = self._mass_points
        return _fk.pack_body(mp.S, mp.a, self.m, mp.phi_v, self._C_const, self.K, self.D,
                             self.gravity, Madd, badd)

    def _numpy_M(self, data: FloatingBeamData, q: Array) -> Array:
        """Reference M into data.M (invariants or point sums, as ``terms`` says)."""
        if self.invariants is None:
            return self._M(data, self._kin(data, q))
        data.M[...] = _inv.mass_matrix(self.invariants, q)
        return data.M

    def _numpy_b(self, data: FloatingBeamData, q: Array, v: Array) -> Array:
        """Reference bias into data.b (invariants or point sums, as ``terms`` says)."""
        if self.invariants is None:
            return self._b(data, q, v, self._kin(data, q))
        data.b[...] = _inv.bias(self.invariants, q, v, self.gravity, self.K, self.D)
        return data.b

    def point_tables(self, points: tuple[str | float, ...]) -> Array:
        """Kernel table of the points (stations or registered names), cached per tuple
        (:func:`flexdyn.beam.floating_kernels.pack_points`).

        Parameters
        ----------
        points : tuple of float or str
            Stations s [m] or registered point names.
        """
        key = tuple(points)
        tab = self._point_tables.get(key)
        if tab is None:
            sts = [self.station(p) for p in key]
            P, n = len(sts), self.n
            a = np.array([st.a[0] for st in sts])
            S = np.array([st.S[0] for st in sts]).reshape(P, n, n)
            phi = np.array([st.phi_v[0] for st in sts]).reshape(P, n)
            dphi = np.array([st.dphi_v[0] for st in sts]).reshape(P, n)
            tab = (a, S, phi, dphi, _fk.pack_points(S, a, phi, dphi))
            self._point_tables[key] = tab
        return tab[4]

    def fill_terms(self, q: Array, v: Array, off: int, M: Array, b: Array, kp: int,
                   pose: Array, PJ: Array, pbias: Array, table: Array) -> None:
        """Compiled planar terms written in place (:func:`floating_kernels.beam_terms`, the
        equations of :meth:`planar_terms`): the body's coordinates are q[off:off + nv],
        v[off:off + nv] (float64, C-contiguous, writable, not validated: hot path);
        M[off:, off:] block, b[off:] and for point k of ``table`` (:meth:`point_tables`)
        pose[kp + k] (3,), PJ[kp + k, :, off:off + nv], pbias[kp + k] (3,).

        Parameters
        ----------
        q : ndarray
            Stacked coordinates of the assembly; the body's are q[off:off + nv].
        v : ndarray
            Stacked velocities of the assembly.
        off : int
            Offset of the body's coordinates in q, v, M and b.
        M : ndarray, shape (N, N)
            Stacked mass matrix; the body's block is written.
        b : ndarray, shape (N,)
            Stacked bias; the body's rows are written.
        kp : int
            Index of the body's first point in pose, PJ and pbias.
        pose : ndarray, shape (K, 3)
            Point poses (x, y, angle), written.
        PJ : ndarray, shape (K, 3, N)
            Point Jacobians, written in the body's columns.
        pbias : ndarray, shape (K, 3)
            Point Jdot v, written.
        table : ndarray
            Point table of :meth:`point_tables`.
        """
        _fk.beam_terms(q, v, self._kc, table, off, kp, M, b, pose, PJ, pbias)

    def _kernel(self, data: FloatingBeamData, q: Array, v: Array) -> None:
        _fk.beam_terms(_kvec(q), _kvec(v), self._kc, self._kpt0, 0, 0, data.M, data.b,
                       data.pose0, data.PJ0, data.pbias0)

    def bias(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike) -> Array:
        """Velocity terms + K eta + D etadot - gravity force, (nv,): M a + bias = Q.

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        v : array_like, shape (nv,)
            Velocities (xdot, ydot [m/s] world axes, thetadot [rad/s], etadot).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        if self.backend == "numpy":
            return self._numpy_b(data, q, v)
        self._kernel(data, q, v)
        return data.b

    def forward_dynamics(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike,
                         Q: ArrayLike) -> Array:
        """a = M^-1 (Q - bias), (nv,).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        v : array_like, shape (nv,)
            Velocities (xdot, ydot [m/s] world axes, thetadot [rad/s], etadot).
        Q : array_like, shape (nv,)
            Generalised force [N, N, N m, per unit eta].
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        Q = _as_vector("Q", Q, self.nv)
        if self.backend == "numpy":
            rhs = Q - self._numpy_b(data, q, v)
            return _solve(self._numpy_M(data, q), rhs)
        self._kernel(data, q, v)
        return _solve(data.M, Q - data.b)

    def mass_matrix(self, data: FloatingBeamData, q: ArrayLike) -> Array:
        """Mass matrix M(q), shape (nv, nv), symmetric positive definite (owned by
        ``data``).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        """
        q = _as_vector("q", q, self.nq)
        if self.backend == "numpy":
            return self._numpy_M(data, q)
        self._kernel(data, q, data.v0)
        return data.M

    def _mass_at(self, data: FloatingBeamData, q: Array, kin: Any) -> Array:
        return self._M(data, kin)

    def kinetic_energy(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike) -> float:
        """Kinetic energy T = v^T M(q) v / 2 [J].

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        v : array_like, shape (nv,)
            Velocities (xdot, ydot [m/s] world axes, thetadot [rad/s], etadot).
        """
        v = _as_vector("v", v, self.nv)
        return 0.5 * float(v @ self.mass_matrix(data, q) @ v)

    def potential_energy(self, data: FloatingBeamData, q: ArrayLike) -> float:
        """Potential energy V = -sum m_g gravity . p_g + eta^T K eta / 2 [J] (gravity zero
        at the world origin).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        """
        q = _as_vector("q", q, self.nq)
        if self.invariants is not None:
            return _inv.potential_energy(self.invariants, q, self.gravity, self.K)
        Se, rx, ry, c, s = self._kin(data, q)
        m = self.m
        cx, cy = m @ rx, m @ ry
        px = c * cx - s * cy + self.mass_total * q[0]
        py = s * cx + c * cy + self.mass_total * q[1]
        eta = q[3:]
        return float(-(self.gravity[0] * px + self.gravity[1] * py) + 0.5 * eta @ self.K @ eta)

    def momentum(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike) -> tuple[Array, float]:
        """Linear momentum (2,) [kg m/s] in world axes and angular momentum about the world
        origin (z) [kg m^2/s].

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        v : array_like, shape (nv,)
            Velocities (xdot, ydot [m/s] world axes, thetadot [rad/s], etadot).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        mp, m = self._mass_points, self.m
        Se, rx, ry, c, s = self._kin(data, q)
        R = np.array([[c, -s], [s, c]])
        etad, thd = v[3:], v[2]
        vx = -thd * ry - Se @ etad  # F-axes velocity of the points relative to the origin
        vy = thd * rx + mp.phi_v @ etad
        pos = q[:2, None] + R @ np.vstack((rx, ry))  # (2, P)
        vel = v[:2, None] + R @ np.vstack((vx, vy))
        lin = vel @ m
        ang = float(m @ (pos[0] * vel[1] - pos[1] * vel[0]))
        ang += self.tip_inertia * (thd + self._tip.dphi_v[0] @ etad)
        return lin, ang

    # -- points -----------------------------------------------------------------------------
    def _point_kin(self, st: _Stations, q: Array) -> tuple[Array, float, float, Array]:
        eta = q[3:]
        Se = st.S[0] @ eta
        rx = st.a[0] - 0.5 * Se @ eta
        ry = st.phi_v[0] @ eta
        c, s = np.cos(q[2]), np.sin(q[2])
        return Se, rx, ry, np.array([[c, -s], [s, c]])

    def point_pose(self, data: FloatingBeamData, q: ArrayLike, s: float | str) -> Array:
        """Pose (x [m], y [m], theta + v'(s) [rad]) of the material point s, shape (3,).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        st = self.station(s)
        _, rx, ry, R = self._point_kin(st, q)
        out = np.empty(3)
        out[:2] = q[:2] + R @ np.array([rx, ry])
        out[2] = q[2] + st.dphi_v[0] @ q[3:]
        return out

    def point_jacobian(self, data: FloatingBeamData, q: ArrayLike, s: float | str) -> Array:
        """Jacobian of the material point s, shape (3, nv): rows (xdot, ydot, angle rate) in
        world axes.

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        st = self.station(s)
        Se, rx, ry, R = self._point_kin(st, q)
        J = np.zeros((3, self.nv))
        J[0, 0] = J[1, 1] = 1.0
        J[0:2, 2] = R @ np.array([-ry, rx])
        J[0:2, 3:] = R @ np.vstack((-Se, st.phi_v[0]))
        J[2, 2] = 1.0
        J[2, 3:] = st.dphi_v[0]
        return J

    def point_bias(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike,
                   s: float | str) -> Array:
        """Jdot v of the material point s, shape (3,) [m/s^2, m/s^2, rad/s^2] (rows as
        :meth:`point_jacobian`).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        v : array_like, shape (nv,)
            Velocities (xdot, ydot [m/s] world axes, thetadot [rad/s], etadot).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        st = self.station(s)
        Se, rx, ry, R = self._point_kin(st, q)
        etad, thd = v[3:], v[2]
        rdx, rdy = -(Se @ etad), st.phi_v[0] @ etad
        sds = etad @ st.S[0] @ etad
        out = np.zeros(3)
        out[:2] = R @ np.array([-2.0 * thd * rdy - thd * thd * rx - sds,
                                2.0 * thd * rdx - thd * thd * ry])
        return out

    def point_force(self, data: FloatingBeamData, q: ArrayLike, s: float | str,
                    wrench: ArrayLike) -> Array:
        """Generalised force J(s)^T wrench, shape (nv,), of a wrench applied at the material
        point s.

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        wrench : array_like, shape (3,)
            (fx [N], fy [N], mz [N m]) in world axes.
        """
        w = _as_vector("wrench", wrench, 3)
        return self.point_jacobian(data, q, s).T @ w

    def planar_terms(self, data: FloatingBeamData, q: Array, v: Array,
                     points: tuple[str | float, ...]) -> tuple[Array, Array, list[tuple]]:
        """M (a copy), bias (a copy) and, per point, (point_pose, point_jacobian, point_bias),
        sharing one evaluation of the kinematics and vectorised over the points: the
        assembly's hot path. Same values as the separate methods (tested); q, v of shapes
        (nq,), (nv,) are not re-validated here. Backend "numba": one compiled pass
        (:meth:`fill_terms`); "numpy": the reference below.

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : ndarray, shape (nq,)
            Coordinates (x, y, theta, eta).
        v : ndarray, shape (nv,)
            Velocities.
        points : tuple of float or str
            Stations s [m] or registered point names.
        """
        if self.backend != "numpy":
            tables = self.point_tables(points)
            P = len(self._point_tables[tuple(points)][0])
            pose = np.empty((P, 3))
            J = np.empty((P, 3, self.nv))
            bias = np.empty((P, 3))
            self.fill_terms(_kvec(q), _kvec(v), 0, data.M, data.b, 0, pose, J, bias, tables)
            return (data.M.copy(), data.b.copy(),
                    [(pose[k], J[k], bias[k]) for k in range(P)])
        M = self._numpy_M(data, q).copy()
        b = self._numpy_b(data, q, v).copy()
        key = tuple(points)
        self.point_tables(key)
        a, S, phi, dphi = self._point_tables[key][:4]
        eta, etad, thd = q[3:], v[3:], v[2]
        c, s_ = math.cos(q[2]), math.sin(q[2])
        P = a.size
        Se = S @ eta  # (P, n)
        Sd = S @ etad
        rx = a - 0.5 * (Se @ eta)
        ry = phi @ eta
        pose = np.empty((P, 3))
        pose[:, 0] = q[0] + c * rx - s_ * ry
        pose[:, 1] = q[1] + s_ * rx + c * ry
        pose[:, 2] = q[2] + dphi @ eta
        J = np.zeros((P, 3, self.nv))
        J[:, 0, 0] = J[:, 1, 1] = J[:, 2, 2] = 1.0
        J[:, 0, 2] = -c * ry - s_ * rx
        J[:, 1, 2] = -s_ * ry + c * rx
        J[:, 0, 3:] = -c * Se - s_ * phi
        J[:, 1, 3:] = -s_ * Se + c * phi
        J[:, 2, 3:] = dphi
        rdx, rdy = -(Se @ etad), phi @ etad
        sds = Sd @ etad
        bx = -2.0 * thd * rdy - thd * thd * rx - sds
        by = 2.0 * thd * rdx - thd * thd * ry
        bias = np.zeros((P, 3))
        bias[:, 0] = c * bx - s_ * by
        bias[:, 1] = s_ * bx + c * by
        return M, b, [(pose[k], J[k], bias[k]) for k in range(P)]

    def orbital_terms(self, data: FloatingBeamData, q: ArrayLike, v: ArrayLike,
                      n: float) -> tuple[Array, float]:
        """Generalised force of Hill's (Clohessy-Wiltshire) field on the mass points and its
        potential, in the orbiting frame of a circular orbit of rate n (x radial, y along-track;
        :mod:`flexdyn.assembly.platform`): per unit mass f = (3 n^2 x + 2 n ydot, -2 n xdot)
        (tidal + centrifugal, and Coriolis, which does no work), potential -3/2 n^2 x^2.

            Q = sum_k m_k J_k^T f_k,   V = -3/2 n^2 sum_k m_k x_k^2

        over the body's mass points (Gauss points and the tip mass; the tip body's rotary
        inertia is taken as isotropic in the plane, so it feels no tidal moment).

        Parameters
        ----------
        data : FloatingBeamData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (x [m], y [m], theta [rad], eta) in the orbiting frame.
        v : array_like, shape (nv,)
            Velocities relative to the orbiting frame.
        n : float
            Orbit rate [rad/s].

        Returns
        -------
        Q : ndarray, shape (nv,)
            Generalised force [N, N m, modal].
        V : float
            Potential [J].
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        _, rx, ry, c, s = self._kin(data, q)
        R = np.array([[c, -s], [s, c]])
        JF = data.J[:, :, 2:]  # F axes, columns theta, eta
        P, k = JF.shape[1], JF.shape[2]
        Jw = (R @ JF.reshape(2, P * k)).reshape(2, P, k)  # world axes
        x = q[0] + c * rx - s * ry
        vel = v[:2, None] + Jw @ v[2:]  # (2, P)
        fx = self.m * (3.0 * n * n * x + 2.0 * n * vel[1])
        fy = self.m * (-2.0 * n * vel[0])
        Q = np.empty(self.nv)
        Q[0], Q[1] = fx.sum(), fy.sum()
        Q[2:] = fx @ Jw[0] + fy @ Jw[1]
        return Q, float(-1.5 * n * n * (self.m @ (x * x)))


# --------------------------------------------------------------------------------------------
# spatial body
# --------------------------------------------------------------------------------------------

class FloatingBeam3DData:
    """Work arrays of a :class:`FloatingBeam3D` (allocate once with ``body.create_data()``)."""

    def __init__(self, body: FloatingBeam3D) -> None:
        nv, P, n = body.nv, body.m.size, body.n
        self.M = np.zeros((nv, nv))
        self.b = np.zeros(nv)
        self.Se = np.zeros((P, n))
        self.Sd = np.zeros((P, n))
        self.r = np.zeros((3, P))
        # point Jacobians in F axes, J[k, g] (k = x, y, z), translational columns = identity
        self.J = np.zeros((3, P, nv))
        for k in range(3):
            self.J[k, :, k] = 1.0
        self.J[1, :, 6:] = body._mass_points.phi_v
        self.J[2, :, 6:] = body._mass_points.phi_w
        self.Jf = self.J.reshape(3 * P, nv)
        self.mJ = np.zeros((3 * P, nv))
        # compiled-kernel outputs (M and b shared with the numpy path), no points
        self.work = _sk.Beam3DWork(M=self.M, b=self.b, oMp=np.zeros((0, 4, 4)),
                                   J=np.zeros((0, 6, nv)), Jdv=np.zeros((0, 6)),
                                   R=np.zeros((3, 3)), scratch=_sk.beam3d_scratch(n))


def _skew(x: Array) -> Array:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


class FloatingBeam3D(_FloatingBase):
    """Spatial floating-frame beam: bending v (x-y), w (x-z) and twist phi of the basis.

    Parameters
    ----------
    basis : ModalBasis
        Modal basis (components ``"v"``, ``"w"``, ``"phi"`` used when present), n modes.
    s_ref : float
        Station [m] whose axial position is fixed in F.
    s_origin : float
        Station [m] at the frame origin.
    tip_mass : float
        Rigid tip mass [kg] at s = L.
    tip_inertia : float or array_like
        Rotary inertia of the tip body about s = L in the tip section's axes: a float
        (isotropic J I3), (3,) principal moments or a (3, 3) symmetric tensor [kg m^2]. The
        tip section rotates by R_F R_local(phi, -w', v') (module docstring).
    damping : ndarray, shape (n, n), optional
        Modal damping matrix D; None = 0.
    gravity : array_like, shape (3,), optional
        World gravity [m/s^2], default (0, 0, -9.81).
    points : dict of str to float, optional
        {name: s} material points to precompute (attachments).
    quad_order : int, optional
        Gauss points per breakpoint interval.
    backend : {"numba", "numpy"} or None, optional
        ``"numba"``: ``mass_matrix``, ``bias``, ``forward_dynamics`` and the
        assembly's terms from the compiled kernel :func:`flexdyn.beam.spatial_kernels.evaluate`
        (invariants); ``"numpy"`` the reference. None: :data:`DEFAULT_BACKEND`.
    terms : {"invariants", "points"} or None, optional
        The mass-point sums of the numpy reference path from the modal inertia invariants
        (``"invariants"``, :mod:`flexdyn.beam.spatial_invariants`) or summed over the points
        (``"points"``); the same model to round-off. None: :data:`DEFAULT_TERMS`.
    **kwargs
        ``s_ref``, ``s_origin``, ``tip_mass``, ``tip_inertia``, ``damping``, ``gravity``,
        ``points``, ``quad_order`` above, passed to the shared floating-beam constructor.

    Notes
    -----
    The slices' polar inertia rhoIp w_g (``props.rhoIp``; 0 when the properties have none) acts
    about F's x axis with angular velocity omega_x + phi_dot; with no torsion and no rhoIp the
    mass matrix is singular about the beam axis (fine inside an assembly that fixes that spin).

    Coordinates: q = (p, quaternion xyzw, eta) (nq = 7 + n), v = (pdot world, omega local,
    etadot) (nv = 6 + n).
    """

    _components = ("v", "w", "phi")
    _dim = 3

    def __init__(self, basis: ModalBasis, *, backend: str | None = None,
                 terms: str | None = None, **kwargs: Any) -> None:
        self.backend = resolve_backend(backend)
        self.terms = resolve_terms(terms)
        super().__init__(basis, **kwargs)
        mp = self._mass_points
        self._kinv = _sinv.spatial_invariants(self.m, mp.a, mp.phi_v, mp.phi_w, mp.S)
        self.invariants: _sinv.SpatialInvariants | None = (
            self._kinv if self.terms == "invariants" else None)
        self._kspecs: dict[tuple, _sk.Beam3DSpec] = {}

    def kernel_spec(self, points: tuple[str | float, ...] = ()) -> _sk.Beam3DSpec:
        """The packed constants of the compiled kernel with the attachment ``points``
        (registered names or stations s [m]), cached per tuple.

        Parameters
        ----------
        points : tuple of str or float, optional
            Attachment points: names registered in ``points`` at construction or stations
            s [m] along the beam; their poses and Jacobians are evaluated by the kernel.
        """
        key = tuple(points)
        spec = self._kspecs.get(key)
        if spec is not None:
            return spec
        n = self.n
        sts = [self.station(p) for p in key]
        P = len(sts)

        def frozen(x: ArrayLike) -> Array:
            a = np.ascontiguousarray(np.array(x, dtype=np.float64))
            a.setflags(write=False)
            return a

        spec = _sk.Beam3DSpec(
            inv=self._kinv, C=frozen(self._C_const), K=frozen(self.K),
            D=frozen(np.zeros((n, n)) if self.D is None else self.D),
            gravity=frozen(self.gravity), rotor=frozen(np.r_[self.rotor_inertia, self._ipPhi]),
            tip_inertia=frozen(self.tip_inertia), tip_psi=frozen(self._tip_Psi),
            pa=frozen([st.a[0] for st in sts]),
            pS=frozen(np.array([st.S[0] for st in sts]).reshape(P, n, n)),
            pphi=frozen(np.array([[st.phi_v[0], st.phi_w[0]] for st in sts]).reshape(P, 2, n)),
            ppsi=frozen(np.array([[st.phi_t[0], -st.dphi_w[0], st.dphi_v[0]] for st in sts]
                                 ).reshape(P, 3, n)))
        self._kspecs[key] = spec
        return spec

    def _kernel(self, data: FloatingBeam3DData, q: Array, v: Array, what: int) -> None:
        _sk.evaluate(self.kernel_spec(), data.work, _kvec(q), _kvec(v), what)

    def _init_inertia(self, tip_inertia: Any) -> None:
        J = np.asarray(tip_inertia, dtype=float)
        if J.ndim == 0:
            check_nonnegative("tip_inertia", float(J))
            J = float(J) * np.eye(3)
        elif J.shape == (3,):
            for k in range(3):
                check_nonnegative(f"tip_inertia[{k}]", J[k])
            J = np.diag(J)
        else:
            check_shape("tip_inertia", J, (3, 3))
            if not np.allclose(J, J.T, rtol=1e-12, atol=0.0) or np.linalg.eigvalsh(J).min() < 0:
                raise NonPhysicalError("tip_inertia: expected a symmetric positive semi-definite "
                                       f"3x3 tensor, got {J.tolist()}", name="tip_inertia",
                                       expected="symmetric PSD", got=J)
        self.tip_inertia = J.copy()
        self.tip_inertia.setflags(write=False)
        self._has_tip_rot = bool(np.any(J != 0.0))
        t = self._tip
        self._tip_Psi = np.vstack((t.phi_t[0], -t.dphi_w[0], t.dphi_v[0]))  # (3, n)
        self.nq, self.nv = 7 + self.n, 6 + self.n
        rhoIp = float(self.props.rhoIp) if self.props.rhoIp is not None else 0.0
        ip = rhoIp * self._gauss_w  # (G,)
        phi_t = self._mass_points.phi_t[:-1]
        self.rotor_inertia = float(ip.sum())
        self._ipPhi = ip @ phi_t  # (n,)
        C = np.zeros((self.nv, self.nv))  # torsional rotors: J_rot = e_x^T [0, I3, e_x phi]
        C[3, 3] = self.rotor_inertia
        C[3, 6:] = C[6:, 3] = self._ipPhi
        C[6:, 6:] = phi_t.T @ (ip[:, None] * phi_t)
        self._C_const = C
        self._m3 = np.tile(self.m, 3)[:, None]
        self._m3flat = np.tile(self.m, 3)

    def create_data(self) -> FloatingBeam3DData:
        """Work arrays for this body."""
        return FloatingBeam3DData(self)

    # -- configuration space ----------------------------------------------------------------
    def neutral(self) -> Array:
        """Identity configuration: p = 0, quaternion (0, 0, 0, 1), eta = 0; shape (nq,)."""
        q = np.zeros(self.nq)
        q[6] = 1.0
        return q

    def rotation(self, q: ArrayLike) -> Array:
        """Frame rotation R (3, 3) of the (normalised) quaternion q[3:7] (x, y, z, w).

        Parameters
        ----------
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        """
        quat = np.asarray(q, dtype=float)[3:7]
        nrm = float(np.sqrt(quat @ quat))
        if not (nrm > 1e-12 and np.isfinite(nrm)):
            raise NonPhysicalError(f"quaternion: expected a non-zero finite quaternion, got {quat}",
                                   name="quaternion", expected="|q| > 0", got=quat)
        return pin.Quaternion(quat / nrm).toRotationMatrix()

    def integrate(self, q: ArrayLike, dv: ArrayLike) -> Array:
        """q (+) dv: p + dp (world), R exp3(domega) (local), eta + deta; shape (nq,).

        Parameters
        ----------
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        dv : array_like, shape (nv,)
            Tangent increment (dp world, domega frame axes, deta).
        """
        q = _as_vector("q", q, self.nq)
        dv = _as_vector("dv", dv, self.nv)
        out = np.empty(self.nq)
        out[:3] = q[:3] + dv[:3]
        R = self.rotation(q) @ pin.exp3(dv[3:6])
        quat = pin.Quaternion(R)
        quat.normalize()
        out[3:7] = quat.coeffs()
        out[7:] = q[7:] + dv[6:]
        return out

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Array:
        """dv with integrate(q0, dv) = q1: (p1 - p0, log3(R0^T R1), eta1 - eta0); (nv,).

        Parameters
        ----------
        q0 : array_like, shape (nq,)
            Start configuration.
        q1 : array_like, shape (nq,)
            End configuration.
        """
        q0 = _as_vector("q0", q0, self.nq)
        q1 = _as_vector("q1", q1, self.nq)
        out = np.empty(self.nv)
        out[:3] = q1[:3] - q0[:3]
        out[3:6] = pin.log3(self.rotation(q0).T @ self.rotation(q1))
        out[6:] = q1[7:] - q0[7:]
        return out

    # -- kernels ----------------------------------------------------------------------------
    def _kin(self, data: FloatingBeam3DData, q: Array) -> tuple[Array, Array, Array]:
        """Se = S eta (P, n), point coordinates r in F (3, P), R; fills the F-axes point
        Jacobians data.J (columns: identity, -[r]x, B = (-S eta, Phi_v, Phi_w))."""
        mp = self._mass_points
        eta = q[7:]
        Se = np.matmul(mp.S_flat, eta, out=data.Se.reshape(-1)).reshape(mp.s.size, self.n)
        r = data.r
        r[0] = mp.a - 0.5 * (Se @ eta)
        r[1] = mp.phi_v @ eta
        r[2] = mp.phi_w @ eta
        J = data.J
        J[0, :, 4] = r[2]
        J[0, :, 5] = -r[1]
        J[1, :, 3] = -r[2]
        J[1, :, 5] = r[0]
        J[2, :, 3] = r[1]
        J[2, :, 4] = -r[0]
        np.negative(Se, out=J[0, :, 6:])
        return Se, r, self.rotation(q)

    def _tip_rot(self, q: Array, v: Array | None) -> tuple[Array, Array, Array, Array, Array]:
        """Tip section: rpy angles, Psi (3, n), R_local, E (rpy Jacobian, F axes), rpy rate."""
        Psi = self._tip_Psi
        th = Psi @ q[7:]
        E = pin.rpy.computeRpyJacobian(th, pin.WORLD)
        thd = Psi @ v[6:] if v is not None else np.zeros(3)
        return th, Psi, pin.rpy.rpyToMatrix(th), E, thd

    def _M(self, data: FloatingBeam3DData, q: Array, kin: tuple) -> Array:
        """M = T (sum_g m_g J_g^T J_g + rotors + tip) T^T, T = diag(R, I)."""
        R = kin[2]
        if self.invariants is not None:
            M = data.M
            M[...] = _sinv.frame_sums(self.invariants, q[7:], np.zeros(self.n), np.zeros(3),
                                      np.zeros(3))[0]
        else:
            np.multiply(self._m3, data.Jf, out=data.mJ)
            M = np.matmul(data.Jf.T, data.mJ, out=data.M)
        M += self._C_const
        if self._has_tip_rot:
            _, Psi, Rl, E, _ = self._tip_rot(q, None)
            IF = Rl @ self.tip_inertia @ Rl.T
            EP = E @ Psi
            IEP = IF @ EP
            M[3:6, 3:6] += IF
            M[3:6, 6:] += IEP
            M[6:, 3:6] += IEP.T
            M[6:, 6:] += EP.T @ IEP
        M[0:3, 3:] = R @ M[0:3, 3:]
        M[3:, 0:3] = M[0:3, 3:].T
        return M

    def _b(self, data: FloatingBeam3DData, q: Array, v: Array, kin: tuple,
           gravity: bool = True, elastic: bool = True) -> Array:
        mp = self._mass_points
        etad, w = v[6:], v[3:6]
        Se, r, R = kin
        W = _skew(w)
        if self.invariants is not None:
            gF = R.T @ self.gravity if gravity else np.zeros(3)
            b = data.b
            b[...] = _sinv.frame_sums(self.invariants, q[7:], etad, w, gF)[1]
        else:
            Sd = np.matmul(mp.S_flat, etad, out=data.Sd.reshape(-1)).reshape(mp.s.size, self.n)
            rd = data.J[:, :, 6:] @ etad  # (3, P) F-axes deformation velocity
            # classical acceleration bias in F axes: w x (w x r + 2 rdot) + Bdot etad
            ca = W @ (W @ r + 2.0 * rd)
            ca[0] -= Sd @ etad
            if gravity:
                ca -= (R.T @ self.gravity)[:, None]
            b = np.matmul(self._m3flat * ca.reshape(-1), data.Jf, out=data.b)
        b[0:3] = R @ b[0:3]
        # torsional rotors: omega rows get w x (h_x e_x)
        hx = self.rotor_inertia * w[0] + self._ipPhi @ etad
        b[4] += w[2] * hx
        b[5] -= w[1] * hx
        if self._has_tip_rot:
            _, Psi, Rl, E, thd = self._tip_rot(q, v)
            IF = Rl @ self.tip_inertia @ Rl.T
            EP = E @ Psi
            Wrel = E @ thd
            Wf = w + Wrel
            cang = W @ Wrel + pin.rpy.computeRpyJacobianTimeDerivative(
                Psi @ q[7:], thd, pin.WORLD) @ thd
            f = IF @ cang + _skew(Wf) @ (IF @ Wf)
            b[3:6] += f
            b[6:] += EP.T @ f
        if elastic:
            b[6:] += self.K @ q[7:]
            if self.D is not None:
                b[6:] += self.D @ etad
        return b

    def mass_matrix(self, data: FloatingBeam3DData, q: ArrayLike) -> Array:
        """Mass matrix M(q), shape (nv, nv), symmetric (positive definite unless the beam
        has no rotary inertia about its axis).

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        """
        q = _as_vector("q", q, self.nq)
        if self.backend == "numba":
            self._kernel(data, q, np.zeros(self.nv), _sk.MASS)
            return data.M
        return self._M(data, q, self._kin(data, q))

    def bias(self, data: FloatingBeam3DData, q: ArrayLike, v: ArrayLike) -> Array:
        """Velocity terms + K eta + D etadot - gravity force, (nv,): M a + bias = Q.

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        v : array_like, shape (nv,)
            Velocities (pdot [m/s] world axes, omega [rad/s] frame axes, etadot).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        if self.backend == "numba":
            self._kernel(data, q, v, _sk.BIAS)
            return data.b
        return self._b(data, q, v, self._kin(data, q))

    def forward_dynamics(self, data: FloatingBeam3DData, q: ArrayLike, v: ArrayLike,
                         Q: ArrayLike) -> Array:
        """a = M^-1 (Q - bias), (nv,).

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        v : array_like, shape (nv,)
            Velocities (pdot [m/s] world axes, omega [rad/s] frame axes, etadot).
        Q : array_like, shape (nv,)
            Generalised force (force [N] world axes, moment [N m] frame axes, modal forces
            conjugate to eta).
        """
        if self.backend != "numba":
            return super().forward_dynamics(data, q, v, Q)
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        Q = _as_vector("Q", Q, self.nv)
        self._kernel(data, q, v, _sk.MASS | _sk.BIAS)
        return _solve(data.M, Q - data.b)

    def _mass_at(self, data: FloatingBeam3DData, q: Array, kin: Any) -> Array:
        return self._M(data, q, kin)

    def kinetic_energy(self, data: FloatingBeam3DData, q: ArrayLike, v: ArrayLike) -> float:
        """Kinetic energy T = v^T M(q) v / 2 [J].

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        v : array_like, shape (nv,)
            Velocities (pdot [m/s] world, omega [rad/s] frame axes, etadot).
        """
        v = _as_vector("v", v, self.nv)
        return 0.5 * float(v @ self.mass_matrix(data, q) @ v)

    def potential_energy(self, data: FloatingBeam3DData, q: ArrayLike) -> float:
        """Potential energy V = -sum m_g gravity . p_g + eta^T K eta / 2 [J].

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        """
        q = _as_vector("q", q, self.nq)
        eta = q[7:]
        if self.invariants is not None:
            pw = self.rotation(q) @ _sinv.first_moment(self.invariants, eta)
        else:
            _, r, R = self._kin(data, q)
            pw = R @ (r @ self.m)
        pw = pw + self.mass_total * q[:3]
        return float(-self.gravity @ pw + 0.5 * eta @ self.K @ eta)

    def momentum(self, data: FloatingBeam3DData, q: ArrayLike,
                 v: ArrayLike) -> tuple[Array, Array]:
        """Linear momentum (3,) [kg m/s] in world axes and angular momentum (3,) about the
        world origin [kg m^2/s].

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        v : array_like, shape (nv,)
            Velocities (pdot [m/s] world, omega [rad/s] frame axes, etadot).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        m = self.m
        Se, r, R = self._kin(data, q)
        etad, w = v[6:], v[3:6]
        rd = data.J[:, :, 6:] @ etad
        pos = q[:3, None] + R @ r  # (3, P) world
        vel = v[:3, None] + R @ (_skew(w) @ r + rd)
        lin = vel @ m
        h_loc = np.array([self.rotor_inertia * w[0] + self._ipPhi @ etad, 0.0, 0.0])
        if self._has_tip_rot:
            _, Psi, Rl, E, thd = self._tip_rot(q, v)
            h_loc += Rl @ self.tip_inertia @ Rl.T @ (w + E @ thd)
        ang = np.cross(pos, vel, axis=0) @ m + R @ h_loc
        return lin, ang

    # -- points -----------------------------------------------------------------------------
    def _point_kin(self, st: _Stations, q: Array) -> tuple[Array, Array, Array, Array, Array]:
        eta = q[7:]
        Se = st.S[0] @ eta
        r = np.array([st.a[0] - 0.5 * Se @ eta, st.phi_v[0] @ eta, st.phi_w[0] @ eta])
        Psi = np.vstack((st.phi_t[0], -st.dphi_w[0], st.dphi_v[0]))
        return Se, r, Psi, Psi @ eta, self.rotation(q)

    def point_pose(self, data: FloatingBeam3DData, q: ArrayLike, s: float | str) -> pin.SE3:
        """Pose of the material point s: ``pin.SE3`` with rotation R_F R_local(phi, -w', v')
        and translation p + R_F r(s) [m].

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        _, r, _, th, R = self._point_kin(self.station(s), q)
        return pin.SE3(R @ pin.rpy.rpyToMatrix(th), q[:3] + R @ r)

    def point_jacobian(self, data: FloatingBeam3DData, q: ArrayLike, s: float | str) -> Array:
        """Jacobian of the material point s, shape (6, nv): linear rows first, world axes
        (the LOCAL_WORLD_ALIGNED frame Jacobian counterpart).

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        st = self.station(s)
        Se, r, Psi, th, R = self._point_kin(st, q)
        J = np.zeros((6, self.nv))
        J[0:3, 0:3] = np.eye(3)
        J[0:3, 3:6] = -R @ _skew(r)
        J[0:3, 6:] = R @ np.vstack((-Se, st.phi_v[0], st.phi_w[0]))
        J[3:6, 3:6] = R
        J[3:6, 6:] = R @ (pin.rpy.computeRpyJacobian(th, pin.WORLD) @ Psi)
        return J

    def point_bias(self, data: FloatingBeam3DData, q: ArrayLike, v: ArrayLike,
                   s: float | str) -> Array:
        """Classical Jdot v of the material point s, shape (6,) [m/s^2, rad/s^2] (rows as
        :meth:`point_jacobian`).

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        v : array_like, shape (nv,)
            Velocities (pdot [m/s] world, omega [rad/s] frame axes, etadot).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        """
        q = _as_vector("q", q, self.nq)
        v = _as_vector("v", v, self.nv)
        st = self.station(s)
        Se, r, Psi, th, R = self._point_kin(st, q)
        etad, w = v[6:], v[3:6]
        rd = np.array([-(Se @ etad), st.phi_v[0] @ etad, st.phi_w[0] @ etad])
        c = np.cross(w, np.cross(w, r) + 2.0 * rd)
        c[0] -= etad @ st.S[0] @ etad
        thd = Psi @ etad
        Wrel = pin.rpy.computeRpyJacobian(th, pin.WORLD) @ thd
        cang = np.cross(w, Wrel) + pin.rpy.computeRpyJacobianTimeDerivative(
            th, thd, pin.WORLD) @ thd
        out = np.empty(6)
        out[:3] = R @ c
        out[3:] = R @ cang
        return out

    def point_force(self, data: FloatingBeam3DData, q: ArrayLike, s: float | str,
                    wrench: ArrayLike) -> Array:
        """Generalised force J(s)^T wrench, shape (nv,), of a wrench applied at the material
        point s.

        Parameters
        ----------
        data : FloatingBeam3DData
            Work arrays of this body (:meth:`create_data`); overwritten.
        q : array_like, shape (nq,)
            Coordinates (p [m] world, quaternion xyzw of the frame, eta).
        s : float or str
            Station s [m] in [0, L] or a registered point name (:meth:`add_point`).
        wrench : array_like, shape (6,)
            (force [N], moment [N m]) in world axes at the point.
        """
        w = _as_vector("wrench", wrench, 6)
        return self.point_jacobian(data, q, s).T @ w


# --------------------------------------------------------------------------------------------
# functional API (planar and spatial)
# --------------------------------------------------------------------------------------------

Body = FloatingBeam | FloatingBeam3D
Data = FloatingBeamData | FloatingBeam3DData


def mass_matrix(body: Body, data: Data, q: ArrayLike) -> Array:
    """Mass matrix M(q) = sum_g m_g J_g^T J_g (+ rotary terms), symmetric PD, shape (nv, nv).

    Owned by ``data`` (``data.M``): overwritten by the next call.
    """
    return body.mass_matrix(data, q)


def bias(body: Body, data: Data, q: ArrayLike, v: ArrayLike) -> Array:
    """b(q, v) = velocity terms + K eta + D etadot - gravity force, shape (nv,), so that
    M a + b = Q. Owned by ``data`` (``data.b``)."""
    return body.bias(data, q, v)


def forward_dynamics(body: Body, data: Data, q: ArrayLike, v: ArrayLike,
                     Q: ArrayLike) -> Array:
    """Accelerations a = M^-1 (Q - b), shape (nv,) (spatial: (pddot world, omegadot local,
    etaddot)). Q: (nv,) generalised force. Raises SingularConfigurationError if M is singular."""
    return body.forward_dynamics(data, q, v, Q)


def kinetic_energy(body: Body, data: Data, q: ArrayLike, v: ArrayLike) -> float:
    """T = v^T M(q) v / 2 [J]."""
    return body.kinetic_energy(data, q, v)


def potential_energy(body: Body, data: Data, q: ArrayLike) -> float:
    """V = -sum m_g gravity . p_g + eta^T K eta / 2 [J] (gravity zero at the world origin)."""
    return body.potential_energy(data, q)


def dissipation_power(body: Body, data: Data, q: ArrayLike, v: ArrayLike) -> float:
    """Power dissipated by the modal damping, etadot^T D etadot [W] (>= 0 for PSD D)."""
    va = _as_vector("v", v, body.nv)
    if body.D is None:
        return 0.0
    ed = va[body.nv - body.n:]
    return float(ed @ body.D @ ed)


def momentum(body: Body, data: Data, q: ArrayLike, v: ArrayLike) -> tuple[Array, Any]:
    """(linear momentum [kg m/s] in world axes, angular momentum about the world origin
    [kg m^2/s]): planar (2,) and a float (z), spatial (3,) and (3,)."""
    return body.momentum(data, q, v)


def point_pose(body: Body, data: Data, q: ArrayLike, s: float | str) -> Any:
    """Pose of the material point s: planar array (x, y, theta + v'(s)); spatial pin.SE3 with
    rotation R_F R_local(phi, -w', v') and translation p + R_F r(s)."""
    return body.point_pose(data, q, s)


def point_jacobian(body: Body, data: Data, q: ArrayLike, s: float | str) -> Array:
    """Jacobian of the material point s: planar (3, nv) rows (xdot, ydot, angle rate); spatial
    (6, nv) rows (linear velocity world, angular velocity world): Pinocchio's LOCAL_WORLD_ALIGNED
    frame Jacobian counterpart."""
    return body.point_jacobian(data, q, s)


def point_bias(body: Body, data: Data, q: ArrayLike, v: ArrayLike, s: float | str) -> Array:
    """Jdot v of the point s (classical acceleration bias, same rows as point_jacobian), so the
    point's acceleration is J a + point_bias."""
    return body.point_bias(data, q, v, s)


def point_force(body: Body, data: Data, q: ArrayLike, s: float | str,
                wrench: ArrayLike) -> Array:
    """Generalised force J^T wrench (nv,) of a wrench at the point s: planar (fx, fy, mz),
    spatial (force world (3), moment world (3)) [N, N m]."""
    return body.point_force(data, q, s, wrench)
