"""Planar assemblies: rigid arms, rigid bodies and floating-frame flexible bodies joined by
attachments (weld: x, y and angle; pin: x, y), moving in the world x-y plane.

Model (constrained Lagrangian dynamics, e.g. Featherstone 2008 ch. 8; Bauchau, *Flexible
Multibody Dynamics*, 2011, ch. 12): with all bodies' coordinates stacked,

    M(q) a + h(q, v) = tau + A(q)^T lam,
    A(q) a + Adot v = -(2 zeta w_b) (A v) - w_b^2 phi(q),

where phi(q) = pose_1 - pose_2 (x, y, angle rows) of each attachment, A = d phi/dq (rows
J_1 - J_2 of the attached points' planar Jacobians), and lam the constraint multipliers. The
wrench that body 1 exerts on body 2 at the attachment point is ``-lam`` ... sign: body 1 receives
J_1^T lam, body 2 receives -J_2^T lam, so the wrench of body 1 on body 2 is -lam (world axes,
force [N] then moment [N m]) and of body 2 on body 1 is +lam. Attachments list the arm (or
holder) first, so ``boundary_wrench`` = -lam is "the wrench of the arm on the beam" (the
project's sign convention, docs/architecture.md).

Backends: ``Assembly(..., backend="numba")`` (the default, :data:`DEFAULT_BACKEND`) evaluates
with preallocated stacked arrays, the compiled floating-beam kernel
(:meth:`flexdyn.beam.floating.FloatingBeam.fill_terms`), the compiled planar-chain kernel for
the arms (``floating_kernels.chain_terms``, constants from Pinocchio at q = 0 by
``flexdyn.rigid.arm.planar_chain_spec``) and one compiled constraint + KKT kernel
(:mod:`flexdyn.beam.floating_kernels`); bodies with their own ``terms`` (subclasses that
override it, rigid bodies, motors, ground) go through ``terms`` as before. ``backend="numpy"``
is the REFERENCE implementation (per-body ``terms`` and numpy glue); the two agree to round-off
(tests/test_kernels.py).

Drift: the acceleration-level constraint is exact, so the residual stays at integrator error;
``project`` then removes it after every step (Gauss-Newton on phi(q) = 0, least-norm in the mass
metric, and the velocity projected onto A v = 0), keeping residuals at round-off. Baumgarte gains
(w_b, zeta) are available but off by default.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from flexdyn.beam import floating_kernels as _kk
from flexdyn.beam.floating import FloatingBeam, resolve_backend
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnknownFrameError,
    check_positive,
)
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import ArmModel

_E = np.array([[0.0, -1.0], [1.0, 0.0]])

DEFAULT_BACKEND = "numba"  # Assembly(..., backend=...): "numpy" is the reference path
_F64 = np.dtype(np.float64)
_GENERIC, _CHAIN = 2, 3
_PROJECT_TOL = 1e-13  # m, rad: project() leaves states with smaller residuals alone
_PROJECT_ITER = 8


def _kvec(x: object) -> np.ndarray:
    """x as a C-contiguous writable float64 array (no copy when it already is one)."""
    if not (x.__class__ is np.ndarray and x.dtype is _F64 and x.flags.c_contiguous
            and x.flags.writeable):
        x = np.array(x, dtype=np.float64, order="C")
    return x


def wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.remainder(a, 2.0 * math.pi)


class Body:
    """Interface of a planar body in an assembly (coordinates q, velocities v, nq == nv)."""

    name: str
    nv: int

    def mass(self, q: np.ndarray) -> np.ndarray:
        """Mass matrix M(q), shape (nv, nv) [kg, kg m, kg m^2].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        """

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bias forces h(q, v), shape (nv,) [N, N m], with M a + h = Q (Coriolis, centrifugal,
        gravity, elastic and damping forces).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        v : ndarray, shape (nv,)
            The body's velocities [m/s, rad/s].
        """

    def point_pose(self, q: np.ndarray, point: object) -> np.ndarray:
        """Planar pose (x [m], y [m], angle [rad]) of ``point`` in the world, shape (3,).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        point : object
            A point of the body in its own form (a frame name, an arc length x [m], ...).
        """

    def point_jacobian(self, q: np.ndarray, point: object) -> np.ndarray:
        """Planar Jacobian of ``point``, shape (3, nv): rows (x, y, angle) in world axes.

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        point : object
            A point of the body in its own form (a frame name, an arc length x [m], ...).
        """

    def point_bias(self, q: np.ndarray, v: np.ndarray, point: object) -> np.ndarray:
        """Velocity-product acceleration Jdot v of ``point``, shape (3,) [m/s^2, rad/s^2].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        v : ndarray, shape (nv,)
            The body's velocities [m/s, rad/s].
        point : object
            A point of the body in its own form (a frame name, an arc length x [m], ...).
        """

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy 1/2 v^T M(q) v [J].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        v : ndarray, shape (nv,)
            The body's velocities [m/s, rad/s].
        """

    def potential_energy(self, q: np.ndarray) -> float:
        """Potential energy (gravity and elastic strain) [J].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        """

    def dissipation_power(self, q: np.ndarray, v: np.ndarray) -> float:
        """Power dissipated by the body's own damping [W] (>= 0; zero by default).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        v : ndarray, shape (nv,)
            The body's velocities [m/s, rad/s].
        """
        return 0.0

    def linear_forces(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Constant (K, D) (nv, nv) with which the bias contains K q + D v (elastic stiffness,
        viscous damping); None when it contains no such terms. :meth:`AssemblySystem.
        linear_part` builds the stiff linear operator of the ``etd2`` integrator from them."""
        return None

    def terms(self, q: np.ndarray, v: np.ndarray, points: Sequence[object]
              ) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
        """(M, bias, [(pose, J, Jdot v) per point]) in one call; bodies override it with a
        fused evaluation (the assembly's hot path calls only this).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The body's coordinates [m, rad].
        v : ndarray, shape (nv,)
            The body's velocities [m/s, rad/s].
        points : sequence of object
            Points in the form :meth:`resolve_point` returns.

        Returns
        -------
        tuple
            M (nv, nv), bias (nv,) and per point its pose (3,), Jacobian (3, nv) and Jdot v
            (3,), as in :meth:`mass`, :meth:`bias`, :meth:`point_pose`,
            :meth:`point_jacobian` and :meth:`point_bias`.
        """
        return (self.mass(q), self.bias(q, v),
                [(self.point_pose(q, p), self.point_jacobian(q, p), self.point_bias(q, v, p))
                 for p in points])

    def resolve_point(self, point: object) -> object:
        """The form of ``point`` that :meth:`terms` takes (e.g. a frame index).

        Parameters
        ----------
        point : object
            A point of the body in the user's form (a frame name, an arc length x [m], ...).
        """
        return point


class ArmBody(Body):
    """A planar Pinocchio arm (all joints revolute about world z); points are frame names.

    Parameters
    ----------
    arm : ArmModel
        A planar arm (:attr:`ArmModel.is_planar`); its coordinates are the body's.
    damping : float or sequence of float, shape (nv,)
        Joint viscous damping D [N m s/rad]; it enters the bias as D v.
    """

    def __init__(self, arm: ArmModel, damping: float | Sequence[float] = 0.0) -> None:
        if not arm.is_planar:
            raise NonPhysicalError(f"{arm.name}: a planar assembly needs joints about world z",
                                   name="arm", expected="planar arm", got=arm.name)
        self.arm = arm
        self.name = arm.name
        self.nv = arm.nv
        self.data = arm.create_data()
        self.damping = np.broadcast_to(np.asarray(damping, float), (arm.nv,)).copy()
        self._damped = bool(np.any(self.damping))

    def check_point(self, point: object) -> None:
        """Raise :class:`~flexdyn.errors.UnknownFrameError` unless ``point`` is a frame of
        the arm.

        Parameters
        ----------
        point : str
            A frame name of the arm.
        """
        self.arm.frame_id(point)  # raises UnknownFrameError

    def mass(self, q):
        return A.mass_matrix(self.arm, self.data, q)

    def bias(self, q, v):
        return A.nle(self.arm, self.data, q, v) + self.damping * v

    def point_pose(self, q, point):
        return A.planar_pose(self.arm, self.data, q, point)

    def point_jacobian(self, q, point):
        return A.planar_jacobian(self.arm, self.data, q, point)

    def point_bias(self, q, v, point):
        return A.planar_bias(self.arm, self.data, q, v, point)

    def kinetic_energy(self, q, v):
        return A.kinetic_energy(self.arm, self.data, q, v)

    def potential_energy(self, q):
        return A.potential_energy(self.arm, self.data, q)

    def dissipation_power(self, q, v):
        return float(v @ (self.damping * v))

    def linear_forces(self):
        if not self._damped:
            return None
        return np.zeros((self.nv, self.nv)), np.diag(self.damping)

    def resolve_point(self, point: object) -> object:
        return self.arm.frame_id(point)

    def terms(self, q, v, points):
        M, h, pts = A.planar_terms(self.arm, self.data, q, v, points)
        if self._damped:
            h = h + self.damping * v
        return M, h, pts


@dataclass(frozen=True)
class RigidBody2D(Body):
    """Planar rigid body, q = (x, y, theta) of its centre of mass [m, m, rad].

    M = diag(m, m, I) (I the centroidal inertia [kg m^2]); bias = -m g (gravity only: a planar
    rigid body about its centre of mass has no velocity terms). Points are local offsets
    (px, py[, angle]) [m, m, rad] in the body frame.

    Parameters
    ----------
    name : str
        Label of the body.
    m : float
        Mass [kg] (> 0).
    inertia : float
        Centroidal moment of inertia about z [kg m^2] (> 0).
    gravity : tuple of float
        World gravity (gx, gy) [m/s^2].
    """

    name: str
    m: float
    inertia: float
    gravity: tuple[float, float] = (0.0, -9.81)
    nv: int = field(default=3, init=False)

    def __post_init__(self) -> None:
        check_positive("m", self.m)
        check_positive("inertia", self.inertia)

    def check_point(self, point: object) -> None:
        """Raise :class:`~flexdyn.errors.ShapeError` unless ``point`` is an offset (px, py[,
        angle]) [m, m, rad].

        Parameters
        ----------
        point : array_like, shape (2,) or (3,)
            Offset in the body frame.
        """
        p = np.asarray(point, float)
        if p.shape not in ((2,), (3,)):
            raise ShapeError(f"{self.name}: point offset: expected (px, py[, angle]), got "
                             f"{point!r}", name="point", expected="(2,) or (3,)", got=p.shape)

    @staticmethod
    def _off(point: object) -> tuple[np.ndarray, float]:
        p = np.asarray(point, float)
        return p[:2], float(p[2]) if p.size == 3 else 0.0

    def mass(self, q):
        return np.diag([self.m, self.m, self.inertia])

    def bias(self, q, v):
        return np.array([-self.m * self.gravity[0], -self.m * self.gravity[1], 0.0])

    def point_pose(self, q, point):
        p, ang = self._off(point)
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([q[0] + c * p[0] - s * p[1], q[1] + s * p[0] + c * p[1], q[2] + ang])

    def point_jacobian(self, q, point):
        p, _ = self._off(point)
        c, s = math.cos(q[2]), math.sin(q[2])
        rp = np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])
        return np.array([[1.0, 0.0, -rp[1]], [0.0, 1.0, rp[0]], [0.0, 0.0, 1.0]])

    def point_bias(self, q, v, point):
        p, _ = self._off(point)
        c, s = math.cos(q[2]), math.sin(q[2])
        w2 = v[2] * v[2]
        return np.array([-w2 * (c * p[0] - s * p[1]), -w2 * (s * p[0] + c * p[1]), 0.0])

    def kinetic_energy(self, q, v):
        return 0.5 * (self.m * (v[0] ** 2 + v[1] ** 2) + self.inertia * v[2] ** 2)

    def potential_energy(self, q):
        return -self.m * (self.gravity[0] * q[0] + self.gravity[1] * q[1])


class FlexBody(Body):
    """A planar floating-frame flexible body (:class:`flexdyn.beam.floating.FloatingBeam`) in an
    assembly; points are stations s [m] or names registered on the body (precomputed).

    Parameters
    ----------
    name : str
        Label of the body.
    body : FloatingBeam
        The planar floating-frame beam; its coordinates (frame pose, then modal coordinates)
        are the body's.
    """

    def __init__(self, name: str, body) -> None:  # noqa: ANN001 - FloatingBeam
        self.name = name
        self.body = body
        self.nv = body.nv
        self.data = body.create_data()

    def check_point(self, point: object) -> None:
        """Raise :class:`~flexdyn.errors.UnknownFrameError` or
        :class:`~flexdyn.errors.NonPhysicalError` unless ``point`` is a station of the beam.

        Parameters
        ----------
        point : float or str
            Arc length s [m] in [0, L] or a name registered on the body.
        """
        self.body.station(point)  # raises UnknownFrameError / NonPhysicalError

    def mass(self, q):
        return self.body.mass_matrix(self.data, q)

    def bias(self, q, v):
        return self.body.bias(self.data, q, v)

    def point_pose(self, q, point):
        return self.body.point_pose(self.data, q, point)

    def point_jacobian(self, q, point):
        return self.body.point_jacobian(self.data, q, point)

    def point_bias(self, q, v, point):
        return self.body.point_bias(self.data, q, v, point)

    def kinetic_energy(self, q, v):
        return self.body.kinetic_energy(self.data, q, v)

    def potential_energy(self, q):
        return self.body.potential_energy(self.data, q)

    def terms(self, q, v, points):
        return self.body.planar_terms(self.data, q, v, points)

    def constant_terms(self) -> tuple[np.ndarray | None, np.ndarray | None] | None:
        """Constant (M (nv, nv), bias (nv,)) a subclass adds to the beam's terms (e.g. a rigid
        hub); None here. A subclass whose ``terms`` only adds constants can return them here to
        stay on the compiled assembly path (``Assembly(..., backend="numba")``): the assembly
        then computes its terms as the beam's plus these, without calling ``terms``."""
        return None

    def dissipation_power(self, q, v):
        if self.body.D is None:
            return 0.0
        etad = v[3:]
        return float(etad @ self.body.D @ etad)

    def linear_forces(self):
        K = np.zeros((self.nv, self.nv))
        D = np.zeros((self.nv, self.nv))
        K[3:, 3:] = self.body.K
        if self.body.D is not None:
            D[3:, 3:] = self.body.D
        return K, D


@dataclass(frozen=True)
class Attachment:
    """A weld (x, y and angle held) or a pin (x, y held) between two points of two bodies.

    Attributes
    ----------
    name : str
        Label of the attachment (its multipliers' channel names).
    kind : str
        ``"weld"`` (rows x, y, angle) or ``"pin"`` (rows x, y).
    body1, body2 : str
        Names of the two bodies; body 1 is the arm or holder (the wrench of body 1 on body 2
        is -lam).
    point1, point2 : object
        The attached point of each body, in that body's form (frame name, arc length x [m]).
    angle_offset : float
        Weld only: the held angle difference angle_1 - angle_2 [rad].
    """

    name: str
    kind: str
    body1: str
    point1: object
    body2: str
    point2: object
    angle_offset: float = 0.0

    @property
    def rows(self) -> int:
        """Number of constraint rows: 3 for a weld, 2 for a pin."""
        return 3 if self.kind == "weld" else 2


class Assembly:
    """Immutable description: bodies (ordered) and attachments. Coordinates are the bodies'
    coordinates stacked in order; ``slices[name]`` gives each body's range.

    Parameters
    ----------
    bodies : sequence of Body
        The bodies (:class:`ArmBody`, :class:`RigidBody2D`, :class:`FlexBody`, ...), names
        unique; their order sets the order of the stacked coordinates.
    attachments : sequence of Attachment
        The welds and pins between them; their order sets the order of the multipliers.
    backend : str, optional
        ``"numba"`` (compiled kernels) or ``"numpy"`` (the reference path); default
        :data:`DEFAULT_BACKEND`.
    """

    def __init__(self, bodies: Sequence[Body], attachments: Sequence[Attachment],
                 backend: str | None = None) -> None:
        self.backend = resolve_backend(backend, DEFAULT_BACKEND)
        self.bodies = list(bodies)
        self.by_name = {b.name: b for b in self.bodies}
        if len(self.by_name) != len(self.bodies):
            raise NonPhysicalError("assembly: body names must be unique",
                                   name="bodies", expected="unique names",
                                   got=[b.name for b in self.bodies])
        self.slices: dict[str, slice] = {}
        k = 0
        for b in self.bodies:
            self.slices[b.name] = slice(k, k + b.nv)
            k += b.nv
        self.nv = k
        self.attachments = list(attachments)
        for att in self.attachments:
            if att.kind not in ("weld", "pin"):
                raise NonPhysicalError(f"attachment {att.name}: expected kind weld or pin, got "
                                       f"{att.kind!r}", name="kind", expected="weld | pin",
                                       got=att.kind)
            for bname, point in ((att.body1, att.point1), (att.body2, att.point2)):
                if bname not in self.by_name:
                    raise UnknownFrameError(f"attachment {att.name}: unknown body {bname!r}; "
                                            f"bodies: {', '.join(self.by_name)}", frame=bname,
                                            valid=list(self.by_name))
                self.by_name[bname].check_point(point)
        self.nc = sum(a.rows for a in self.attachments)
        # per body: the points its attachments use (resolved once), and per attachment side
        # (body index, point index) into those lists: one fused terms() call per body per step
        index = {b.name: i for i, b in enumerate(self.bodies)}
        self._points: list[list[object]] = [[] for _ in self.bodies]
        self._sides: list[tuple[int, int, int, int]] = []
        for att in self.attachments:
            ids = []
            for bname, point in ((att.body1, att.point1), (att.body2, att.point2)):
                i = index[bname]
                self._points[i].append(self.by_name[bname].resolve_point(point))
                ids += [i, len(self._points[i]) - 1]
            self._sides.append(tuple(ids))
        self._slices = [self.slices[b.name] for b in self.bodies]
        n, c = self.nv, self.nc
        self._K = np.zeros((n + c, n + c))
        self._rhs = np.zeros(n + c)
        self._M = np.zeros((n, n))
        self._h = np.zeros(n)
        self._phi = np.zeros(c)
        self._A = np.zeros((c, n))
        self._ad = np.zeros(c)
        self._init_plan()

    def _init_plan(self) -> None:
        """Compiled-path plan: stacked point buffers (pose (Np, 3), J (Np, 3, nv) in the
        stacked columns, Jdot v (Np, 3)), the attachments as (point 1, point 2, rows) rows,
        and per body how it fills its terms (compiled beam, compiled planar chain, or its
        ``terms``)."""
        starts = np.cumsum([0] + [len(p) for p in self._points])
        npts = int(starts[-1])
        self._pose = np.zeros((npts, 3))
        self._PJ = np.zeros((npts, 3, self.nv))
        self._pbias = np.zeros((npts, 3))
        self._att = np.array([[starts[i1] + k1, starts[i2] + k2, att.rows]
                              for att, (i1, k1, i2, k2) in zip(self.attachments, self._sides,
                                                              strict=True)],
                             dtype=np.int64).reshape(-1, 3)
        self._att_off = np.array([float(att.angle_offset) for att in self.attachments])
        self._plan: list[tuple] = []
        self._dissipators: list[tuple[Body, slice]] = []
        kcs, pts_, ftab = [], [], []
        nkc = npt = 0
        Dq = np.zeros((self.nv, self.nv))
        for b, sl, pts, kp in zip(self.bodies, self._slices, self._points, starts[:-1],
                                  strict=True):
            kp = int(kp)
            cls = type(b)
            flex = (isinstance(b, FlexBody) and isinstance(b.body, FloatingBeam)
                    and b.body.backend == "numba"
                    and (cls.terms is FlexBody.terms
                         or cls.constant_terms is not FlexBody.constant_terms))
            if flex:
                extra = b.constant_terms() if cls.constant_terms is not FlexBody.constant_terms \
                    else None
                kc = (b.body.kernel_constants(*extra) if extra is not None
                      else b.body.kernel_constants())
                pt = b.body.point_tables(tuple(pts))
                ftab.append((nkc, npt, sl.start, kp))
                kcs.append(kc)
                pts_.append(pt)
                nkc += kc.size
                npt += pt.size
            elif (isinstance(b, ArmBody) and cls.terms is ArmBody.terms
                  and (chain := A.planar_chain_spec(b.arm, pts)) is not None):
                par, sgn, o0, c0, m, izz, fb, f0, g = chain  # compiled planar chain
                self._plan.append((_CHAIN, (par, sgn, o0, c0, m, izz, b.damping, fb, f0, g),
                                   sl, kp, b))
            else:
                self._plan.append((_GENERIC, b, sl, kp, pts))
            # dissipation: the arms' and beams' quadratic forms stacked into one matrix
            if cls.dissipation_power is Body.dissipation_power:
                pass
            elif cls.dissipation_power is ArmBody.dissipation_power:
                if b._damped:
                    Dq[sl, sl] = np.diag(b.damping)
            elif cls.dissipation_power is FlexBody.dissipation_power:
                if b.body.D is not None:
                    Dq[sl.start + 3:sl.stop, sl.start + 3:sl.stop] = b.body.D
            else:
                self._dissipators.append((b, sl))
        self._kc = np.concatenate(kcs) if kcs else np.zeros(1)
        self._kpt = np.concatenate(pts_) if pts_ else np.zeros(1)
        self._ftab = np.array(ftab, dtype=np.int64).reshape(-1, 4)
        self._tau0 = np.zeros(self.nv)
        self._Dq = Dq if Dq.any() else None
        self._Dq_full = Dq
        self._stamp = 0  # bumped by every Python-level evaluation (fused-step bookkeeping)
        self._chains = self._chain_tables()

    def _chain_tables(self) -> tuple | None:
        """The arms' kernel constants stacked for the fused kernels
        (``floating_kernels.etd2_assembly_step``): (ctab (na, 6) [coordinate offset, nv, first
        point row, frames, first joint row, first frame row], par, sgn, o0, c0, m, izz, damp,
        fb, f0, gravity (2,)); None when some body is neither a planar arm nor a compiled beam
        (or the arms disagree on gravity): the fused step is then unavailable."""
        self._chain_V0 = 0.0
        if self.backend != "numba" or self._dissipators or self.nc == 0:
            return None
        chains = [it for it in self._plan if it[0] == _CHAIN]
        if len(chains) != len(self._plan):
            return None
        rows, cols = [], [[] for _ in range(9)]
        ja = fa = 0
        grav = chains[0][1][9] if chains else np.zeros(2)
        for _, c, sl, kp, _ in chains:
            if not np.array_equal(c[9], grav):
                return None
            nv, nf = c[0].size, c[7].size
            rows.append((sl.start, nv, kp, nf, ja, fa))
            for k in range(9):
                cols[k].append(c[k])
            ja += nv
            fa += nf
        if not chains:
            e = np.zeros(0)
            return (np.zeros((0, 6), np.int64), np.zeros(0, np.int64), e, np.zeros((0, 2)),
                    np.zeros((0, 2)), e, e, e, np.zeros(0, np.int64), np.zeros((0, 3)),
                    np.zeros(2))
        ctab = np.array(rows, dtype=np.int64)
        packed = [np.ascontiguousarray(np.concatenate(col)) for col in cols]
        # the kernel's potential is the in-plane part; Pinocchio's adds -sum m g_z z (constant
        # in planar motion): the fused outputs add the difference, taken at q = 0
        # (at q = 0 the kernel's potential is -sum m g . c0 with the centres of mass c0)
        self._chain_V0 = sum(b.potential_energy(np.zeros(b.nv)) + float(c[4] @ (c[3] @ c[9]))
                             for _, c, _, _, b in chains)
        return (ctab, *packed, np.array(grav, dtype=np.float64))

    def split(self, x: np.ndarray, name: str) -> np.ndarray:
        """The part of a stacked vector that belongs to one body (a view).

        Parameters
        ----------
        x : ndarray, shape (nv,)
            Stacked coordinates, velocities or forces of the assembly.
        name : str
            Name of the body.
        """
        return x[self.slices[name]]


def _fill(asm: Assembly, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Compiled path, first part: the M blocks, biases and point terms of the bodies that are
    not compiled floating beams, written into the assembly's stacked arrays; returns (q, v)
    as float64 C arrays (the beams follow in :func:`_kk.assembly_step`)."""
    q = _kvec(q)
    v = _kvec(v)
    n = asm.nv
    asm._stamp += 1
    if q.shape != (n,) or v.shape != (n,):
        raise ShapeError(f"q, v: expected shapes ({n},), got {q.shape}, {v.shape}",
                         name="q, v", expected=(n,), got=(q.shape, v.shape))
    M, h, pose, PJ, pbias = asm._M, asm._h, asm._pose, asm._PJ, asm._pbias
    for item in asm._plan:
        if item[0] == _CHAIN:
            _, c, sl, kp, _ = item
            _kk.chain_terms(q[sl], v[sl], c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8],
                            c[9], sl.start, M, h, kp, pose, PJ, pbias)
        else:
            _, b, sl, kp, pts = item
            Mb, hb, pk = b.terms(q[sl], v[sl], pts)
            M[sl, sl] = Mb
            h[sl] = hb
            for k, (p, J, a) in enumerate(pk):
                pose[kp + k] = p
                PJ[kp + k, :, sl] = J
                pbias[kp + k] = a
    return q, v


def evaluate(asm: Assembly, q: np.ndarray, v: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All terms at (q, v) with one fused call per body: M (nv, nv) block-diagonal, bias (nv,),
    phi (nc,), A (nc, nv), Adot v (nc,). The arrays are the assembly's work arrays,
    overwritten by the next call (copy to keep)."""
    if asm.backend == "numpy":
        return _evaluate_reference(asm, q, v)
    q, v = _fill(asm, q, v)
    _kk.assembly_step(q, v, asm._kc, asm._kpt, asm._ftab, asm._M, asm._h, asm._pose, asm._PJ,
                      asm._pbias, asm._att, asm._att_off, asm._phi, asm._A, asm._ad, asm._tau0,
                      0.0, 0.0, asm._K, asm._rhs, False)
    return asm._M, asm._h, asm._phi, asm._A, asm._ad


def _evaluate_reference(asm: Assembly, q: np.ndarray, v: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`evaluate` of the numpy reference path."""
    M, h, phi, Amat, ad = asm._M, asm._h, asm._phi, asm._A, asm._ad
    Amat[:] = 0.0
    results = []
    for b, sl, pts in zip(asm.bodies, asm._slices, asm._points, strict=True):
        Mb, hb, pk = b.terms(q[sl], v[sl], pts)
        M[sl, sl] = Mb
        h[sl] = hb
        results.append(pk)
    r = 0
    for att, (i1, k1, i2, k2) in zip(asm.attachments, asm._sides, strict=True):
        n = att.rows
        p1, J1, a1 = results[i1][k1]
        p2, J2, a2 = results[i2][k2]
        d = p1 - p2
        d[2] = wrap(d[2] - att.angle_offset)
        phi[r:r + n] = d[:n]
        Amat[r:r + n, asm._slices[i1]] += J1[:n]
        Amat[r:r + n, asm._slices[i2]] -= J2[:n]
        ad[r:r + n] = (a1 - a2)[:n]
        r += n
    return M, h, phi, Amat, ad


def mass_matrix(asm: Assembly, q: np.ndarray) -> np.ndarray:
    """Block-diagonal M (nv, nv) (a new array)."""
    return evaluate(asm, q, np.zeros(asm.nv))[0].copy()


def bias(asm: Assembly, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stacked bias (nv,): M a + bias = tau + A^T lam (a new array)."""
    return evaluate(asm, q, v)[1].copy()


def constraints(asm: Assembly, q: np.ndarray, v: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(phi (nc,), A (nc, nv), Adot v (nc,) or None when v is None), new arrays."""
    _, _, phi, Amat, ad = evaluate(asm, q, np.zeros(asm.nv) if v is None else v)
    return phi.copy(), Amat.copy(), None if v is None else ad.copy()


def constrained_dynamics(asm: Assembly, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         baumgarte: tuple[float, float] = (0.0, 0.0)
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations a (nv,) and multipliers lam (nc,) from the KKT system

        [M  -A^T] [a  ]   [tau - h                          ]
        [A   0  ] [lam] = [-Adot v - 2 zeta w A v - w^2 phi ]   (w, zeta) = baumgarte.
    """
    w, z = baumgarte
    n = asm.nv
    if asm.backend != "numpy":
        q, v = _fill(asm, q, v)
        tau = _kvec(tau)
        if tau.shape != (n,):
            tau = np.array(np.broadcast_to(tau, (n,)))
        sol = _kk.assembly_step(q, v, asm._kc, asm._kpt, asm._ftab, asm._M, asm._h, asm._pose,
                                asm._PJ, asm._pbias, asm._att, asm._att_off, asm._phi, asm._A,
                                asm._ad, tau, float(w), float(z), asm._K, asm._rhs, True)
        return sol[:n], sol[n:]
    M, h, phi, Amat, ad = evaluate(asm, q, v)
    K, rhs = asm._K, asm._rhs
    K[:n, :n] = M
    K[:n, n:] = -Amat.T
    K[n:, :n] = Amat
    rhs[:n] = tau - h
    rhs[n:] = -ad
    if w:
        rhs[n:] -= 2.0 * z * w * (Amat @ v) + w * w * phi
    sol = np.linalg.solve(K, rhs)
    return sol[:n], sol[n:]


def project(asm: Assembly, q: np.ndarray, v: np.ndarray, tol: float = _PROJECT_TOL,
            max_iter: int = _PROJECT_ITER) -> tuple[np.ndarray, np.ndarray]:
    """Project (q, v) onto phi(q) = 0 (Gauss-Newton, least-norm steps) and then v onto
    A v = 0 (least-norm in the mass metric). Returns (q, v) unchanged (the same arrays) when
    both residuals are already below ``tol`` (the common case after an accurate step)."""
    M, _, phi, Amat, _ = evaluate(asm, q, v)
    scale = max(1.0, float(np.max(np.abs(v), initial=0.0)))
    if (np.max(np.abs(phi), initial=0.0) < tol
            and np.max(np.abs(Amat @ v), initial=0.0) < tol * scale):
        return q, v
    q = q.copy()
    compiled = asm.backend != "numpy"
    for _ in range(max_iter):
        if np.max(np.abs(phi), initial=0.0) < tol:
            break
        q -= _kk.least_norm(Amat, phi) if compiled else np.linalg.lstsq(Amat, phi, rcond=None)[0]
        M, _, phi, Amat, _ = evaluate(asm, q, v)
    if compiled:
        return q, _kk.velocity_projection(M, Amat, _kvec(v))
    MiAt = np.linalg.solve(M, Amat.T)
    v = v - MiAt @ np.linalg.lstsq(Amat @ MiAt, Amat @ v, rcond=None)[0]
    return q, v


def modal_inertia_forces(asm: Assembly, Q: np.ndarray, V: np.ndarray, TAU: np.ndarray,
                         i0: int, i1: int, out: np.ndarray) -> bool:
    """M[i0:i1, i0:i1] a[i0:i1] at every sample, with a the constrained accelerations
    (:func:`constrained_dynamics`, no Baumgarte terms) at (Q[k], V[k]) under TAU[k], in one
    compiled loop (``floating_kernels.modal_inertia_forces``).

    Parameters
    ----------
    asm : Assembly
        The assembly (planar arms and compiled beams only, numba backend).
    Q, V, TAU : ndarray, shape (N, nv)
        Coordinates, velocities and generalised inputs of N samples (C-contiguous float64).
    i0, i1 : int
        The range of coordinates (e.g. one beam's modal coordinates).
    out : ndarray, shape (N, i1 - i0)
        Written with the inertia forces [N or N m].

    Returns
    -------
    bool
        False (``out`` untouched) when the assembly has no compiled fused path (then use
        :func:`constrained_dynamics` per sample).
    """
    if asm._chains is None:
        return False
    n, nc = asm.nv, asm.nc
    blk = np.zeros(n, dtype=np.int64)
    for sl in asm._slices:
        blk[sl] = sl.start
    chains = _kk.ChainTables(*asm._chains)
    tables = _kk.AssemblyTables(asm._kc, asm._kpt, asm._ftab, asm._att, asm._att_off,
                                np.zeros((0, 0)), blk)
    work = _kk.PlanarWork(asm._M, asm._h, asm._pose, asm._PJ, asm._pbias, asm._phi, asm._A,
                          asm._ad, asm._K, asm._rhs, np.zeros(n), np.zeros(nc), np.zeros(4),
                          np.zeros((n, n)), np.zeros((n, nc)), np.zeros((nc, nc)),
                          np.zeros(n), np.zeros(nc, dtype=np.int64))
    asm._stamp += 1
    _kk.modal_inertia_forces(Q, V, TAU, int(i0), int(i1), chains, tables, work, out)
    return True


def dissipation_power(asm: Assembly, q: np.ndarray, v: np.ndarray) -> float:
    """Sum of the bodies' dissipation powers [W] (the integrand of W_diss)."""
    if asm.backend != "numpy":  # arms and beams: v^T D v with their D stacked
        p = 0.0 if asm._Dq is None else float(v @ (asm._Dq @ v))
        for b, sl in asm._dissipators:
            p += b.dissipation_power(q[sl], v[sl])
        return p
    return sum(b.dissipation_power(q[asm.slices[b.name]], v[asm.slices[b.name]])
               for b in asm.bodies)


def energies(asm: Assembly, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
    """(kinetic, potential, dissipation power) [J, J, W]."""
    T = V = 0.0
    for b in asm.bodies:
        s = asm.slices[b.name]
        T += b.kinetic_energy(q[s], v[s])
        V += b.potential_energy(q[s])
    return T, V, dissipation_power(asm, q, v)


class AssemblySystem:
    """An assembly under joint torques as a system for :func:`flexdyn.sim.integrators.integrate`.

    State x = (q, v, W_in, W_diss); ``torque(t, q, v) -> (nv,)`` gives the generalised input
    (zeros on bodies without actuators); input work W_in' = tau . v and dissipation W_diss' =
    sum of the bodies' dissipation powers are integrated as states of their own. ``project``
    (after every step) keeps the constraint residual at round-off when ``projection`` is on.
    Recorded channels: q, v, tau, lam (the multipliers; boundary wrench = -lam), energies,
    ``residual_m`` / ``residual_rad`` (largest position / angle residual).

    Parameters
    ----------
    asm : Assembly
        The bodies and attachments.
    torque : callable, optional
        ``torque(t, q, v) -> (nv,)`` generalised input [N m, N]; None: no input.
    projection : bool
        Project the state onto the attachments after every step.
    baumgarte : tuple of float
        Baumgarte gains (w_b [rad/s], zeta) of the acceleration-level constraint; (0, 0) off.
    loads : sequence of tuple
        External wrenches ``(body name, point, wrench)`` with ``wrench(t) -> (fx, fy, mz)``
        in world axes [N, N, N m].
    """

    def __init__(self, asm: Assembly, torque=None, projection: bool = True,  # noqa: ANN001
                 baumgarte: tuple[float, float] = (0.0, 0.0), loads=()) -> None:  # noqa: ANN001
        self.asm = asm
        self.torque = torque
        # external wrenches: (body name, point, wrench(t) -> (fx, fy, mz) world axes [N, N m])
        self.loads = [(asm.by_name[b], asm.slices[b], p, w) for b, p, w in loads]
        for body, _, point, _ in self.loads:
            body.check_point(point)
        self.projection = projection
        self.baumgarte = baumgarte
        self.units = {"q": "rad|m", "v": "rad/s|m/s", "tau": "N m|N", "lam": "N|N m",
                      "kinetic_energy": "J", "potential_energy": "J", "work_in": "J",
                      "work_diss": "J", "residual_m": "m", "residual_rad": "rad"}
        rows = []
        for att in asm.attachments:
            rows += ["m", "m", "rad"][: att.rows]
        self._lin = np.array([r == "m" for r in rows], dtype=bool)
        self._fused_x: np.ndarray | None = None
        self._fused_stamp = -1
        self._fused_out: tuple = ()
        self._held: np.ndarray | None = None  # held input part of the current step
        self._q_mark: np.ndarray | None = None
        self._packed: tuple | None = None  # fused RK4 loop tables, () when none apply

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Views (q (nv,), v (nv,)) of the state ``x``.

        Parameters
        ----------
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        n = self.asm.nv
        return x[:n], x[n:2 * n]

    def linear_part(self, t: float, x: np.ndarray) -> np.ndarray:
        """Stiff linear operator L (len(x), len(x)) of the split f = L x + N used by the
        ``etd2`` integrator (:mod:`flexdyn.sim.exponential`):

            L = [[0, I], [P (G_q - K), P (G_v - D)]]   on (q, v), zero on (W_in, W_diss),

        K, D the bodies' constant stiffness and damping (:meth:`Body.linear_forces`), G_q, G_v
        (nv, nv) the torque callback's linear feedback ``torque.feedback_gains(t, q, v)`` if
        it has one (tau ~ G_q q + G_v v), and P = M^-1 - M^-1 A^T (A M^-1 A^T)^-1 A M^-1 the
        constrained inverse mass at q (the map from generalised forces to accelerations under
        the attachments). Everything else (inertia, gravity, the rest of the input) stays in
        N = f - L x, so L only decides accuracy, never the model.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss) at which P is evaluated.
        """
        n = self.asm.nv
        q, v = self.split(x)
        M, _, _, Amat, _ = evaluate(self.asm, q, v)
        Mi = np.linalg.inv(M)
        if self.asm.nc:
            MiAt = Mi @ Amat.T
            Mi = Mi - MiAt @ np.linalg.solve(Amat @ MiAt, MiAt.T)
        K = np.zeros((n, n))
        D = np.zeros((n, n))
        for b in self.asm.bodies:
            kd = b.linear_forces()
            if kd is not None:
                sl = self.asm.slices[b.name]
                K[sl, sl] = kd[0]
                D[sl, sl] = kd[1]
        gains = getattr(self.torque, "feedback_gains", None)
        if gains is not None:
            Gq, Gv = gains(t, q, v)
            K = K - Gq
            D = D - Gv
        L = np.zeros((x.size, x.size))
        L[:n, n:2 * n] = np.eye(n)
        L[n:2 * n, :n] = -Mi @ K
        L[n:2 * n, n:2 * n] = -Mi @ D
        return L

    def _tau(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Generalised input: actuator torques plus J^T w of the external wrenches."""
        tau = np.zeros(self.asm.nv) if self.torque is None else self.torque(t, q, v)
        for body, sl, point, wrench in self.loads:
            tau[sl] += body.point_jacobian(q[sl], point).T @ np.asarray(wrench(t), float)
        return tau

    def etd2_step(self, t: float, x: np.ndarray, h: float, L: np.ndarray, E: np.ndarray,
                  P1: np.ndarray, P2: np.ndarray, idx: np.ndarray) -> np.ndarray | None:
        """One ``etd2`` step, its projection and the outputs at the new state in ONE compiled
        call (``floating_kernels.etd2_assembly_step``: the same equations as
        :class:`flexdyn.sim.exponential.ExponentialStepper` + :meth:`project` +
        :meth:`outputs`), or None when the fused path does not apply: then the stepper goes
        through :meth:`rhs`. It applies when the assembly is on the numba backend, every body
        is a planar arm or a compiled beam without a dissipation of its own, the arms agree on
        gravity, there is at least one attachment, there are no external loads or Baumgarte
        terms, projection is on, and the torque
        callback is affine over the step: ``torque.affine_gains(t) -> (tau_0 (nv,), G_v
        (nv, nv))`` with tau = tau_0 + G_v v (a held command plus linear velocity feedback;
        None when it is not). The returned state is already projected; :meth:`project` and
        :meth:`outputs` recognise it (same object) and return the kernel's results.

        Parameters
        ----------
        t : float
            Time at the start of the step [s].
        x : ndarray, shape (2 nv + 2,)
            State at the start of the step.
        h : float
            Step size [s].
        L : ndarray, shape (n, n)
            The linear operator of :meth:`linear_part` on the stepped states.
        E : ndarray, shape (n, n)
            exp(h L).
        P1 : ndarray, shape (n, n)
            The first ETD2 phi-function matrix h phi_1(h L)
            (:mod:`flexdyn.sim.exponential`).
        P2 : ndarray, shape (n, n)
            The second ETD2 phi-function matrix h phi_2(h L).
        idx : ndarray of int
            Indices into x of the states L acts on.
        """
        asm = self.asm
        tables = asm._chains
        if (tables is None or self.loads or any(self.baumgarte) or not self.projection
                or L.shape != (x.size, x.size)):
            return None
        if self.torque is None:
            aff = (np.zeros(asm.nv), np.zeros((asm.nv, asm.nv)))
        else:
            gains = getattr(self.torque, "affine_gains", None)
            aff = None if gains is None else gains(t)
        if aff is None:  # an input the kernel cannot reproduce: the Python path
            return None
        tau0, Gv = aff
        fresh = x is self._fused_x and asm._stamp == self._fused_stamp
        tau = np.empty(asm.nv)
        lam = np.empty(asm.nc)
        try:
            x1, T, V, rm, ra = _kk.etd2_assembly_step(
                _kvec(x), float(h), _kvec(tau0), _kvec(Gv), asm._Dq_full, L, E, P1, P2, idx,
                fresh, _PROJECT_TOL, _PROJECT_ITER, *tables, asm._kc, asm._kpt, asm._ftab,
                asm._M, asm._h, asm._pose, asm._PJ, asm._pbias, asm._att, asm._att_off,
                asm._phi, asm._A, asm._ad, asm._K, asm._rhs, tau, lam)
        except np.linalg.LinAlgError as exc:  # the integrator keeps what was computed
            raise SingularConfigurationError(
                f"etd2 step from t = {t:.6g} s: expected a regular KKT / attachment system, got "
                f"a singular one ({exc})", expected="regular", got="singular") from exc
        asm._stamp += 1  # the kernel overwrote the work arrays: other systems must re-evaluate
        self._fused_x = x1
        self._fused_stamp = asm._stamp
        self._fused_out = (tau, lam, T, V + asm._chain_V0, rm, ra)
        return x1

    def _packed_tables(self) -> tuple | None:
        """The packed tables of the fused RK4 loop (``floating_kernels.rk4_assembly_steps``),
        built once; None when the fused loop does not apply (see :meth:`fused_steps`)."""
        if self._packed is not None:
            return self._packed or None
        asm = self.asm
        self._packed = ()
        if asm._chains is None or self.loads or any(self.baumgarte):
            return None
        n, nc = asm.nv, asm.nc
        blk = np.zeros(n, dtype=np.int64)
        for sl in asm._slices:
            blk[sl] = sl.start
        chains = _kk.ChainTables(*asm._chains)
        tables = _kk.AssemblyTables(asm._kc, asm._kpt, asm._ftab, asm._att, asm._att_off,
                                    np.zeros((0, 0)) if asm._Dq is None else asm._Dq_full,
                                    blk)
        work = _kk.PlanarWork(asm._M, asm._h, asm._pose, asm._PJ, asm._pbias, asm._phi, asm._A,
                              asm._ad, asm._K, asm._rhs, np.zeros(n), np.zeros(nc),
                              np.zeros(4), np.zeros((n, n)), np.zeros((n, nc)),
                              np.zeros((nc, nc)), np.zeros(n), np.zeros(nc, dtype=np.int64))
        self._packed = (chains, tables, work)
        return self._packed

    def fused_steps(self, method: str):  # noqa: ANN201
        """The compiled RK4 loop (``flexdyn.sim.integrators.integrate`` protocol:
        ``floating_kernels.rk4_assembly_steps``) when the assembly is on the numba backend,
        every body is a planar arm or a compiled beam without a dissipation of its own, the
        arms agree on gravity, there is at least one attachment, there are no external loads
        or Baumgarte terms and no torque callback; None otherwise (then the steps go through
        :meth:`rhs` and :meth:`project`, the reference path).

        Parameters
        ----------
        method : str
            Integration method name of ``integrate``; only ``"rk4"`` has a fused loop.

        Returns
        -------
        callable or None
            ``run(t0, k0, x, h, m, t_end) -> (x, n_rhs)``: ``m`` whole RK4 steps (each
            followed by the projection when ``projection`` is on) from step index ``k0``
            (step j from t0 + j h [s], clipped at ``t_end``) of the state x (2 nv + 2,), and
            the number of right-hand-side evaluations. :meth:`outputs` at the returned state
            reads the loop's own outputs.
        """
        if method != "rk4" or self.torque is not None:
            return None
        packed = self._packed_tables()
        if packed is None:
            return None
        chains, tables, work = packed
        asm = self.asm
        n = asm.nv
        tau0 = np.zeros(n)
        Gv = np.zeros((0, 0))
        clock = np.array([0.0, 0.0, 0.0, _PROJECT_TOL, float(_PROJECT_ITER),
                          1.0 if self.projection else 0.0, 0.0])

        def run(t0: float, k0: int, x: np.ndarray, h: float, m: int, t_end: float
                ) -> tuple[np.ndarray, int]:
            fresh = x is self._fused_x and asm._stamp == self._fused_stamp
            clock[0], clock[1], clock[2], clock[6] = t0, h, t_end, 1.0 if fresh else 0.0
            try:
                x1 = _kk.rk4_assembly_steps(_kvec(x), clock, int(k0), int(m), tau0, Gv, chains,
                                            tables, work)
            except np.linalg.LinAlgError as exc:  # integrate keeps what was recorded
                asm._stamp += 1
                raise SingularConfigurationError(
                    f"rk4 steps from t = {t0 + k0 * h:.6g} s: expected a regular KKT / "
                    f"attachment system, got a singular one ({exc})", expected="regular",
                    got="singular") from exc
            asm._stamp += 1  # the loop overwrote the work arrays: other systems re-evaluate
            self._fused_x = x1
            self._fused_stamp = asm._stamp
            T, V, rm, ra = work.out
            self._fused_out = (work.tau.copy(), work.lam.copy(), T, V + asm._chain_V0, rm, ra)
            return x1, 4 * int(m)

        return run

    def begin_step(self, t: float, x: np.ndarray) -> None:
        """Zero-order hold: sampled controllers inside ``torque`` latch their command here.
        When the torque callback states its held part (``affine_gains(t) -> (tau_0, G_v)``),
        the input work of that part over the step is booked exactly as tau_0 . (q_end - q)
        in :meth:`project` (a constant generalised force does work tau_0 . dq whatever the
        motion within the step), and W_in' integrates only the rest, (tau - tau_0) . v.

        Parameters
        ----------
        t : float
            Time at the start of the step [s].
        x : ndarray, shape (2 nv + 2,)
            State at the start of the step.
        """
        latch = getattr(self.torque, "latch", None)
        if latch is not None:
            q, v = self.split(x)
            latch(t, q, v)
        gains = getattr(self.torque, "affine_gains", None)
        aff = gains(t) if gains is not None else None
        self._held = None if aff is None else np.array(aff[0], dtype=float)
        self._q_mark = None if aff is None else x[:self.asm.nv].copy()

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """State derivative dx/dt = (v, a, tau . v, dissipation power): the constrained
        accelerations of the bodies under the input, the loads and the attachments.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        q, v = self.split(x)
        tau = self._tau(t, q, v)
        a, _ = constrained_dynamics(self.asm, q, v, tau, self.baumgarte)
        out = np.concatenate((v, a, (0.0, 0.0)))
        out[-2] = (tau - self._held) @ v if self._held is not None else tau @ v
        out[-1] = dissipation_power(self.asm, q, v)
        return out

    def project(self, t: float, x: np.ndarray) -> np.ndarray:
        """Projection onto the attachments (when on) and the held input's work of the step
        (:meth:`begin_step`); a fused step's state has both already.

        Parameters
        ----------
        t : float
            Time at the end of the step [s].
        x : ndarray, shape (2 nv + 2,)
            State after the step.
        """
        if x is self._fused_x:
            return x
        n = self.asm.nv
        if self.projection:
            q, v = project(self.asm, x[:n], x[n:2 * n])
            x = np.concatenate([q, v, x[2 * n:]])
        if self._held is not None and self._q_mark is not None:
            if not self.projection:
                x = x.copy()
            x[2 * n] += self._held @ (x[:n] - self._q_mark)
            self._q_mark = x[:n].copy()
        return x

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded channels at one state (see the class docstring; units in ``units``).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        q, v = self.split(x)
        n = 2 * self.asm.nv
        if x is self._fused_x:
            tau, lam, T, V, rm, ra = self._fused_out
            return {"q": q.copy(), "v": v.copy(), "tau": tau, "lam": lam,
                    "kinetic_energy": np.array(T), "potential_energy": np.array(V),
                    "work_in": np.array(x[n]), "work_diss": np.array(x[n + 1]),
                    "residual_m": np.array(rm), "residual_rad": np.array(ra)}
        tau = self._tau(t, q, v)
        _, lam = constrained_dynamics(self.asm, q, v, tau, self.baumgarte)
        T, V, _ = energies(self.asm, q, v)
        phi, _, _ = constraints(self.asm, q)
        n = 2 * self.asm.nv
        return {"q": q.copy(), "v": v.copy(), "tau": tau, "lam": lam,
                "kinetic_energy": np.array(T), "potential_energy": np.array(V),
                "work_in": np.array(x[n]), "work_diss": np.array(x[n + 1]),
                "residual_m": np.array(np.max(np.abs(phi[self._lin]), initial=0.0)),
                "residual_rad": np.array(np.max(np.abs(phi[~self._lin]), initial=0.0))}

    def metrics(self, channels: dict[str, np.ndarray]) -> dict[str, float | None]:
        """Run metrics from the recorded channels: energy balance and the largest constraint
        residuals.

        Parameters
        ----------
        channels : mapping of str to ndarray
            Recorded time series by channel name (rows = time samples).
        """
        return {"max_constraint_residual_m": float(np.max(channels["residual_m"])),
                "max_constraint_residual_rad": float(np.max(channels["residual_rad"]))}
