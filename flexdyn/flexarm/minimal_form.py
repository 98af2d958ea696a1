"""S1-form terms of a :class:`~flexdyn.flexarm.model.FlexArm`, computed from its assembly.

Minimal coordinates (S1 "Model"; De Luca & Siciliano 1991):
nu = (theta, delta, q_m), nu = S q - offsets with S (n_nu, nv) CONSTANT (joint-angle rows G,
unit rows of the modal and motor coordinates; :mod:`flexdyn.flexarm.model`). The velocities
follow from the constraint Jacobian A (nc, nv) of the pins:

    [A; S] v = [0; nudot]        =>   v = T(q) nudot,   T = [A; S]^-1 [0; I]   (nv, n_nu),
    [A; S] a0 = [-Adot v; 0]     =>   a = T nuddot + a0   (a0 the acceleration at nuddot = 0;
                                      S a0 = 0 because S is constant),

so A T = 0 (T^T removes the multipliers) and S T = I. Projecting M a + h = Q + A^T lam with
T^T (Kane's method / the null-space method: Bauchau, *Flexible Multibody Dynamics*, 2011,
sec. 12.5; Garcia de Jalon & Bayo, *Kinematic and Dynamic Simulation of Multibody Systems*,
1994, ch. 5):

    B(nu) nuddot + H(nu, nudot) + K nu + D nudot = E tau,
    B = T^T M T + B_rotor   (symmetric positive definite; B_rotor the constant inertia of
                             hub rotors on the joint rates, model.py ``hub_rotors="joint"``),
    H = T^T (M a0 + h) - K_body nu - D_body nudot   (velocity and gravity terms only),

where h is the stacked body bias (it contains the modal K delta + D deltadot and the motor
damping, removed again as the constant blocks K_body, D_body), K = K_body + K_joint,
D = D_body + D_joint (modal stiffness/damping; joint springs [[k, -k], [-k, k]] on
(theta_i, q_m,i), transmission and joint damping), E (n_nu, nj) the input map (unit vector of
theta_i for a rigid joint, of q_m,i for a flexible one). The same equations are what the
assembly integrates: tests check B nuddot + H + K nu + D nudot = E tau against the KKT
accelerations (S a) at random states.

Inverse-inertia blocks (S1): with B partitioned by (theta, delta) (motors excluded: their
inertia is decoupled), B^-1 = [[B11, B12], [B21, B22]].

Singular perturbation (S1, "Two time scales"; Siciliano & Book, "A singular perturbation
approach to control of lightweight flexible manipulators", IJRR 7(4), 1988): eps = 1/K_m with
K_m the smallest eigenvalue of the modal stiffness, delta = eps z, K_s = eps K.
Slow model (eps = 0, on the quasi-static manifold delta = 0, deltadot = 0):
    thetaddot = B_r^-1 (tau_s - H_r - D_r thetadot),   B_r = (B11 - B12 B22^-1 B21)^-1,
which equals the (theta, theta) block of B at delta = 0 (block inversion identity; tested), and
the quasi-static force K_s z_bar = B22^-1 B21 (tau_s - H_r) - H_f (rigid rows r, flexible f).
Fast model at a frozen slow state, stretched time t_f = t / sqrt(eps), z1 = z - z_bar,
z2 = dz/dt_f:  [z1; z2]' = A_f [z1; z2] + B_f tau_f,
    A_f = [[0, I], [-B22 K_s, -sqrt(eps) B22 D_f]],   B_f = [[0], [B21]];
its eigenvalues are +-i omega_k sqrt(eps) with omega_k the joints-free (pinned) frequencies.

Alternate model (S4's "alternate model that drops rigid-flexible coupling"), as defined here:
the off-diagonal inertia blocks B_theta,delta and B_delta,theta are set to zero; everything else
(H with all its velocity terms, K, D, E) is kept. So theta'' = B_tt^-1 (E tau - H - K nu -
D nudot)_theta, delta'' = B_dd^-1 (...)_delta: the joint torques no longer drive the modes
through inertia (only through the velocity terms), nor do the modal accelerations react on
the joints. It is not a Lagrangian model: its energy is not conserved (by design of S4's
comparison). Motors (flexible joints) keep their own decoupled row.

Configuration-dependent frequencies (item 4): about an equilibrium nu0 (gravity: the static
deflection and the holding torque are solved for), M_r = B(nu0) and K_r = d/dnu (H(nu, 0) +
K nu) at nu0 by central differences (step 1e-6), restricted to the moving coordinates:
``joints="locked"`` holds every actuated coordinate (theta_i of rigid joints, q_m,i of flexible
joints: clamped rotors, the link side still swings on its spring), ``"free"`` leaves them free
(zero torque: planar rigid-body modes at 0 Hz without gravity), ``"pd"`` adds a joint
stiffness kp on the actuated coordinates (a PD loop's position gain; its damping does not change
the undamped frequencies). Frequencies from scipy.linalg.eigh(K_r, M_r).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.assembly import planar
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError
from flexdyn.flexarm.model import FlexArm

Array = NDArray[np.float64]

__all__ = ["FlexibleArmTerms", "SlowModel", "FastModel", "velocity_map", "flexible_arm_terms",
           "alternate_accelerations", "nu_accelerations", "slow_model", "fast_model",
           "static_deflection", "frequencies"]

_FD = 1e-6


def velocity_map(arm: FlexArm, q: ArrayLike) -> Array:
    """T(q) (nv, n_nu): v = T nudot (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    q : array_like, shape (nv,)
        Assembly coordinates.
    """
    q = np.asarray(q, float)
    _, A, _ = planar.constraints(arm.asm, q)
    W = np.vstack([A, arm.S])
    rhs = np.zeros((arm.nv, arm.n_nu))
    rhs[A.shape[0]:] = np.eye(arm.n_nu)
    return _solve(W, rhs)


def _solve(W: Array, rhs: Array) -> Array:
    try:
        return np.linalg.solve(W, rhs)
    except np.linalg.LinAlgError:
        raise SingularConfigurationError("[A; S] is singular: the joint coordinates do not "
                                         "parametrise the arm here", expected="regular",
                                         got="singular") from None


@dataclass(frozen=True)
class FlexibleArmTerms:
    """S1-form terms at one state (module docstring). Shapes: T (nv, n_nu), a0 (nv,),
    B (n_nu, n_nu), H (n_nu,), K, D (n_nu, n_nu), E (n_nu, nj); nj, nd, nm the sizes of the
    theta, delta and motor blocks.

    Parameters
    ----------
    T : ndarray
        Velocity map, v = T nudot (nv, n_nu).
    a0 : ndarray
        Assembly acceleration at nuddot = 0 (nv,).
    B : ndarray
        Mass matrix in nu (n_nu, n_nu).
    H : ndarray
        Velocity and gravity terms (n_nu,).
    K : ndarray
        Stiffness in nu (n_nu, n_nu).
    D : ndarray
        Damping in nu (n_nu, n_nu).
    E : ndarray
        Input matrix of the joint torques (n_nu, nj).
    nu : ndarray
        Minimal coordinates (n_nu,).
    nudot : ndarray
        Their rates (n_nu,).
    nj : int
        Number of joints (theta block).
    nd : int
        Number of modal coordinates (delta block).
    nm : int
        Number of motor angles (flexible joints).
    """

    T: Array
    a0: Array
    B: Array
    H: Array
    K: Array
    D: Array
    E: Array
    nu: Array
    nudot: Array
    nj: int
    nd: int
    nm: int

    @property
    def rhs(self) -> Array:
        """-H - K nu - D nudot (n_nu,): B nuddot = rhs + E tau."""
        return -self.H - self.K @ self.nu - self.D @ self.nudot

    def blocks(self) -> tuple[Array, Array, Array, Array]:
        """(B11, B12, B21, B22): blocks of the inverse of B's (theta, delta) part (S1)."""
        n, d = self.nj, self.nd
        Bl = self.B[:n + d, :n + d]
        Bi = np.linalg.inv(Bl)
        Bi = 0.5 * (Bi + Bi.T)
        return Bi[:n, :n], Bi[:n, n:], Bi[n:, :n], Bi[n:, n:]


def flexible_arm_terms(arm: FlexArm, q: ArrayLike, v: ArrayLike) -> FlexibleArmTerms:
    """S1-form terms (module docstring) at the assembly state (q, v) (nv,) each.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    q : array_like, shape (nv,)
        Assembly coordinates.
    v : array_like, shape (nv,)
        Assembly velocities.
    """
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    if q.shape != (arm.nv,) or v.shape != (arm.nv,):
        raise ShapeError(f"q, v: expected shapes ({arm.nv},), got {q.shape}, {v.shape}",
                         name="q", expected=(arm.nv,), got=(q.shape, v.shape))
    M, h, _, A, ad = planar.evaluate(arm.asm, q, v)
    nc = A.shape[0]
    W = np.vstack([A, arm.S])
    rhs = np.zeros((arm.nv, arm.n_nu + 1))
    rhs[nc:, :arm.n_nu] = np.eye(arm.n_nu)
    rhs[:nc, arm.n_nu] = -ad
    sol = _solve(W, rhs)
    T, a0 = sol[:, :arm.n_nu], sol[:, arm.n_nu]
    B = T.T @ M @ T + arm.B_rotor  # joint-rate hub rotors (model.py, hub_rotors = "joint")
    B = 0.5 * (B + B.T)
    nu, nud = arm.nu_of(q), arm.S @ v
    H = T.T @ (M @ a0 + h) - arm.K_body @ nu - arm.D_body @ nud
    return FlexibleArmTerms(T=T, a0=a0, B=B, H=H, K=arm.K_body + arm.K_joint,
                   D=arm.D_body + arm.D_joint, E=np.asarray(arm.E), nu=nu, nudot=nud,
                   nj=arm.nj, nd=arm.nd, nm=arm.nm)


def _alternate_B(t: FlexibleArmTerms) -> Array:
    B = t.B.copy()
    n, d = t.nj, t.nd
    B[:n, n:n + d] = 0.0
    B[n:n + d, :n] = 0.0
    return B


def nu_accelerations(arm: FlexArm, q: ArrayLike, v: ArrayLike, tau: ArrayLike,
                     coupling: str | None = None) -> Array:
    """nuddot (n_nu,) from the S1 form: B nuddot = E tau - H - K nu - D nudot (coupling
    "full") or with the alternate B (module docstring); default: the arm's coupling.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    q : array_like, shape (nv,)
        Assembly coordinates.
    v : array_like, shape (nv,)
        Assembly velocities.
    tau : array_like, shape (nj,)
        Joint torques [N m].
    coupling : str, optional
        ``"full"`` or ``"alternate"``; None: ``arm.coupling``.
    """
    t = flexible_arm_terms(arm, q, v)
    c = arm.coupling if coupling is None else coupling
    B = t.B if c == "full" else _alternate_B(t)
    return np.linalg.solve(B, t.E @ np.asarray(tau, float) + t.rhs)


def alternate_accelerations(arm: FlexArm, q: Array, v: Array, tau: Array) -> Array:
    """Assembly accelerations a = T nuddot + a0 (nv,) of the alternate model.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    q : ndarray, shape (nv,)
        Assembly coordinates.
    v : ndarray, shape (nv,)
        Assembly velocities.
    tau : ndarray, shape (nj,)
        Joint torques [N m].
    """
    t = flexible_arm_terms(arm, q, v)
    nudd = np.linalg.solve(_alternate_B(t), t.E @ tau + t.rhs)
    return t.T @ nudd + t.a0


# ---------------------------------------------------------------------------------------------
# singular perturbation
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SlowModel:
    """S1's slow model at theta (delta = 0 on the quasi-static manifold): B_r (nj, nj),
    H_r (nj,) (velocity + gravity terms at thetadot), D_r (nj, nj) joint damping, and the
    quasi-static modal force Ks z_bar (nd,) for the torque tau_s.

    Parameters
    ----------
    theta : ndarray
        Joint angles [rad] (nj,).
    thetadot : ndarray
        Joint rates [rad/s] (nj,).
    B_r : ndarray
        Reduced mass matrix (nj, nj) [kg m^2].
    H_r : ndarray
        Velocity and gravity terms (nj,) [N m].
    D_r : ndarray
        Joint damping (nj, nj) [N m s/rad].
    Ks_zbar : ndarray
        Quasi-static modal force Ks z_bar (nd,).
    eps : float
        Singular-perturbation parameter 1 / K_m.
    """

    theta: Array
    thetadot: Array
    B_r: Array
    H_r: Array
    D_r: Array
    Ks_zbar: Array
    eps: float

    def accelerations(self, tau_s: ArrayLike) -> Array:
        """thetaddot = B_r^-1 (tau_s - H_r - D_r thetadot) (nj,).

        Parameters
        ----------
        tau_s : array_like, shape (nj,)
            Slow joint torques [N m].
        """
        return np.linalg.solve(self.B_r, np.asarray(tau_s, float) - self.H_r
                               - self.D_r @ self.thetadot)


def _link_only(arm: FlexArm) -> None:
    if arm.nd == 0:
        raise NonPhysicalError("slow/fast model: expected flexible links (modal coordinates), "
                               "got none", name="flexible", expected="> 0 modes", got=0)
    if arm.nm:
        raise NonPhysicalError("slow/fast model: built for flexible LINKS with rigid joints; "
                               f"got {arm.nm} flexible joints", name="joints",
                               expected="rigid joints", got=arm.nm)


def _eps(arm: FlexArm) -> float:
    Kd = arm.K_body[arm.nj:arm.nj + arm.nd, arm.nj:arm.nj + arm.nd]
    return 1.0 / float(np.linalg.eigvalsh(Kd).min())


def slow_model(arm: FlexArm, theta: ArrayLike, thetadot: ArrayLike | None = None,
               tau_s: ArrayLike | None = None) -> SlowModel:
    """Slow model (module docstring) at joint angles theta (nj,) and rates (default 0);
    tau_s (nj,) only enters the quasi-static force Ks z_bar (default 0).

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    theta : array_like, shape (nj,)
        Joint angles theta [rad].
    thetadot : array_like, shape (nj,), optional
        Joint rates [rad/s] (default 0).
    tau_s : array_like, shape (nj,), optional
        Slow torque [N m] (default 0).
    """
    _link_only(arm)
    th = np.asarray(theta, float)
    thd = np.zeros(arm.nj) if thetadot is None else np.asarray(thetadot, float)
    nu = np.concatenate([th, np.zeros(arm.nd)])
    nud = np.concatenate([thd, np.zeros(arm.nd)])
    q, v = arm.configure(nu, nud)
    t = flexible_arm_terms(arm, q, v)
    B11, B12, B21, B22 = t.blocks()
    Br = np.linalg.inv(B11 - B12 @ np.linalg.solve(B22, B21))
    Br = 0.5 * (Br + Br.T)
    n = arm.nj
    Hr, Hf = t.H[:n], t.H[n:]
    ts = np.zeros(n) if tau_s is None else np.asarray(tau_s, float)
    eps = _eps(arm)
    # quasi-static z: deltadd = B21 (tau - Hr) - B22 (Hf + K delta) = 0 -> K delta = ...
    Kdelta = np.linalg.solve(B22, B21 @ (ts - Hr)) - Hf
    return SlowModel(theta=th, thetadot=thd, B_r=Br, H_r=Hr, D_r=t.D[:n, :n],
                     Ks_zbar=eps * Kdelta, eps=eps)


@dataclass(frozen=True)
class FastModel:
    """S1's fast model at a frozen slow state (stretched time t / sqrt(eps)): A_f (2nd, 2nd),
    B_f (2nd, nj), eps = 1/K_m [modal stiffness units^-1], K_s = eps K (nd, nd), B21, B22.

    Parameters
    ----------
    theta : ndarray
        Frozen joint angles [rad] (nj,).
    eps : float
        1 / K_m, the inverse of the smallest modal stiffness.
    A_f : ndarray
        Fast state matrix (2 nd, 2 nd) in stretched time.
    B_f : ndarray
        Fast input matrix (2 nd, nj).
    K_s : ndarray
        Scaled modal stiffness eps K (nd, nd).
    B21 : ndarray
        Block (delta, theta) of the inverse mass matrix (nd, nj).
    B22 : ndarray
        Block (delta, delta) of the inverse mass matrix (nd, nd).
    """

    theta: Array
    eps: float
    A_f: Array
    B_f: Array
    K_s: Array
    B21: Array
    B22: Array

    @property
    def frequencies_hz(self) -> Array:
        """Physical-time frequencies [Hz] of the fast model, ascending (nd,):
        sqrt(eig(B22 K)) / (2 pi)."""
        w2 = np.sort(np.linalg.eigvals(self.B22 @ self.K_s).real) / self.eps
        return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)


def fast_model(arm: FlexArm, theta: ArrayLike) -> FastModel:
    """Fast model (module docstring) at joint angles theta (nj,), delta = 0, at rest.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    theta : array_like, shape (nj,)
        Joint angles theta [rad].
    """
    _link_only(arm)
    th = np.asarray(theta, float)
    q, v = arm.configure(np.concatenate([th, np.zeros(arm.nd)]))
    t = flexible_arm_terms(arm, q, v)
    _, _, B21, B22 = t.blocks()
    n, d = arm.nj, arm.nd
    eps = _eps(arm)
    Ks = eps * arm.K_body[n:n + d, n:n + d]
    Df = arm.D_body[n:n + d, n:n + d]
    A_f = np.block([[np.zeros((d, d)), np.eye(d)],
                    [-B22 @ Ks, -np.sqrt(eps) * B22 @ Df]])
    B_f = np.vstack([np.zeros((d, n)), B21])
    return FastModel(theta=th, eps=eps, A_f=A_f, B_f=B_f, K_s=Ks, B21=B21, B22=B22)


# ---------------------------------------------------------------------------------------------
# configuration-dependent frequencies
# ---------------------------------------------------------------------------------------------

def _static_force(arm: FlexArm, nu: Array) -> Array:
    q, v = arm.configure(nu)
    t = flexible_arm_terms(arm, q, v)
    return t.H + t.K @ nu


def _actuated(arm: FlexArm) -> Array:
    return np.array([int(np.flatnonzero(arm.E[:, i])[0]) for i in range(arm.nj)])


def static_deflection(arm: FlexArm, theta: ArrayLike, tol: float = 1e-12,
                      max_iter: int = 30) -> tuple[Array, Array]:
    """Equilibrium nu0 (n_nu,) with the actuated coordinates at theta (the motor angles of
    flexible joints set to make the link angle theta) and the holding torques tau0 (nj,):
    Newton on the unactuated rows of H(nu, 0) + K nu = E tau0 (central-difference Jacobian).
    Without gravity the answer is delta = 0, tau0 = 0.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    theta : array_like, shape (nj,)
        Joint angles theta [rad].
    tol : float
        Newton stops when the residual force is below this [N m, modal units].
    max_iter : int
        Largest number of Newton iterations.
    """
    th = np.asarray(theta, float)
    act = _actuated(arm)
    free = np.setdiff1d(np.arange(arm.n_nu), act)
    nu = np.zeros(arm.n_nu)
    nu[:arm.nj] = th
    if arm.nm:
        nu[arm.nj + arm.nd:arm.nj + arm.nd + arm.nm] = th[list(arm.flex_joints)]
    # unknowns: the unactuated coordinates other than the joint angles we prescribe
    unk = np.array([k for k in free if k >= arm.nj], dtype=int)
    f = _static_force(arm, nu)
    for _ in range(max_iter):
        r = f[free]
        if np.max(np.abs(r), initial=0.0) < tol * max(1.0, np.max(np.abs(f))):
            break
        # for flexible joints the joint angle is prescribed, the motor angle is the unknown
        cols = np.concatenate([unk, act[act >= arm.nj + arm.nd]])
        J = np.empty((free.size, cols.size))
        for k, c in enumerate(cols):
            p, m = nu.copy(), nu.copy()
            p[c] += _FD
            m[c] -= _FD
            J[:, k] = (_static_force(arm, p) - _static_force(arm, m))[free] / (2 * _FD)
        nu[cols] -= np.linalg.lstsq(J, r, rcond=None)[0]
        f = _static_force(arm, nu)
    else:
        raise SingularConfigurationError("static_deflection: Newton did not converge",
                                         expected=tol, got=float(np.max(np.abs(f[free]))))
    return nu, f[act]


def frequencies(arm: FlexArm, theta: ArrayLike, joints: str = "locked",
                kp: ArrayLike | float = 0.0, n: int | None = 4) -> Array:
    """First ``n`` (None: all) natural frequencies [Hz] of the arm linearised about the
    equilibrium at joint angles theta (module docstring for ``joints``: "locked" | "free" |
    "pd" with position gains kp [N m/rad]); unstable directions come out as -sqrt(|w^2|)/2pi.

    Parameters
    ----------
    arm : FlexArm
        The arm (its S1-form matrices).
    theta : array_like, shape (nj,)
        Joint angles theta [rad].
    joints : str
        ``"locked"``, ``"free"`` or ``"pd"``.
    kp : array_like, shape (nj,), or float
        Position gains [N m/rad] (joints ``"pd"``).
    n : int, optional
        Number of frequencies (None: all).
    """
    if joints not in ("locked", "free", "pd"):
        raise NonPhysicalError(f"joints: expected 'locked', 'free' or 'pd', got {joints!r}",
                               name="joints", expected=("locked", "free", "pd"), got=joints)
    nu0, _ = static_deflection(arm, theta)
    q, v = arm.configure(nu0)
    t = flexible_arm_terms(arm, q, v)
    Kr = np.empty((arm.n_nu, arm.n_nu))
    for c in range(arm.n_nu):
        p, m = nu0.copy(), nu0.copy()
        p[c] += _FD
        m[c] -= _FD
        Kr[:, c] = (_static_force(arm, p) - _static_force(arm, m)) / (2 * _FD)
    Kr = 0.5 * (Kr + Kr.T)
    act = _actuated(arm)
    if joints == "pd":
        Kr[act, act] += np.broadcast_to(np.asarray(kp, float), (arm.nj,))
    keep = (np.setdiff1d(np.arange(arm.n_nu), act) if joints == "locked"
            else np.arange(arm.n_nu))
    w2 = scipy.linalg.eigh(Kr[np.ix_(keep, keep)], t.B[np.ix_(keep, keep)], eigvals_only=True)
    f = np.sign(w2) * np.sqrt(np.abs(w2)) / (2.0 * np.pi)
    return f if n is None else f[:n]
