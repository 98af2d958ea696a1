"""Inversion of a flexible-link (and elastic-joint) arm: relative degree, decoupling matrix,
the feedback-linearising (inverse-dynamics) torque, zero dynamics and transmission zeros.

Model: the minimal-coordinate form of :mod:`flexdyn.flexarm.minimal_form`,
B(nu) nuddot = E tau + r(nu, nudot), r = -H - K nu - D nudot. Split nu into the ACTUATED
coordinates a (the joint angle theta_i of a rigid joint, the link-side motor angle q_m,i of an
elastic joint: the coordinate the input tau_i acts on, E[a] = I) and the FREE ones f (modal
coordinates, and the link angles of elastic joints). With the collocated outputs y = nu_a:

    B_aa yddot + B_af fddot = tau + r_a,        B_fa yddot + B_ff fddot = r_f,

so fddot = B_ff^-1 (r_f - B_fa yddot) and

    tau = S_a yddot + B_af B_ff^-1 r_f - r_a,   S_a = B_aa - B_af B_ff^-1 B_fa,

the Schur complement of the elastic block B_ff in B (positive definite). y has vector relative
degree (2, ..., 2) everywhere: yddot = S_a^-1 (tau - B_af B_ff^-1 r_f + r_a), and the
decoupling matrix (the coefficient of tau in yddot, Isidori, *Nonlinear Control Systems*, 3rd
ed., 1995, ch. 5) is S_a^-1 = [B^-1]_aa (block inversion). Imposing yddot = w (any outer
law) with this tau linearises and decouples the outputs exactly; the free coordinates obey the
internal dynamics fddot = B_ff^-1 (r_f - B_fa w), integrated with the plant (De Luca &
Siciliano, "Inversion-based nonlinear control of robot arms with flexible links", J. Guidance,
Control, and Dynamics 16(6), 1993; Spong, Hutchinson & Vidyasagar, *Robot Modeling and
Control*, 2006, ch. 11, for elastic joints). With y = y_d(t) prescribed (w = y_d''), the same
torque is the input that makes the flexible arm follow a joint trajectory.

Zero dynamics: the internal dynamics with the outputs held (y = y0, ydot = 0, w = 0),
fddot = B_ff^-1 r_f(y0, f, 0, fdot), linearised about the equilibrium f0 (the static deflection
at y0, :func:`flexdyn.flexarm.minimal_form.static_deflection`) by central differences. For
the collocated outputs these are the dynamics of the arm with the actuated coordinates locked:
rigid joints, the locked-joint frequencies; elastic joints, the locked-motor frequencies.

Linear model and zeros: about the same equilibrium, B0 xddot + D xdot + K_r x = E u with
K_r = d(H(nu, 0) + K nu)/dnu (gravity included; the velocity terms of H are quadratic and drop),
state (x, xdot), output y = C x. Transmission zeros: the finite generalised eigenvalues of the
Rosenbrock pencil (python-control ``StateSpace.zeros``). Outputs offered by
:func:`output_matrix`: ``"actuated"`` (collocated: zeros = +-i omega of the locked problem),
``"joint"`` (the link angles theta; differs from "actuated" only for elastic joints: relative
degree 4 without transmission damping, 3 with it), ``"end_effector"`` (the world position of
the last link's tip; a 2-link arm's zeros from the torques to it include real pairs: non-minimum
phase), ``"tip"`` (per link the linearised tip
displacement normal to the link's root axis, y_i = L_i theta_i + v_i(L_i): for one link with a
hub torque a non-minimum-phase output whose zeros are real pairs +-sigma_k; Cannon & Schmitz,
"Initial experiments on the end-point control of a flexible one-link robot", IJRR 3(3), 1984;
Spector & Flashner, "Modeling and design implications of noncollocated control in flexible
systems", J. Dyn. Sys. Meas. Control 112, 1990). With N assumed modes only the lowest of these
zeros converge: on the test link (10 clamped-free modes) the first two pairs are real and
within 2e-6 and 1.2e-3 of the continuous zero problem's roots, the higher ones come out as
complex quadruples (truncation), so read the tip zeros from the bottom up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.minimal_form import flexible_arm_terms, static_deflection
from flexdyn.flexarm.model import FlexArm

if TYPE_CHECKING:
    from flexdyn.flexarm.closed_form import ClosedFormArm

Array = NDArray[np.float64]

__all__ = ["Inversion", "LinearModel", "ZeroDynamics", "actuated_coordinates",
           "free_coordinates", "inversion", "split_inversion", "closed_form_inversion",
           "inverse_dynamics_torque", "linear_model",
           "output_matrix", "relative_degree", "zero_dynamics", "transmission_zeros"]

_FD = 1e-6  # central-difference step on nu (rad, modal units): truncation ~1e-12, round-off ~1e-10


def actuated_coordinates(arm: FlexArm) -> Array:
    """Indices in nu (nj,) of the coordinate each joint torque acts on (theta_i for a rigid
    joint, q_m,i for an elastic one), in joint order.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    """
    return np.array([int(np.flatnonzero(arm.E[:, i])[0]) for i in range(arm.nj)], dtype=int)


def free_coordinates(arm: FlexArm) -> Array:
    """Indices in nu of the unactuated coordinates (modal coordinates, link angles of elastic
    joints), ascending.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    """
    return np.setdiff1d(np.arange(arm.n_nu), actuated_coordinates(arm))


@dataclass(frozen=True)
class Inversion:
    """The inversion at one state (module docstring): tau = schur @ w + drift makes the
    actuated coordinates accelerate at w; the free ones then accelerate at
    free_accel0 + free_gain @ w.

    Parameters
    ----------
    act : ndarray of int
        Actuated coordinates in nu (nj,).
    free : ndarray of int
        Free coordinates in nu (nf,).
    schur : ndarray
        S_a = B_aa - B_af B_ff^-1 B_fa (nj, nj) [kg m^2]: the inverse-dynamics inertia.
    drift : ndarray
        B_af B_ff^-1 r_f - r_a (nj,) [N m].
    free_accel0 : ndarray
        B_ff^-1 r_f (nf,): free accelerations at w = 0.
    free_gain : ndarray
        -B_ff^-1 B_fa (nf, nj).
    """

    act: Array
    free: Array
    schur: Array
    drift: Array
    free_accel0: Array
    free_gain: Array

    @property
    def decoupling(self) -> Array:
        """Decoupling matrix S_a^-1 (nj, nj): the coefficient of tau in yddot."""
        return np.linalg.inv(self.schur)

    def torque(self, w: ArrayLike) -> Array:
        """Joint torques tau (nj,) [N m] that impose yddot = w (nj,) [rad/s^2].

        Parameters
        ----------
        w : array_like, shape (nj,)
            Commanded accelerations of the actuated coordinates [rad/s^2].
        """
        return self.schur @ np.asarray(w, float) + self.drift

    def accelerations(self, w: ArrayLike) -> Array:
        """nuddot (n_nu,) under the torque that imposes yddot = w.

        Parameters
        ----------
        w : array_like, shape (nj,)
            Commanded accelerations of the actuated coordinates [rad/s^2].
        """
        w = np.asarray(w, float)
        out = np.empty(self.act.size + self.free.size)
        out[self.act] = w
        out[self.free] = self.free_accel0 + self.free_gain @ w
        return out


def split_inversion(arm: FlexArm, B: ArrayLike, rhs: ArrayLike,
                    coordinates: tuple[Array, Array] | None = None) -> Inversion:
    """The inversion (module docstring) from the mass matrix B (n_nu, n_nu) and the
    right-hand side r = -H - K nu - D nudot (n_nu,) of any minimal-coordinate model of ``arm``
    (same coordinate order).

    Parameters
    ----------
    arm : FlexArm
        The arm (its input map defines the actuated coordinates).
    B : array_like, shape (n_nu, n_nu)
        Mass matrix.
    rhs : array_like, shape (n_nu,)
        -H - K nu - D nudot.
    coordinates : tuple of ndarray, optional
        (actuated, free) indices, when the caller keeps them (default: computed).
    """
    B = np.asarray(B, float)
    r = np.asarray(rhs, float)
    a, f = ((actuated_coordinates(arm), free_coordinates(arm)) if coordinates is None
            else coordinates)
    Baa, Baf, Bff = B[np.ix_(a, a)], B[np.ix_(a, f)], B[np.ix_(f, f)]
    if f.size:
        X = np.linalg.solve(Bff, np.column_stack([B[np.ix_(f, a)], r[f]]))
        G, g0 = X[:, :a.size], X[:, a.size]
    else:
        G, g0 = np.zeros((0, a.size)), np.zeros(0)
    S = Baa - Baf @ G
    S = 0.5 * (S + S.T)
    return Inversion(act=a, free=f, schur=S, drift=Baf @ g0 - r[a], free_accel0=g0,
                     free_gain=-G)


def inversion(arm: FlexArm, q: ArrayLike, v: ArrayLike) -> Inversion:
    """The inversion (module docstring) at the assembly state (q, v) (nv,) each.

    Parameters
    ----------
    arm : FlexArm
        The arm (coupling "full").
    q : array_like, shape (nv,)
        Assembly coordinates.
    v : array_like, shape (nv,)
        Assembly velocities.
    """
    if arm.coupling != "full":
        raise NonPhysicalError("inversion: expected an arm with coupling 'full', got "
                               f"{arm.coupling!r}", name="coupling", expected="full",
                               got=arm.coupling)
    t = flexible_arm_terms(arm, q, v)
    return split_inversion(arm, t.B, t.rhs)


def closed_form_inversion(model: ClosedFormArm, nu: ArrayLike, nudot: ArrayLike,
                          coordinates: tuple[Array, Array] | None = None) -> Inversion:
    """The inversion on the compiled closed-form model (:class:`~flexdyn.flexarm.closed_form.
    ClosedFormArm`, unsegmented links: the arm's coordinate order) at minimal coordinates nu
    and rates nudot (n_nu,): the same equations as :func:`inversion` (B and H agree to
    round-off), a few microseconds instead of the assembly's null-space projection.

    Parameters
    ----------
    model : ClosedFormArm
        The compiled model of the arm.
    nu : array_like, shape (n_nu,)
        Minimal coordinates.
    nudot : array_like, shape (n_nu,)
        Their rates.
    coordinates : tuple of ndarray, optional
        (actuated, free) indices (:func:`split_inversion`).
    """
    nu = np.asarray(nu, float)
    nud = np.asarray(nudot, float)
    if model.n_nu != model.arm.n_nu:
        raise NonPhysicalError("closed_form_inversion: expected unsegmented links (the arm's "
                               f"{model.arm.n_nu} coordinates), got {model.n_nu}",
                               name="segments", expected=model.arm.n_nu, got=model.n_nu)
    B, H = model.terms(nu, nud)
    return split_inversion(model.arm, B, -H - model.K @ nu - model.D @ nud, coordinates)


def inverse_dynamics_torque(arm: FlexArm, q: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
    """tau (nj,) [N m] imposing the accelerations w (nj,) [rad/s^2] on the actuated
    coordinates at the state (q, v) (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The arm (coupling "full").
    q : array_like, shape (nv,)
        Assembly coordinates.
    v : array_like, shape (nv,)
        Assembly velocities.
    w : array_like, shape (nj,)
        Commanded accelerations [rad/s^2].
    """
    return inversion(arm, q, v).torque(w)


# ---------------------------------------------------------------------------------------------
# linearisation, zero dynamics, zeros
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LinearModel:
    """B xddot + D xdot + K x = E u about the equilibrium nu0 held by tau0 (module docstring);
    x = nu - nu0, u = tau - tau0.

    Parameters
    ----------
    nu0 : ndarray
        Equilibrium minimal coordinates (n_nu,).
    tau0 : ndarray
        Holding torques (nj,) [N m].
    B : ndarray
        Mass matrix at nu0 (n_nu, n_nu).
    D : ndarray
        Damping (n_nu, n_nu).
    K : ndarray
        Tangent stiffness incl. gravity (n_nu, n_nu).
    E : ndarray
        Input map (n_nu, nj).
    B_v : ndarray, optional
        Generalised force per patch volt in nu, T^T B_p (n_nu, n_patches) [N m / V]
        (:meth:`~flexdyn.flexarm.model.FlexArm.patch_input_matrix`); None: no patches.
    C_q : ndarray, optional
        Patch charges per coordinate, C_p T (n_patches, n_nu) [C] (= B_v^T); None: no
        patches.
    """

    nu0: Array
    tau0: Array
    B: Array
    D: Array
    K: Array
    E: Array
    B_v: Array | None = None
    C_q: Array | None = None

    @property
    def A(self) -> Array:
        """State matrix (2 n_nu, 2 n_nu) of the state (x, xdot)."""
        n = self.B.shape[0]
        Bi = np.linalg.inv(self.B)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-Bi @ self.K, -Bi @ self.D]])

    @property
    def B_in(self) -> Array:
        """Input matrix (2 n_nu, nj)."""
        return np.vstack([np.zeros_like(self.E), np.linalg.solve(self.B, self.E)])

    @property
    def B_volt(self) -> Array:
        """Input matrix (2 n_nu, n_patches) of the patch voltages [V]."""
        Bv = self._patch("B_v")
        return np.vstack([np.zeros_like(Bv), np.linalg.solve(self.B, Bv)])

    def _patch(self, name: str) -> Array:
        M = getattr(self, name)
        if M is None or M.size == 0:
            raise NonPhysicalError(f"{name}: the arm has no piezoelectric patches; expected "
                                   "FlexArm(patches=...)", name=name, expected="patches",
                                   got=None)
        return M

    def state_space(self, C: ArrayLike | str, inputs: str = "torque"
                    ):  # noqa: ANN201 - python-control StateSpace
        """python-control ``StateSpace`` from the inputs to y = C x (position outputs).

        Parameters
        ----------
        C : array_like, shape (ny, n_nu), or str
            Output matrix on the minimal coordinates, or ``"charge"`` (the patch charges
            C_q [C]).
        inputs : str
            ``"torque"`` (u = tau - tau0 [N m], (nj,)), ``"voltage"`` (the patch voltages
            [V], (n_patches,)) or ``"both"`` (torques, then voltages).
        """
        import control

        if isinstance(C, str):
            if C != "charge":
                raise NonPhysicalError(f"C: expected a matrix or 'charge', got {C!r}",
                                       name="C", expected="matrix | 'charge'", got=C)
            C = self._patch("C_q")
        C = np.atleast_2d(np.asarray(C, float))
        if inputs == "torque":
            Bx = self.B_in
        elif inputs == "voltage":
            Bx = self.B_volt
        elif inputs == "both":
            Bx = np.hstack([self.B_in, self.B_volt])
        else:
            raise NonPhysicalError(f"inputs: expected 'torque', 'voltage' or 'both', got "
                                   f"{inputs!r}", name="inputs",
                                   expected=("torque", "voltage", "both"), got=inputs)
        Cx = np.hstack([C, np.zeros_like(C)])
        return control.ss(self.A, Bx, Cx, np.zeros((C.shape[0], Bx.shape[1])))


def _static_force(arm: FlexArm, nu: Array) -> Array:
    q, v = arm.configure(nu)
    t = flexible_arm_terms(arm, q, v)
    return t.H + t.K @ nu


def linear_model(arm: FlexArm, theta: ArrayLike) -> LinearModel:
    """The linear model (module docstring) about the static equilibrium with the actuated
    coordinates at the joint angles theta (nj,) [rad].

    Parameters
    ----------
    arm : FlexArm
        The arm.
    theta : array_like, shape (nj,)
        Joint angles [rad] of the equilibrium.
    """
    nu0, tau0 = static_deflection(arm, theta)
    q, v = arm.configure(nu0)
    t = flexible_arm_terms(arm, q, v)
    K = np.empty((arm.n_nu, arm.n_nu))
    for c in range(arm.n_nu):
        p, m = nu0.copy(), nu0.copy()
        p[c] += _FD
        m[c] -= _FD
        K[:, c] = (_static_force(arm, p) - _static_force(arm, m)) / (2.0 * _FD)
    Bv = t.T.T @ arm.patch_input_matrix() if arm.n_patches else None
    return LinearModel(nu0=nu0, tau0=np.asarray(tau0, float), B=t.B.copy(), D=t.D.copy(),
                       K=0.5 * (K + K.T), E=np.asarray(arm.E, float).copy(), B_v=Bv,
                       C_q=None if Bv is None else Bv.T.copy())


def output_matrix(arm: FlexArm, output: str | ArrayLike = "actuated",
                  theta: ArrayLike | None = None) -> Array:
    """C (ny, n_nu) of the position outputs y = C nu (module docstring): ``"actuated"``,
    ``"joint"``, ``"tip"``, ``"end_effector"`` (the world (x, y) of the last link's tip,
    linearised by central differences about the static equilibrium at ``theta``: two rows), or
    an explicit (ny, n_nu) matrix.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    output : str or array_like
        Output name or matrix.
    theta : array_like, shape (nj,), optional
        Joint angles [rad] of the equilibrium (needed by ``"end_effector"`` only).
    """
    if not isinstance(output, str):
        C = np.atleast_2d(np.asarray(output, float))
        if C.shape[1] != arm.n_nu:
            raise ShapeError(f"output: expected (ny, {arm.n_nu}), got {C.shape}",
                             name="output", expected=("ny", arm.n_nu), got=C.shape)
        return C
    if output == "end_effector":
        return _end_effector_rows(arm, theta)
    C = np.zeros((arm.nj, arm.n_nu))
    if output == "actuated":
        C[np.arange(arm.nj), actuated_coordinates(arm)] = 1.0
    elif output in ("joint", "tip"):
        C[np.arange(arm.nj), np.arange(arm.nj)] = 1.0
        if output == "tip":
            for i in range(arm.nj):
                C[i] *= arm.skeleton.links[i].length
                if i in arm.flexible:
                    phi = arm.body(i).body.station("tip").phi_v[0]
                    idx = arm.nj + np.arange(arm.nd)[arm.delta_slices[i]]
                    C[i, idx] = phi
    else:
        raise NonPhysicalError(f"output: expected 'actuated', 'joint', 'tip', 'end_effector' "
                               f"or a matrix, got {output!r}", name="output",
                               expected=("actuated", "joint", "tip", "end_effector"),
                               got=output)
    return C


def _end_effector_rows(arm: FlexArm, theta: ArrayLike | None) -> Array:
    if theta is None:
        raise NonPhysicalError("output 'end_effector': expected the joint angles theta of the "
                               "equilibrium, got None", name="theta", expected="(nj,)",
                               got=None)
    nu0, _ = static_deflection(arm, theta)
    b = arm.body(arm.nj - 1)
    sl = arm.asm.slices[b.name]

    def tip(nu: Array) -> Array:
        q, _ = arm.configure(nu)
        return b.point_pose(q[sl], "tip")[:2]

    C = np.empty((2, arm.n_nu))
    for c in range(arm.n_nu):
        p, m = nu0.copy(), nu0.copy()
        p[c] += _FD
        m[c] -= _FD
        C[:, c] = (tip(p) - tip(m)) / (2.0 * _FD)
    return C


def relative_degree(model: LinearModel, C: ArrayLike, rel_tol: float = 1e-9
                    ) -> tuple[Array, Array]:
    """Relative degree r_i of each output y_i = C_i x of the linear model (the first k with
    C_i A^(k-1) B != 0, relative to |C_i A^(k-1)| |B|), and the decoupling matrix
    (rows C_i A^(r_i - 1) B, (ny, nj)).

    Parameters
    ----------
    model : LinearModel
        The linearised arm.
    C : array_like, shape (ny, n_nu)
        Position outputs (:func:`output_matrix`).
    rel_tol : float
        A Markov parameter below rel_tol times its scale counts as zero.

    Returns
    -------
    r : ndarray of int, shape (ny,)
        Relative degrees (-1: none up to 2 n_nu, the output is not reachable).
    decoupling : ndarray, shape (ny, nj)
        Decoupling matrix.
    """
    C = np.atleast_2d(np.asarray(C, float))
    A, Bm = model.A, model.B_in
    n2 = A.shape[0]
    Cx = np.hstack([C, np.zeros_like(C)])
    nB = np.linalg.norm(Bm, 2)
    r = -np.ones(C.shape[0], dtype=int)
    dec = np.zeros((C.shape[0], Bm.shape[1]))
    for i in range(C.shape[0]):
        row = Cx[i]
        for k in range(1, n2 + 1):
            m = row @ Bm
            if np.abs(m).max() > rel_tol * np.linalg.norm(row) * nB:
                r[i], dec[i] = k, m
                break
            row = row @ A
    return r, dec


@dataclass(frozen=True)
class ZeroDynamics:
    """Linearised zero dynamics of the collocated outputs (module docstring): state
    z = (f - f0, fdot) (2 nf,), zdot = A z.

    Parameters
    ----------
    free : ndarray of int
        Free coordinates in nu (nf,).
    f0 : ndarray
        Equilibrium of the free coordinates (nf,).
    A : ndarray
        State matrix (2 nf, 2 nf).
    """

    free: Array
    f0: Array
    A: Array

    @property
    def eigenvalues(self) -> Array:
        """Eigenvalues of A (2 nf,) [1/s], sorted by modulus."""
        lam = np.linalg.eigvals(self.A)
        return lam[np.argsort(np.abs(lam), kind="stable")]

    @property
    def frequencies_hz(self) -> Array:
        """Natural frequencies |lambda| / (2 pi) [Hz], one per conjugate pair, ascending
        (nf,)."""
        return np.abs(self.eigenvalues)[::2] / (2.0 * np.pi)

    @property
    def stable(self) -> bool:
        """True when no eigenvalue has a positive real part (1e-9 |lambda| slack)."""
        lam = self.eigenvalues
        return bool(np.all(lam.real <= 1e-9 * np.maximum(np.abs(lam), 1.0)))


def _free_accel(arm: FlexArm, nu: Array, nudot: Array) -> Array:
    q, v = arm.configure(nu, nudot)
    return inversion(arm, q, v).free_accel0


def zero_dynamics(arm: FlexArm, theta: ArrayLike) -> ZeroDynamics:
    """Zero dynamics of the collocated outputs held at the equilibrium with joint angles theta
    (nj,) [rad], linearised by central differences of the nonlinear internal dynamics
    fddot = B_ff^-1 r_f (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The arm (coupling "full").
    theta : array_like, shape (nj,)
        Joint angles [rad] at which the outputs are held.
    """
    nu0, _ = static_deflection(arm, theta)
    f = free_coordinates(arm)
    nf = f.size
    J = np.empty((nf, 2 * nf))
    zero = np.zeros(arm.n_nu)
    for k in range(2 * nf):
        dp, dm = nu0.copy(), nu0.copy()
        rp, rm = zero.copy(), zero.copy()
        if k < nf:
            dp[f[k]] += _FD
            dm[f[k]] -= _FD
        else:
            rp[f[k - nf]] += _FD
            rm[f[k - nf]] -= _FD
        J[:, k] = (_free_accel(arm, dp, rp) - _free_accel(arm, dm, rm)) / (2.0 * _FD)
    A = np.block([[np.zeros((nf, nf)), np.eye(nf)], [J]])
    return ZeroDynamics(free=f, f0=nu0[f], A=A)


def transmission_zeros(arm: FlexArm, theta: ArrayLike, output: str | ArrayLike = "actuated",
                       max_modulus: float = 1e8) -> Array:
    """Transmission zeros [1/s] of the linear model about the equilibrium at theta (nj,) from
    the joint torques to the position outputs ``output`` (:func:`output_matrix`; square: ny =
    nj), sorted by modulus; pencil eigenvalues above ``max_modulus`` (numerically infinite)
    are dropped.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    theta : array_like, shape (nj,)
        Joint angles [rad] of the equilibrium.
    output : str or array_like
        Output name or (nj, n_nu) matrix.
    max_modulus : float
        Largest finite zero kept [1/s].
    """
    C = output_matrix(arm, output, theta)
    if C.shape[0] != arm.nj:
        raise ShapeError(f"transmission zeros: expected {arm.nj} outputs (square), got "
                         f"{C.shape[0]}", name="output", expected=arm.nj, got=C.shape[0])
    z = np.asarray(linear_model(arm, theta).state_space(C).zeros(), complex)
    z = z[np.isfinite(z) & (np.abs(z) < max_modulus)]
    return z[np.argsort(np.abs(z), kind="stable")]
