"""S0's composite controller: object-space computed torque (slow) + modal velocity feedback
(fast) for two planar 3R arms carrying a flexible beam (SEEDS.md S0, eq. 12-14, 26, 32).

Every controller is an object holding its own parameters with ONE call signature
``controller(t, measurement) -> command`` (t in s; measurements are the small dataclasses
below, a sensor subset of the full state; commands in SI units).

Slow law: computed torque in object space (S0 eq. 26)
------------------------------------------------------
On the slow (rigid-beam) model M_cr(X) Xdd + C_cr Xd + G_cr = U_cr (S0 eq. 12-13,
:mod:`flexdyn.assembly.object_space`), with e = X_d - X::

    U_s = M_cr (Xdd_d + Kv e' + Kp e) + C_cr Xd + G_cr      =>   e'' + Kv e' + Kp e = 0,

an exact feedback linearisation (Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*,
2006, sec. 8.3 "inverse dynamics"; Siciliano et al. 2009 sec. 8.5.2). X = (x0, y0, theta)
[m, m, rad] is the beam's mid-span (chord) frame in world axes, U = (Fx, Fy, Mz) [N, N, N m].
:class:`ObjectComputedTorque` returns U_s; :meth:`ObjectComputedTorque.joint_torques` returns
the joint torques that realise it through the load distribution of
:func:`flexdyn.assembly.object_space.distribute` (minimum weighted-norm grasp wrenches, zero
internal wrench) with ONE evaluation of the arms' terms at the measured joint state (q, qd)
(X, Xd from arm 1's forward kinematics, the same as ``distribute``):
a = Xdd_d + Kv e' + Kp e (the commanded object acceleration, = M_cr^-1 (U_s - c_cr - G_cr)),
qdd = A a + J^-1 (Rd Xd - Jd qd), tau = M_m qdd + n_m + J^T W^+ (M_o a + G_o).

Fast law: velocity feedback (S0 eq. 32) in modal form
------------------------------------------------------
S0's fast subsystem is v_f'' + A v_f = F_ff f_f (eq. 14) with F_ff = (1/m) (-s, c, 0, -s, c, 0)
(s, c = sin, cos theta): the six end loads f_f = (F1x, F1y, M1, F2x, F2y, M2) act on the beam
as ONE uniform transverse acceleration field u = n . (F1 + F2) / m, n = (-s, c). The law is
f_f = -Pi F_ff^+ v_f', Pi = k Q A. Mapping used here (one reading of S0's operator form, open
point 4 of SEEDS.md S0):

* Q = lambda A^beta with beta = -1/2, so Pi = k lambda A^(1/2): on the beam's (fixed-interface,
  clamped-clamped) modes phi_i, A phi_i = omega_i^2 phi_i, the IDEAL closed loop is
  xi_i'' + k lambda omega_i xi_i' + omega_i^2 xi_i = 0, zeta_i = k lambda / 2 for every mode
  (S0: lambda = 80, k = 1 -> zeta = 40, a grossly overdamped "velocity lock").
* The channel has one input, so the realisable law is the least-squares projection of the ideal
  field -Pi v_f' onto it in L2(rhoA) (F_ff^+ with the beam's mass weighting):
  u = (1/m) int rhoA (-Pi v_f') ds = -(k lambda / m) sum_i b_i omega_i xi_i',
  b_i = int rhoA phi_i ds (mass-normalised modes, int rhoA phi_i phi_j = delta_ij), and
  f_f = F_ff^+ u = (m u / 2) (n, 0, n, 0): equal transverse end forces, no end moments.
* Closed loop: xi'' + (k lambda / m) b (b o omega)^T xi' + Omega^2 xi = 0, a rank-one damping.
  b_i = 0 for the antisymmetric modes (2, 4, ...): they CANNOT be reached by F_ff and keep their
  open-loop (undamped) eigenvalues. The symmetric modes (1, 3, ...) are damped; their damping
  ratios come from the closed-loop eigenvalues (:meth:`ModalVelocityFeedback.closed_loop`).
  For the S0 beam (56 mm x 10 mm, 4 modes, b_1^2/m = 0.690, b_3^2/m = 0.132) S0's
  k lambda = 80 gives mode 1 an overdamped pair of real poles (-28.6 and -1.8e5 rad/s) and mode 3
  zeta = 0.015; the stiff -1.8e5 rad/s pole is far beyond any explicit integrator at the coupled
  model's steps. The shipped study uses k lambda = 2 (k = 1, lambda = 2, beta = -1/2): mode 1
  zeta = 0.72 (poles -1214 +- 1184j rad/s), mode 3 zeta = 0.13: the largest smallest decay rate
  of the kept symmetric modes in a scan of k lambda (tests/test_s0_study.py recomputes these).

In the project's modal form the fast measurement is the modal rate vector eta_m' of the beam's
fixed-interface modal coordinates (:class:`flexdyn.assembly.linear.FastModel` coordinates) and
the chord angle theta; ``u = -g . eta_m'`` with the precomputed gain row
g = (k lambda / m) M_mm Phi (b o omega) (Phi: M_mm-orthonormal eigenvectors of (K_mm, M_mm)).

Composite (S0 eq. 15)
---------------------
U = U_s + U_f as joint torques. :class:`CooperativeComposite` returns the six joint torques; its
parts :meth:`CooperativeComposite.slow` and :meth:`CooperativeComposite.fast` can be sampled at
different rates by the caller (the study holds the slow part at 1 kHz, the fast part continuous).

On the rigid chain any realisation tau of U_s with R^T J^-T tau = U_s is exact. On the COUPLED
model (arms welded to the flexible beam) the realisation decides stability (measured in
tests/test_s0_study.py and notebooks/s0_cooperative_beam.ipynb):

* slow part ``distribution="chord"`` (default): tau_s = J_X^T U_s, J_X the Jacobian of the chord
  pose through the two end-effector points (:func:`chord_jacobian`). Collocated: the velocity
  feedback -J_X^T M_cr Kv X' only removes energy, every elastic mode decays.
  ``distribution="weighted"``: arm inertia compensated joint by joint plus grasp wrenches with end
  moments (:meth:`ObjectComputedTorque.joint_torques`); its velocity feedback gives the elastic
  modes negative damping proportional to Kv.
* fast part: :class:`ModalVelocityFeedback` (S0's F_ff channel, tau_f = J^T f_f with J =
  blkdiag(J_1, J_2) the planar ee Jacobians, the generalised force of a wrench f_f at the
  end-effectors, Siciliano et al. 2009 eq. 3.111) is exact on S0's fast model but destabilises the
  coupled chain; :class:`BoundaryRateFeedback` (end moments against the end-slope rates,
  collocated) damps every elastic mode of the coupled chain.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import NDArray

from flexdyn.assembly import object_space as osm
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UsageError,
    check_positive,
)
from flexdyn.rigid.arm import planar_chain_spec
from flexdyn.studies.s0.kernels import chord_ctc as _chord_ctc
from flexdyn.studies.s0.kernels import chord_tick as _chord_tick

Array = NDArray[np.float64]

__all__ = ["BoundaryRateFeedback", "CompositeMeasurement", "CooperativeComposite",
           "ModalMeasurement", "ModalVelocityFeedback", "ObjectComputedTorque", "ObjectMeasurement",
           "S0Reference",            "chord_jacobian", "chord_pose", "end_force_torques"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ROWS = np.array([0, 1, 5])


# --------------------------------------------------------------------------------------------
# measurements (reused in place by callers on hot paths: slots, not frozen)
# --------------------------------------------------------------------------------------------
@dataclass(slots=True)
class ObjectMeasurement:
    """Slow-law sensors: X (3,) [m, m, rad], Xd (3,) [m/s, m/s, rad/s] of the beam frame and the
    joint angles q (6,) [rad] that close the chain at X (None: closed-form IK)."""

    X: Array
    Xd: Array
    q: Array | None = None


@dataclass(slots=True)
class ModalMeasurement:
    """Fast-law sensors: chord angle theta [rad] and the fixed-interface modal rates eta_dot
    (n,) [modal/s] (FastModel coordinates)."""

    theta: float
    eta_dot: Array


@dataclass(slots=True)
class CompositeMeasurement:
    """Composite-law sensors: joint encoders q, qd (6,) [rad, rad/s] (arm 1 then arm 2), the
    chord angle theta [rad], the modal rates eta_dot (n,) of the beam and, optionally, the
    beam's end-slope rates slope_rate (2,) [rad/s] (left, right end)."""

    q: Array
    qd: Array
    theta: float
    eta_dot: Array
    slope_rate: Array | None = None


# --------------------------------------------------------------------------------------------
# reference
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class S0Reference:
    """S0 eq. (33): X_d(t) = (a sin(w t), a cos(w t) + c, theta_d), default a = 0.1 m,
    w = 1 rad/s, c = 0.1 m, theta_d = 0. ``__call__(t) -> (X_d, Xd_d, Xdd_d)`` (3,) each."""

    amplitude: float = 0.1
    omega: float = 1.0
    offset_y: float = 0.1
    theta: float = 0.0

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        a, w = self.amplitude, self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        return (np.array((a * s, a * c + self.offset_y, self.theta)),
                np.array((a * w * c, -a * w * s, 0.0)),
                np.array((-a * w * w * s, -a * w * w * c, 0.0)))


def _gain(name: str, value: Any) -> Array:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.full(3, float(a))
    elif a.shape == (3, 3):
        if np.any(a - np.diag(np.diag(a))):
            raise ShapeError(f"{name}: expected a diagonal gain, got off-diagonal entries",
                             name=name, expected="diagonal", got=a.tolist())
        a = np.diag(a).copy()
    if a.shape != (3,):
        raise ShapeError(f"{name}: expected a scalar, (3,) or diagonal (3, 3), got {a.shape}",
                         name=name, expected=(3,), got=a.shape)
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise NonPhysicalError(f"{name}: expected positive finite gains, got {a.tolist()}",
                               name=name, expected="> 0", got=a.tolist())
    return a


class ObjectComputedTorque:
    """S0 eq. (26) on the slow model (module docstring).

    U_s = M_cr (Xdd_d + Kv e' + Kp e) + C_cr Xd + G_cr with e = X_d - X.
    ``ctc(t, ObjectMeasurement) -> U_s`` (3,) [N, N, N m];
    :meth:`joint_torques` ``(t, q, qd) -> tau`` (6,) [N m] through the load distribution.

    Parameters
    ----------
    model : ObjectSpaceModel
        Slow (rigid-beam) object-space model of the two arms and the beam
        (:class:`~flexdyn.assembly.object_space.ObjectSpaceModel`, e.g.
        :func:`~flexdyn.studies.s0.model.s0_model`).
    reference : callable or None, optional
        ``t -> (X_d, Xd_d, Xdd_d)``, each (3,) [m, m, rad] and their first and second time
        derivatives, of the beam's chord frame in world axes; None: :class:`S0Reference`.
    Kp : float or array_like, optional
        Position gain [1/s^2], positive diagonal: scalar, (3,) or diagonal (3, 3) (S0: 900).
    Kv : float or array_like, optional
        Velocity gain [1/s], positive diagonal: scalar, (3,) or diagonal (3, 3) (S0: 60).
    """

    def __init__(self, model: osm.ObjectSpaceModel,
                 reference: Callable[[float], tuple[Array, Array, Array]] | None = None, *,
                 Kp: Any = 900.0, Kv: Any = 60.0) -> None:
        self.model = model
        self.data = model.create_data()
        self.reference = S0Reference() if reference is None else reference
        self.Kp = _gain("Kp", Kp)
        self.Kv = _gain("Kv", Kv)
        self._qw = model._q_weight

    def acceleration(self, t: float, X: Array, Xd: Array) -> Array:
        """Commanded object acceleration a = Xdd_d + Kv (Xd_d - Xd) + Kp (X_d - X) (3,).

        Parameters
        ----------
        t : float
            Time [s] at which the reference is evaluated.
        X : (3,) array_like
            Measured pose (x0, y0, theta) [m, m, rad] of the beam frame, world axes.
        Xd : (3,) array_like
            Measured rate of ``X`` [m/s, m/s, rad/s].

        Returns
        -------
        (3,) ndarray
            Commanded acceleration [m/s^2, m/s^2, rad/s^2].
        """
        Xr, Xdr, Xddr = self.reference(t)
        return Xddr + self.Kv * (Xdr - Xd) + self.Kp * (Xr - X)

    def __call__(self, t: float, m: ObjectMeasurement) -> Array:
        M, c, G = osm.terms(self.model, self.data, m.X, m.Xd, m.q)
        return M @ self.acceleration(t, np.asarray(m.X, float), np.asarray(m.Xd, float)) + c + G

    def joint_torques(self, t: float, q: Array, qd: Array, X: Array | None = None,
                      Xd: Array | None = None) -> Array:
        """tau (6,) = distribute(q, qd, U_s) with X, Xd from arm 1 at (q, qd), one evaluation;
        ``X``, ``Xd`` (3,) override the pose used in the error (e.g. :func:`chord_pose` on a
        flexible beam, where arm 1's end angle includes the beam's end slope).

        Parameters
        ----------
        t : float
            Time [s] at which the reference is evaluated.
        q : (6,) array_like
            Joint angles [rad], arm 1 then arm 2.
        qd : (6,) array_like
            Joint rates [rad/s], same order as ``q``.
        X : (3,) array_like or None, optional
            Pose (x0, y0, theta) [m, m, rad] used in the error e = X_d - X, world axes;
            None: the object pose from arm 1's forward kinematics at ``q``.
        Xd : (3,) array_like or None, optional
            Rate of ``X`` [m/s, m/s, rad/s]; None: from arm 1 at (q, qd).

        Returns
        -------
        (6,) ndarray
            Joint torques tau [N m], arm 1 then arm 2.
        """
        model, d = self.model, self.data
        osm.evaluate_state(model, d, q, None, None, qd)
        a = self.acceleration(t, d.X if X is None else X, d.Xd if Xd is None else Xd)
        qdd = d.A.dot(a) + d.a0
        Uo = model.M_o.dot(a) + model.G_o
        R = d.R
        QiR = self._qw[:, None] * R
        f_o = QiR.dot(osm.solve_spd(R.T.dot(QiR), Uo))
        Mx = d.Mx
        return Mx[:, 0:6].dot(qdd) + Mx[:, 6] + d.J.T.dot(f_o)


# --------------------------------------------------------------------------------------------
# fast law
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FastClosedLoop:
    """Closed-loop modal data of :class:`ModalVelocityFeedback`: per mode i (ascending
    frequency) omega (rad/s), b2_over_m = b_i^2 / m (effective mass fraction), reachable
    (b_i != 0), ideal_zeta = k lambda / 2, zeta (from the closed-loop eigenvalues assigned to
    mode i; 1 for an overdamped pair, value of its slower real pole in ``decay_rate``) and
    decay_rate (-max Re of the eigenvalues assigned to mode i, 1/s); eigenvalues (2n,)."""

    omega: Array
    b2_over_m: Array
    reachable: Array
    ideal_zeta: float
    zeta: Array
    decay_rate: Array
    eigenvalues: Array


class ModalVelocityFeedback:
    """S0 eq. (32) realised through the single F_ff channel (module docstring).

    f_f = -Pi F_ff^+ v_f', Pi = k lambda A^(1/2), projected on the one channel:
    u = -g . eta_dot, f_f = (m u / 2)(n, 0, n, 0). :meth:`from_fast_model` builds it from a
    :class:`~flexdyn.assembly.linear.FastModel`.
    ``vfc(t, ModalMeasurement) -> f_f`` (6,) = (F1x, F1y, M1, F2x, F2y, M2) [N, N m], the loads
    of the arms ON the beam ends; :meth:`channel` gives the scalar u [m/s^2].

    Parameters
    ----------
    M_mm : (n, n) array_like
        Modal mass matrix of the beam's fixed-interface modes (symmetric positive definite).
    K_mm : (n, n) array_like
        Modal stiffness matrix of the same modes (symmetric positive definite).
    b : (n,) array_like
        b_j = int rhoA psi_j ds [kg], the generalised force of a unit uniform transverse
        acceleration on the basis columns psi_j.
    mass : float
        Beam mass m [kg], > 0.
    lam : float, optional
        lambda of Q = lambda A^beta [dimensionless], > 0 (S0: 80; the study uses 2).
    k : float, optional
        Feedback gain k of Pi = k Q A [dimensionless], > 0.
    beta : float, optional
        Exponent of Q = lambda A^beta; only -1/2 (Pi = k lambda A^(1/2)) is implemented.
    reach_tol : float, optional
        Relative |b_i| / max |b| below which a mode counts as unreachable by the channel.
    """

    def __init__(self, M_mm: Any, K_mm: Any, b: Any, mass: float, *, lam: float = 2.0,
                 k: float = 1.0, beta: float = -0.5, reach_tol: float = 1e-8) -> None:
        M = np.asarray(M_mm, dtype=float)
        K = np.asarray(K_mm, dtype=float)
        n = M.shape[0]
        if M.shape != (n, n) or K.shape != (n, n):
            raise ShapeError(f"M_mm, K_mm: expected (n, n), got {M.shape} and {K.shape}",
                             name="M_mm", expected=(n, n), got=(M.shape, K.shape))
        b = np.asarray(b, dtype=float).reshape(-1)
        if b.shape != (n,):
            raise ShapeError(f"b: expected shape ({n},), got {b.shape}", name="b",
                             expected=(n,), got=b.shape)
        if beta != -0.5:
            raise NonPhysicalError(f"beta: expected -1/2 (Pi = k lambda A^(1/2)), got {beta}",
                                   name="beta", expected=-0.5, got=beta)
        self.mass = check_positive("mass", mass)
        self.lam = check_positive("lam", lam)
        self.k = check_positive("k", k)
        self.beta = beta
        w2, Phi = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
        if np.any(w2 <= 0.0):
            raise NonPhysicalError(f"K_mm: expected positive definite, got eigenvalues {w2}",
                                   name="K_mm", expected="> 0", got=w2.tolist())
        self.omega = np.sqrt(w2)
        self.Phi = Phi
        self.b_modal = Phi.T @ b
        scale = float(np.max(np.abs(self.b_modal)))
        self.reachable = np.abs(self.b_modal) > reach_tol * scale
        kl = self.k * self.lam
        self.gain = (kl / self.mass) * (M @ Phi @ (self.b_modal * self.omega))  # u = -g . etad
        self.gain.setflags(write=False)
        self._f = np.zeros(6)

    @classmethod
    def from_fast_model(cls, fast: Any, mass: float, theta: float = 0.0,
                        **kw: Any) -> ModalVelocityFeedback:
        """From a :class:`~flexdyn.assembly.linear.FastModel` (its F_map is
        b n^T-structured: b = F_map @ (m/2)(n, 0, n, 0), n the chord normal at ``theta``).

        Parameters
        ----------
        fast : FastModel
            Fast model whose ``M_mm``, ``K_mm`` (n, n) and end-load map ``F_map`` (n, 6) are used.
        mass : float
            Beam mass m [kg], > 0.
        theta : float, optional
            Chord angle [rad] at which the chord normal n = (-sin theta, cos theta) is taken.
        **kw
            ``lam``, ``k``, ``beta``, ``reach_tol`` of the constructor.

        Returns
        -------
        ModalVelocityFeedback
        """
        n = (-math.sin(theta), math.cos(theta))
        f_unit = 0.5 * mass * np.array((n[0], n[1], 0.0, n[0], n[1], 0.0))
        return cls(fast.M_mm, fast.K_mm, np.asarray(fast.F_map) @ f_unit, mass, **kw)

    def channel(self, eta_dot: Array) -> float:
        """u = -g . eta_dot [m/s^2], the uniform transverse acceleration commanded.

        Parameters
        ----------
        eta_dot : (n,) array_like
            Fixed-interface modal rates of the beam [modal/s] (FastModel coordinates).

        Returns
        -------
        float
            u [m/s^2].
        """
        return -float(self.gain.dot(eta_dot))

    def end_forces(self, theta: float, u: float) -> Array:
        """f_f = F_ff^+ u = (m u / 2)(n, 0, n, 0) (6,), n = (-sin theta, cos theta).

        Parameters
        ----------
        theta : float
            Chord angle [rad], world axes.
        u : float
            Commanded uniform transverse acceleration [m/s^2] (:meth:`channel`).

        Returns
        -------
        (6,) ndarray
            End loads (F1x, F1y, M1, F2x, F2y, M2) [N, N, N m, N, N, N m] of the arms on the
            beam ends, world axes.
        """
        h = 0.5 * self.mass * u
        f = self._f
        f[0] = f[3] = -h * math.sin(theta)
        f[1] = f[4] = h * math.cos(theta)
        return f.copy()

    def __call__(self, t: float, m: ModalMeasurement) -> Array:
        return self.end_forces(m.theta, self.channel(m.eta_dot))

    def closed_loop_matrix(self) -> Array:
        """(2n, 2n) first-order matrix of xi'' + (k lambda/m) b (b o omega)^T xi' + Omega^2 xi = 0
        (mass-normalised modal coordinates xi, state (xi, xi'))."""
        n = self.omega.size
        D = (self.k * self.lam / self.mass) * np.outer(self.b_modal, self.b_modal * self.omega)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(self.omega ** 2), -D]])

    def closed_loop(self) -> FastClosedLoop:
        """Eigen-analysis of :meth:`closed_loop_matrix`: each eigenvalue is assigned to the mode
        whose coordinate dominates its eigenvector (module docstring)."""
        A = self.closed_loop_matrix()
        ev, V = np.linalg.eig(A)
        n = self.omega.size
        owner = np.argmax(np.abs(V[:n]) * np.abs(ev)[None, :] + np.abs(V[n:]), axis=0)
        zeta = np.ones(n)
        decay = np.zeros(n)
        for i in range(n):
            lam_i = ev[owner == i]
            if lam_i.size == 0:
                continue
            decay[i] = -float(np.max(lam_i.real))
            osc = lam_i[np.abs(lam_i.imag) > 1e-9 * np.abs(lam_i)]
            if osc.size:
                z = osc[0]
                zeta[i] = -z.real / abs(z)
        return FastClosedLoop(omega=self.omega.copy(), b2_over_m=self.b_modal ** 2 / self.mass,
                              reachable=self.reachable.copy(),
                              ideal_zeta=0.5 * self.k * self.lam, zeta=zeta, decay_rate=decay,
                              eigenvalues=ev)


# --------------------------------------------------------------------------------------------
# composite
# --------------------------------------------------------------------------------------------
def end_force_torques(model: osm.ObjectSpaceModel, data: Any, q: Array, f: Array) -> Array:
    """tau = J(q)^T f (6,): the joint torques whose generalised force equals the wrenches
    f = (F1x, F1y, M1, F2x, F2y, M2) (6,) applied at the two end-effectors (world axes)."""
    tau = np.empty(6)
    for i in (0, 1):
        s = slice(3 * i, 3 * i + 3)
        arm = model.arms[i]
        J = pin.computeFrameJacobian(arm.model, data.pdata[i], q[s], model._fids[i], _LWA)
        tau[s] = J[_ROWS].T.dot(f[s])
    return tau


def chord_pose(model: osm.ObjectSpaceModel, data: Any, q: Array, qd: Array
               ) -> tuple[Array, Array]:
    """Pose X (3,) and rate Xd (3,) of the CHORD through the two end-effector points, from the
    joint encoders only: (x0, y0) = (p_1 + p_2)/2, theta = atan2(p_2 - p_1); equals the beam's
    chord frame of :mod:`flexdyn.beam.floating` up to the (second-order) foreshortening
    asymmetry, and is insensitive to the beam's end slopes."""
    p, pd = [], []
    for i in (0, 1):
        s = slice(3 * i, 3 * i + 3)
        arm = model.arms[i]
        d = data.pdata[i]
        J = pin.computeFrameJacobian(arm.model, d, q[s], model._fids[i], _LWA)
        p.append(d.oMf[model._fids[i]].translation[:2].copy())
        pd.append(J[:2].dot(qd[s]))
    dl, dd = p[1] - p[0], pd[1] - pd[0]
    L2 = float(dl.dot(dl))
    X = np.array((0.5 * (p[0][0] + p[1][0]), 0.5 * (p[0][1] + p[1][1]),
                  math.atan2(dl[1], dl[0])))
    Xd = np.array((0.5 * (pd[0][0] + pd[1][0]), 0.5 * (pd[0][1] + pd[1][1]),
                   (dl[0] * dd[1] - dl[1] * dd[0]) / L2))
    return X, Xd


def chord_jacobian(model: osm.ObjectSpaceModel, data: Any, q: Array
                   ) -> tuple[Array, Array, Array]:
    """Chord pose X (3,), its Jacobian J_X = dX/dq (3, 6) and the end-effector angular-rate rows
    Jw (2, 6) at the joint angles q (6,), from the joint encoders only (:func:`chord_pose`).

    With p_i the end-effector points and J_i their planar Jacobians (rows x, y; world axes):
    d(x0, y0) = (J_1 qd_1 + J_2 qd_2)/2, d theta = n . (J_2 qd_2 - J_1 qd_1) / |p_2 - p_1| with
    n = (-dl_y, dl_x)/|dl| the chord normal. Jw[i] is arm i's orientation row (all ones for a
    planar arm: d phi_i = sum_k qd_ik)."""
    JX = np.zeros((3, 6))
    Jw = np.zeros((2, 6))
    p = []
    for i in (0, 1):
        s = slice(3 * i, 3 * i + 3)
        arm = model.arms[i]
        d = data.pdata[i]
        J = pin.computeFrameJacobian(arm.model, d, q[s], model._fids[i], _LWA)
        p.append(d.oMf[model._fids[i]].translation)
        JX[0:2, s] = 0.5 * J[0:2]
        Jw[i, s] = J[5]
        if i == 0:
            J1 = J[0:2].copy()
        else:
            J2 = J[0:2]
    dx, dy = p[1][0] - p[0][0], p[1][1] - p[0][1]
    L2 = dx * dx + dy * dy
    nx, ny = -dy / L2, dx / L2
    JX[2, 0:3] = -(nx * J1[0] + ny * J1[1])
    JX[2, 3:6] = nx * J2[0] + ny * J2[1]
    X = np.array((0.5 * (p[0][0] + p[1][0]), 0.5 * (p[0][1] + p[1][1]), math.atan2(dy, dx)))
    return X, JX, Jw


class BoundaryRateFeedback:
    """Collocated fast law for the COUPLED model: velocity feedback of the beam's boundary slope
    rates through the end moments (flexdyn's realisation of S0 eq. 32 on the arms + beam chain).

    The gripper of arm i is welded to the beam end, so its orientation is phi_i = theta +
    v_f'(end_i) (+ the grasp offset): the end-slope rate is w_i - theta', both from the joint
    encoders (:func:`chord_jacobian`). The law applies the end moments

        M_i = -c (w_i - theta'),   i = 1, 2,   f_f = (0, 0, M_1, 0, 0, M_2),   tau_f = J^T f_f,

    c [N m s/rad] > 0. The end moment is power-conjugate to the end-slope rate, so the law only
    removes energy: P = -c sum_i (w_i - theta')^2 <= 0 (collocated velocity feedback, Balas,
    "Direct velocity feedback control of large space structures", J. Guid. Control 2(3), 1979).
    S0's own channel F_ff (equal transverse end forces, a uniform load on the beam) is NOT
    collocated with the fixed-interface modal rates once the arms' inertia sits between the
    actuators and the beam: with S0's sign it destabilises the coupled model (growth 1.8e3 1/s),
    with the opposite sign the undamped chain still grows (0.43 1/s) (tests/test_s0_study.py).
    ``law(t, measurement)`` / ``torques(q, qd)`` -> tau_f (6,) [N m].

    Parameters
    ----------
    model : ObjectSpaceModel
        Object-space model of the two arms
        (:class:`~flexdyn.assembly.object_space.ObjectSpaceModel`); its arms' Jacobians map
        the end moments to joint torques.
    c : float
        Damping gain c [N m s/rad], > 0.
    """

    def __init__(self, model: osm.ObjectSpaceModel, c: float) -> None:
        self.model = model
        self.data = model.create_data()
        self.c = check_positive("c", c)
        # orientation rows of the end-effector Jacobians: constant for planar arms
        self._Jw = (np.array([arm._planar_w[f] for arm, f in zip(model.arms, model._fids,
                                                                  strict=True)])
                    if all(arm.is_planar for arm in model.arms) else None)

    def torques_from_slopes(self, slope_rate: Array) -> Array:
        """tau_f (6,) [N m] from the measured end-slope rates (2,) [rad/s] (strain or
        inclination sensors at the beam ends): on the weld constraints w_i - theta' equals the
        end-slope rate exactly, so this is the same law as :meth:`torques` without the
        kinematics (tests/test_s0_study.py). Planar arms only (constant orientation rows).

        Parameters
        ----------
        slope_rate : (2,) array_like
            End-slope rates of the beam [rad/s] relative to its chord (left, right end).

        Returns
        -------
        (6,) ndarray
            tau_f [N m], arm 1 then arm 2.
        """
        if self._Jw is None:
            raise UsageError("BoundaryRateFeedback.torques_from_slopes: expected planar arms "
                             "(constant orientation rows), got a non-planar arm")
        M = -self.c * np.asarray(slope_rate, dtype=float)
        return np.concatenate((self._Jw[0] * M[0], self._Jw[1] * M[1]))

    def _eval(self, q: Array, qd: Array) -> tuple[Array, Array]:
        """(M_1, M_2) [N m] and the orientation rows Jw (2, 3) of the two arms."""
        model, d = self.model, self.data
        w = np.empty(2)
        Jw = np.empty((2, 3))
        gd = []
        g = []
        for i in (0, 1):
            s = slice(3 * i, 3 * i + 3)
            J = pin.computeFrameJacobian(model.arms[i].model, d.pdata[i], q[s], model._fids[i],
                                         _LWA)
            v = J.dot(qd[s])
            w[i] = v[5]
            Jw[i] = J[5]
            gd.append(v)
            g.append(d.pdata[i].oMf[model._fids[i]].translation)
        dx, dy = g[1][0] - g[0][0], g[1][1] - g[0][1]
        thd = (dx * (gd[1][1] - gd[0][1]) - dy * (gd[1][0] - gd[0][0])) / (dx * dx + dy * dy)
        return -self.c * (w - thd), Jw

    def __call__(self, t: float, m: CompositeMeasurement) -> Array:
        """tau_f (6,) [N m] from the joint encoders of the measurement."""
        return self.torques(m.q, m.qd)

    def torques_from(self, J: Array, JX: Array, qd: Array) -> Array:
        """:meth:`torques` from an object-space evaluation already at q (``J`` the (6, 6)
        block-diagonal planar Jacobian with orientation rows 2 and 5, ``JX`` the chord
        Jacobian: :class:`~flexdyn.assembly.object_space.ObjectSpaceData` after a chord
        evaluation).

        Parameters
        ----------
        J : (6, 6) ndarray
            Block-diagonal planar Jacobian of the two end-effectors (rows x, y, phi per arm;
            world axes) at q.
        JX : (3, 6) ndarray
            Chord Jacobian dX/dq at q (:func:`chord_jacobian`).
        qd : (6,) array_like
            Joint rates [rad/s], arm 1 then arm 2.

        Returns
        -------
        (6,) ndarray
            tau_f [N m].
        """
        thd = JX[2].dot(qd)
        M1 = -self.c * (J[2, 0:3].dot(qd[0:3]) - thd)
        M2 = -self.c * (J[5, 3:6].dot(qd[3:6]) - thd)
        return np.concatenate((J[2, 0:3] * M1, J[5, 3:6] * M2))

    def moments(self, q: Array, qd: Array) -> Array:
        """(M_1, M_2) [N m] at the joint state (q, qd) (6,) each.

        Parameters
        ----------
        q : (6,) array_like
            Joint angles [rad], arm 1 then arm 2.
        qd : (6,) array_like
            Joint rates [rad/s].

        Returns
        -------
        (2,) ndarray
            End moments M_i = -c (w_i - theta') [N m] of arm 1 and arm 2 on the beam.
        """
        return self._eval(q, qd)[0]

    def torques(self, q: Array, qd: Array) -> Array:
        """tau_f = J^T (0, 0, M_1, 0, 0, M_2) = (Jw_1 M_1, Jw_2 M_2) (6,) [N m], Jw_i the
        orientation row of arm i's planar Jacobian (all ones for the S0 arms).

        Parameters
        ----------
        q : (6,) array_like
            Joint angles [rad], arm 1 then arm 2.
        qd : (6,) array_like
            Joint rates [rad/s].

        Returns
        -------
        (6,) ndarray
            tau_f [N m].
        """
        M, Jw = self._eval(q, qd)
        return np.concatenate((Jw[0] * M[0], Jw[1] * M[1]))


@dataclass
class CooperativeComposite:
    """U = U_s + U_f (S0 eq. 15) as joint torques: ``composite(t, CompositeMeasurement) ->
    tau`` (6,) [N m] = ``slow(t, m) + fast(t, m)``.

    Slow part, ``distribution``:

    * ``"chord"`` (default; the coupled model): U_s (S0 eq. 26) evaluated on the slow model at
      the measured chord pose, realised as tau_s = J_X^T U_s with J_X = dX/dq the chord
      Jacobian (:func:`chord_jacobian`). Since R^T J^-T J^T J_X^T = (J_X J^-1 R)^T = I on the
      rigid chain, this is the same exact linearisation of the slow model (U_cr = U_s) with the
      grasp wrenches f = C^T U_s: the end forces carry the object wrench (the moment as a force
      couple), no end moments. On the flexible chain it is collocated: the feedback part
      -J_X^T M_cr (Kv X' + Kp e) does negative work on any motion with M_cr Kv > 0, so it cannot
      pump energy into the elastic modes. The alternative is unstable there:
    * ``"weighted"``: tau_s = :meth:`ObjectComputedTorque.joint_torques` (arm inertia
      compensated joint by joint, grasp wrenches by the weighted pseudo-inverse with end
      moments). Exact on the rigid chain; on the flexible chain its velocity feedback
      injects energy into the elastic modes (closed-loop growth rates proportional to Kv,
      tests/test_s0_study.py).

    ``use_chord``: error on :func:`chord_pose` (default) or on arm 1's end-effector pose (only
    with ``"weighted"``).

    Fast part, ``vfc``: :class:`ModalVelocityFeedback` (S0's F_ff channel, tau_f = J^T f_f) or
    :class:`BoundaryRateFeedback` (collocated end moments on the end-slope rates) or None.

    Parameters
    ----------
    ctc : ObjectComputedTorque
        Slow law U_s (S0 eq. 26) with its model, reference and gains.
    vfc : ModalVelocityFeedback or BoundaryRateFeedback or None, optional
        Fast law; None: no fast part (tau_f = 0).
    use_chord : bool, optional
        With ``"weighted"``: error on :func:`chord_pose` (True) or on arm 1's end-effector
        pose (False). ``"chord"`` always uses the chord pose.
    distribution : {"chord", "weighted"}, optional
        Realisation of U_s as joint torques (above).
    compiled : bool, optional
        With ``"chord"``: evaluate through the compiled kernels of
        :mod:`flexdyn.studies.s0.kernels` (same equations) instead of the numpy path.
    """

    ctc: ObjectComputedTorque
    vfc: ModalVelocityFeedback | BoundaryRateFeedback | None = None
    use_chord: bool = True
    distribution: str = "chord"
    compiled: bool = True
    _data: Any = field(default=None, init=False, repr=False)
    _work: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.distribution not in ("chord", "weighted"):
            raise NonPhysicalError(f"distribution: expected 'chord' or 'weighted', got "
                                   f"{self.distribution!r}", name="distribution",
                                   expected=("chord", "weighted"), got=self.distribution)
        self._data = self.ctc.model.create_data()
        self._work = (np.zeros(6), np.zeros(3), np.zeros(3), np.zeros(3))
        # the compiled tick's arm constants (planar-chain kernel, from Pinocchio at q = 0) in
        # the stacked layout of flexdyn.studies.s0.kernels.chord_tick; None (non-planar
        # arms, or arms under different gravity): Pinocchio calls
        model = self.ctc.model
        specs = [planar_chain_spec(arm, (fid,)) for arm, fid in zip(model.arms, model._fids,
                                                                     strict=True)]
        self._tick_tables: tuple | None = None
        if all(c is not None for c in specs) and np.array_equal(specs[0][8], specs[1][8]):
            rows, ja, fa = [], 0, 0
            for i, c in enumerate(specs):
                rows.append((3 * i, c[0].size, 0, c[6].size, ja, fa))
                ja += c[0].size
                fa += c[6].size
            cat = [np.ascontiguousarray(np.concatenate([c[k] for c in specs]))
                   for k in range(8)]
            self._tick_tables = (np.array(rows, dtype=np.int64), *cat[:6], np.zeros(ja),
                                 *cat[6:], np.ascontiguousarray(specs[0][8], dtype=float))

    def _compiled_chord(self, t: float, q: Array, qd: Array, c_b: float) -> Array:
        """tau_s (+ boundary tau_f when c_b > 0) (6,) through the compiled kernel
        :func:`flexdyn.studies.s0.kernels.chord_ctc` (same equations as the numpy
        path); for planar arms in one call of ``flexdyn.studies.s0.kernels.chord_tick``
        (the arms' terms from the planar-chain kernel), else with Pinocchio's terms."""
        model, d = self.ctc.model, self._data
        tau, X, Xd, zero = self._work
        ctc = self.ctc
        Xr, Xdr, Xddr = ctc.reference(t)
        if self._tick_tables is not None:
            det1, det2 = _chord_tick(np.ascontiguousarray(q, dtype=float),
                                     np.ascontiguousarray(qd, dtype=float), Xr, Xdr, Xddr,
                                     *self._tick_tables, model._p, model.M_o, model.G_o, ctc.Kp,
                                     ctc.Kv, c_b, tau, X, Xd)
        else:
            terms = []  # per arm: frame Jacobian, grasp point, M, nle, classical Jdot qd
            for i, s in ((0, slice(0, 3)), (1, slice(3, 6))):
                m, pd, fid = model.arms[i].model, d.pdata[i], model._fids[i]
                qi, vi = q[s], qd[s]
                J6 = pin.computeFrameJacobian(m, pd, qi, fid, _LWA)
                g = pd.oMf[fid].translation
                M = pin.crba(m, pd, qi)
                nle = pin.nonLinearEffects(m, pd, qi, vi)
                pin.forwardKinematics(m, pd, qi, vi, zero)
                terms.append((J6, g, M, nle, pin.getFrameClassicalAcceleration(m, pd, fid,
                                                                              _LWA).vector))
            (J61, g1, M1, n1, b1), (J62, g2, M2, n2, b2) = terms
            det1, det2 = _chord_ctc(J61, J62, M1, M2, n1, n2, b1, b2, g1, g2, model._p, qd, Xr,
                                    Xdr, Xddr, ctc.Kp, ctc.Kv, model.M_o, model.G_o, c_b, tau, X,
                                    Xd)
        if abs(det1) < model.det_tol or abs(det2) < model.det_tol:
            raise SingularConfigurationError(
                f"chord CTC: expected |det J_i| >= {model.det_tol:g} for both arms, got "
                f"|det J_1| = {abs(det1):.3e}, |det J_2| = {abs(det2):.3e} at q = {q.tolist()}",
                expected=model.det_tol, got=(abs(det1), abs(det2)), q=np.array(q))
        return tau.copy()

    def slow(self, t: float, m: CompositeMeasurement) -> Array:
        """Slow part tau_s (6,) [N m] (class docstring).

        Parameters
        ----------
        t : float
            Time [s].
        m : CompositeMeasurement
            Joint encoders q, qd (6,) [rad, rad/s] (the only fields used).

        Returns
        -------
        (6,) ndarray
            tau_s [N m], arm 1 then arm 2.
        """
        if self.distribution == "chord" and self.compiled:
            return self._compiled_chord(t, m.q, m.qd, 0.0)
        if self.distribution == "chord":
            model, d = self.ctc.model, self._data
            osm.evaluate_state(model, d, m.q, None, None, m.qd, chord=True)
            a = self.ctc.acceleration(t, d.X, d.Xd)
            return d.JX.T.dot(d.Mcr.dot(a) + d.cg + model.G_o)
        if self.use_chord:
            X, Xd = chord_pose(self.ctc.model, self._data, m.q, m.qd)
            return self.ctc.joint_torques(t, m.q, m.qd, X, Xd)
        return self.ctc.joint_torques(t, m.q, m.qd)

    def fast(self, t: float, m: CompositeMeasurement) -> Array:
        """Fast part tau_f (6,) [N m].

        Parameters
        ----------
        t : float
            Time [s].
        m : CompositeMeasurement
            Joint encoders q, qd (6,) [rad, rad/s], chord angle theta [rad], modal rates
            eta_dot (n,) and optional end-slope rates slope_rate (2,) [rad/s].

        Returns
        -------
        (6,) ndarray
            tau_f [N m]; zeros without ``vfc``.
        """
        if self.vfc is None:
            return np.zeros(6)
        if isinstance(self.vfc, BoundaryRateFeedback):
            if m.slope_rate is not None and self.vfc._Jw is not None:
                return self.vfc.torques_from_slopes(m.slope_rate)
            return self.vfc(t, m)
        f = self.vfc.end_forces(m.theta, self.vfc.channel(m.eta_dot))
        return end_force_torques(self.ctc.model, self._data, m.q, f)

    def __call__(self, t: float, m: CompositeMeasurement) -> Array:
        if (self.distribution == "chord" and self.compiled
                and isinstance(self.vfc, BoundaryRateFeedback)):
            return self._compiled_chord(t, m.q, m.qd, self.vfc.c)
        tau = self.slow(t, m)
        if self.distribution == "chord" and isinstance(self.vfc, BoundaryRateFeedback):
            d = self._data  # the slow part's chord evaluation at m.q: reuse its Jacobians
            return tau + self.vfc.torques_from(d.J, d.JX, m.qd)
        return tau + self.fast(t, m)
