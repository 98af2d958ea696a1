"""Linearisation of planar assemblies about an equilibrium, and S0's fast (beam-modal) subsystem.

Linearisation (:func:`linearize`)
---------------------------------
The constrained dynamics of :mod:`flexdyn.assembly.planar`,

    M(q) a + h(q, v) = tau + A(q)^T lam,     phi(q) = 0,

are linearised about an equilibrium (q0, v = 0, a = 0, tau0, lam0) with
h(q0, 0) = tau0 + A(q0)^T lam0 and phi(q0) = 0. Coordinates of ``locked`` bodies are held at
their q0 values (e.g. both arms: "joints locked"); the remaining ("free") coordinates move on
the tangent space of the constraint manifold, dq_f = N z, with N (n_f, r) an orthonormal basis
of null(A_f), A_f = A(q0)[:, free], from the SVD of A_f: singular values below
``rank_tol * sigma_max`` count as zero. The rank is deficient whenever constraint rows are
dependent at first order: a beam welded at both ends to locked arms has two axial rows
(left x, right x) that are identical at first order (the inextensible beam's chord length
changes only at second order, through the foreshortening), so A_f has rank 5, not 6.
Multiplying the perturbed equations by N^T removes the perturbation of the multipliers
(N^T A_f^T = 0) and gives (Geradin & Cardona, *Flexible Multibody Dynamics*, 2001, ch. 12;
Bauchau, *Flexible Multibody Dynamics*, 2011, sec. 12.4 and ch. 16 on linearised analysis):

    M_r z'' + C_r z' + K_r z = N^T du,
    M_r = N^T M_ff N,   C_r = N^T (dh/dv)_ff N,
    K_r = N^T [d/dq (h(q, 0) - A(q)^T lam0)]_ff N,

the last term being the Hessian of the Lagrangian V - lam0^T phi restricted to the tangent
space: it carries the gravity stiffness of the arms and the beam and the geometric stiffness of
the constraint forces (the curvature of the constraint manifold weighted by lam0). The
derivatives are central differences with step ``h`` (default 1e-6 in every coordinate: rad, m
and modal units): the truncation error is O(h^2) times third derivatives (zero for the elastic
forces, ~1e-12 relative for the trigonometric gravity terms) and the round-off about
eps |h(q0, 0)| / h ~ 1e-9 N/m in absolute terms; the stiffness is symmetrised and the
antisymmetric part removed is reported (``asymmetry``). dh/dv at v = 0 is exact in the
differences (the velocity terms are quadratic; viscous joint and modal damping are linear).

Fast subsystem (:func:`fast_model`)
-----------------------------------
S0's singular-perturbation split (SEEDS.md S0, "two time scales"): the slow model is the
rigid-beam limit (mu -> 0, deflection frozen at zero): exactly the object-space model
:mod:`flexdyn.assembly.object_space` (S0 eq. 12-13); :func:`slow_accelerations` evaluates that
limit on a flexible assembly (all modal accelerations constrained to zero) so that the two can be
compared. The fast model is the beam's fixed-interface modal subsystem at a frozen slow state:
with a Craig-Bampton basis (columns: interface coordinates b, here the end slopes, then the
fixed-interface modes m) and the chord frame (x0, y0, theta),

    M_mm eta_m'' + D_mm eta_m' + K_mm eta_m = -M_mB w'' + B_F f,

w = (x0, y0, theta, eta_b) the boundary coordinates (frame pose in world axes and interface
coordinates), M_mB the mass coupling between the modes and w at the frozen state (eta = 0),
K_mB = 0 for a Craig-Bampton basis (static constraint modes are K-orthogonal to the
fixed-interface modes; checked), f = (F1x, F1y, M1, F2x, F2y, M2) the loads of the arms on the
beam ends (world axes) distributed as in S0's transverse equation: F_ff f = (1/m)(-sin theta,
cos theta, 0, -sin theta, cos theta, 0) f is a uniform transverse acceleration field, whose
generalised force on the modes through the mass points' Jacobians is B_F = M_m,xy n (n^T/m)
[I2 0 I2 0], n = (-sin theta, cos theta). Gravity acts as a frame acceleration of -g: feed
(x0'' - g_x, y0'' - g_y) as the translational inputs to include it.

Reachability (uniform symmetric beam, chord frame at mid-span): at eta = 0 the modes' mass
coupling with the frame's axial translation is zero (the axial point velocity is -S eta eta'),
y0'' (transverse) forces each mode with int rhoA phi_m: zero for the antisymmetric modes;
theta'' forces with int rhoA (s - L/2) phi_m: zero for the symmetric ones; S0's F_ff
(a uniform transverse load) reaches only symmetric modes; the end slopes' constraint modes are
neither symmetric nor antisymmetric and reach all modes. Modes are counted 1, 2, ... in
ascending frequency: odd = symmetric, even = antisymmetric for the clamped-clamped family.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from flexdyn.assembly import planar
from flexdyn.assembly.planar import Assembly, FlexBody
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnknownFrameError,
    check_positive,
)

Array = NDArray[np.float64]

__all__ = ["LinearModel", "FastModel", "linearize", "equilibrium", "fast_model",
           "slow_accelerations", "selector"]

_FD_STEP = 1e-6
_RANK_TOL = 1e-8
_EQ_TOL = 1e-6  # relative equilibrium residual accepted by linearize
_KMB_TOL = 1e-8  # relative size of K_mB accepted as zero (Craig-Bampton orthogonality)


def _vector(name: str, x: Any, n: int) -> Array:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                         expected=(n,), got=a.shape)
    if not np.isfinite(a).all():
        raise NonPhysicalError(f"{name}: expected finite values, got {a}", name=name,
                               expected="finite", got=a)
    return a.copy()


def _body_indices(asm: Assembly, names: Sequence[str]) -> Array:
    if isinstance(names, str):
        names = (names,)
    idx: list[int] = []
    for nm in names:
        if nm not in asm.slices:
            raise UnknownFrameError(f"body: expected one of {list(asm.slices)}, got {nm!r}",
                                    frame=nm, valid=list(asm.slices))
        s = asm.slices[nm]
        idx += list(range(s.start, s.stop))
    return np.asarray(sorted(set(idx)), dtype=int)


def selector(asm: Assembly, names: str | Sequence[str]) -> Array:
    """(nv, k) matrix whose columns are the unit vectors of the coordinates of the bodies
    ``names`` (in coordinate order): e.g. the joint-torque input map of the arms."""
    idx = _body_indices(asm, names)
    S = np.zeros((asm.nv, idx.size))
    S[idx, np.arange(idx.size)] = 1.0
    return S


def _effective_force(asm: Assembly, q: Array, lam: Array) -> Array:
    """h(q, 0) - A(q)^T lam (nv,): the static generalised force whose Jacobian is K."""
    _, Amat, _ = planar.constraints(asm, q)
    return planar.bias(asm, q, np.zeros(asm.nv)) - Amat.T @ lam


def _stiffness_fd(asm: Assembly, q0: Array, lam0: Array, cols: Array, h: float) -> Array:
    """Central-difference Jacobian d(h(q,0) - A^T lam0)/dq[:, cols], shape (nv, len(cols))."""
    K = np.empty((asm.nv, cols.size))
    for k, j in enumerate(cols):
        qp = q0.copy()
        qm = q0.copy()
        qp[j] += h
        qm[j] -= h
        K[:, k] = (_effective_force(asm, qp, lam0) - _effective_force(asm, qm, lam0)) / (2 * h)
    return K


def _damping_fd(asm: Assembly, q0: Array, cols: Array, h: float) -> Array:
    C = np.empty((asm.nv, cols.size))
    for k, j in enumerate(cols):
        vp = np.zeros(asm.nv)
        vp[j] = h
        C[:, k] = (planar.bias(asm, q0, vp) - planar.bias(asm, q0, -vp)) / (2 * h)
    return C


def equilibrium(asm: Assembly, q_guess: Any, tau0: Any, *, h: float = _FD_STEP,
                tol: float = 1e-10, max_iter: int = 20) -> tuple[Array, Array]:
    """Static equilibrium (q, lam) of the passive assembly under constant generalised forces
    tau0 (nv,): h(q, 0) = tau0 + A(q)^T lam, phi(q) = 0, by Newton's method on the KKT system
    [[K, -A^T], [A, 0]] (K the finite-difference stiffness of :func:`linearize`; least-squares
    steps, so flat directions such as the free drift of an unloaded chain stay where they are).
    Converged when |residual|_inf < tol max(1, |h(q, 0)|_inf) [N, N m, m]; raises
    :class:`SingularConfigurationError` otherwise."""
    q = _vector("q_guess", q_guess, asm.nv)
    tau0 = _vector("tau0", tau0, asm.nv)
    n = asm.nv
    _, lam = planar.constrained_dynamics(asm, q, np.zeros(n), tau0)
    cols = np.arange(n)
    res = np.inf
    for _ in range(max_iter):
        phi, Amat, _ = planar.constraints(asm, q)
        hq = planar.bias(asm, q, np.zeros(n))
        r = np.concatenate([hq - tau0 - Amat.T @ lam, phi])
        res = float(np.max(np.abs(r)))
        if res < tol * max(1.0, float(np.max(np.abs(hq)))):
            return q, lam
        K = _stiffness_fd(asm, q, lam, cols, h)
        J = np.zeros((n + asm.nc, n + asm.nc))
        J[:n, :n] = K
        J[:n, n:] = -Amat.T
        J[n:, :n] = Amat
        d = np.linalg.lstsq(J, -r, rcond=None)[0]
        q = q + d[:n]
        lam = lam + d[n:]
    raise SingularConfigurationError(f"equilibrium: Newton did not converge in {max_iter} "
                                     f"iterations, expected residual < {tol}, got {res:.3g}",
                                     expected=tol, got=res)


@dataclass(frozen=True)
class LinearModel:
    """Linearised constrained dynamics M_r z'' + C_r z' + K_r z = N^T du (module docstring).

    Attributes
    ----------
    q0, tau0 : ndarray, shape (nv,)
        The equilibrium configuration and holding generalised forces.
    lam0 : ndarray, shape (nc,)
        The equilibrium multipliers [N, N m].
    nv : int
        Number of assembly coordinates.
    free : ndarray of int, shape (n_f,)
        Indices of the free (not locked) coordinates.
    N : ndarray, shape (n_f, r)
        Orthonormal basis of the constraint tangent space (dq_f = N z).
    rank : int
        Rank of the free constraint Jacobian A_f.
    singular_values : ndarray
        Singular values of A_f.
    M, C, K : ndarray, shape (r, r)
        Reduced mass [kg, kg m^2 ...], damping and stiffness.
    asymmetry : float
        Relative antisymmetric part of K removed by symmetrisation.
    omega2 : ndarray, shape (r,)
        Generalised eigenvalues of (K, M), ascending [rad^2/s^2].
    modes_z : ndarray, shape (r, r)
        M-orthonormal eigenvectors.
    """

    q0: Array
    tau0: Array
    lam0: Array
    nv: int
    free: Array
    N: Array
    rank: int
    singular_values: Array
    M: Array
    C: Array
    K: Array
    asymmetry: float
    omega2: Array
    modes_z: Array

    @property
    def n(self) -> int:
        """Number of independent coordinates r."""
        return self.N.shape[1]

    @property
    def frequencies_hz(self) -> Array:
        """Undamped natural frequencies [Hz] ascending, (r,); an unstable direction
        (omega^2 < 0) is reported as -sqrt(|omega^2|) / (2 pi)."""
        return np.sign(self.omega2) * np.sqrt(np.abs(self.omega2)) / (2.0 * np.pi)

    def embed(self, z: Array) -> Array:
        """Full-coordinate perturbations dq = E N z for z (r,) or (r, k): (nv,) or (nv, k)
        (zeros in the locked coordinates).

        Parameters
        ----------
        z : ndarray, shape (r,) or (r, k)
            Reduced coordinates.
        """
        z = np.asarray(z, dtype=float)
        out = np.zeros((self.nv,) + z.shape[1:])
        out[self.free] = self.N @ z
        return out

    @property
    def mode_shapes(self) -> Array:
        """(nv, r) mode shapes in full coordinates, column k belongs to frequencies_hz[k];
        mass-normalised (dq^T M dq = 1)."""
        return self.embed(self.modes_z)

    def state_space(self, inputs: Array | None = None, outputs: Array | None = None,
                    velocity_outputs: Array | None = None
                    ) -> tuple[Array, Array, Array, Array]:
        """First-order arrays (A, B, C, D) of x' = A x + B u, y = C x + D u, x = (z, z') (2r).

        Parameters
        ----------
        inputs : ndarray, shape (nv, m), optional
            Generalised-force directions in full coordinates (du = inputs u; default: the
            identity on all coordinates, m = nv; locked rows are ignored).
        outputs : ndarray, shape (p, nv), optional
            Position outputs y = outputs dq (default: dq itself).
        velocity_outputs : ndarray, shape (p2, nv), optional
            Appended rows y = velocity_outputs dq'.
        """
        r = self.n
        Bq = np.eye(self.nv) if inputs is None else np.asarray(inputs, dtype=float)
        if Bq.ndim != 2 or Bq.shape[0] != self.nv:
            raise ShapeError(f"inputs: expected shape ({self.nv}, m), got {Bq.shape}",
                             name="inputs", expected=(self.nv, "m"), got=Bq.shape)
        Cq = np.eye(self.nv) if outputs is None else np.asarray(outputs, dtype=float)
        if Cq.ndim != 2 or Cq.shape[1] != self.nv:
            raise ShapeError(f"outputs: expected shape (p, {self.nv}), got {Cq.shape}",
                             name="outputs", expected=("p", self.nv), got=Cq.shape)
        MiK = np.linalg.solve(self.M, self.K)
        MiC = np.linalg.solve(self.M, self.C)
        Amat = np.block([[np.zeros((r, r)), np.eye(r)], [-MiK, -MiC]])
        Bmat = np.vstack([np.zeros((r, Bq.shape[1])),
                          np.linalg.solve(self.M, self.N.T @ Bq[self.free])])
        E = self.embed(np.eye(r))  # (nv, r)
        rows = [np.hstack([Cq @ E, np.zeros((Cq.shape[0], r))])]
        if velocity_outputs is not None:
            Cv = np.asarray(velocity_outputs, dtype=float)
            if Cv.ndim != 2 or Cv.shape[1] != self.nv:
                raise ShapeError(f"velocity_outputs: expected shape (p, {self.nv}), got "
                                 f"{Cv.shape}", name="velocity_outputs",
                                 expected=("p", self.nv), got=Cv.shape)
            rows.append(np.hstack([np.zeros((Cv.shape[0], r)), Cv @ E]))
        Cmat = np.vstack(rows)
        return Amat, Bmat, Cmat, np.zeros((Cmat.shape[0], Bq.shape[1]))

    def free_response(self, dq0: Array, t: Array) -> Array:
        """Undamped (C ignored) response dq(t) (len(t), nv) from the initial displacement dq0
        (nv,) at rest, t (k,) [s], by modal superposition: z0 = N^T dq0_f (the orthogonal
        projection on the tangent space, N orthonormal), amplitudes c = Z^T M_r z0,
        z(t) = sum_k c_k cos(omega_k t) Z_k (unstable or zero omega^2 treated as 0).

        Parameters
        ----------
        dq0 : ndarray, shape (nv,)
            Initial displacement from the equilibrium.
        t : ndarray, shape (k,)
            Times [s].
        """
        dq0 = _vector("dq0", dq0, self.nv)
        t = np.asarray(t, dtype=float)
        z0 = self.N.T @ dq0[self.free]
        c0 = self.modes_z.T @ self.M @ z0  # modal amplitudes (modes are M-orthonormal)
        w = np.sqrt(np.maximum(self.omega2, 0.0))
        zt = (np.cos(np.outer(t, w)) * c0) @ self.modes_z.T  # (len(t), r)
        return zt @ self.embed(np.eye(self.n)).T


def linearize(asm: Assembly, q0: Any, tau0: Any, lam0: Any = None, *,
              locked: str | Sequence[str] = (), h: float = _FD_STEP,
              rank_tol: float = _RANK_TOL, eq_tol: float = _EQ_TOL) -> LinearModel:
    """Linearise the constrained dynamics of ``asm`` about the equilibrium (q0, v = 0, tau0)
    (module docstring for the equations, the rank handling and the finite differences).

    Parameters
    ----------
    asm : Assembly
        The planar assembly.
    q0 : array_like, shape (nv,)
        Equilibrium configuration [rad, m, modal].
    tau0 : array_like, shape (nv,)
        Holding generalised forces [N m, N].
    lam0 : array_like, shape (nc,), optional
        Multipliers [N, N m]; default from :func:`flexdyn.assembly.planar.constrained_dynamics`
        at (q0, 0, tau0) (the passive system's multipliers, also when bodies are locked).
    locked : str or sequence of str
        Names of bodies whose coordinates are held fixed.
    h : float
        Finite-difference step.
    rank_tol : float
        Relative singular-value threshold of A_f.
    eq_tol : float
        The equilibrium residual (largest absolute entry of h - tau0 - A^T lam0) must be below
        eq_tol max(1, largest absolute entry of h) on the free coordinates, and the largest
        constraint violation below eq_tol [m, rad], else :class:`NonPhysicalError` (call
        :func:`equilibrium` first).
    """
    q0 = _vector("q0", q0, asm.nv)
    tau0 = _vector("tau0", tau0, asm.nv)
    check_positive("h", h)
    check_positive("rank_tol", rank_tol)
    zero = np.zeros(asm.nv)
    if lam0 is None:
        _, lam0 = planar.constrained_dynamics(asm, q0, zero, tau0)
    lam0 = _vector("lam0", lam0, asm.nc)
    lock = _body_indices(asm, locked) if len(locked) else np.zeros(0, dtype=int)
    free = np.setdiff1d(np.arange(asm.nv), lock)
    if free.size == 0:
        raise NonPhysicalError("locked: expected at least one free body, got all locked",
                               name="locked", expected="a free body", got=locked)
    phi, Amat, _ = planar.constraints(asm, q0)
    hq = planar.bias(asm, q0, zero)
    res = (hq - tau0 - Amat.T @ lam0)[free]
    scale = max(1.0, float(np.max(np.abs(hq))))
    if np.max(np.abs(res)) > eq_tol * scale or np.max(np.abs(phi), initial=0.0) > eq_tol:
        raise NonPhysicalError(
            f"linearize: (q0, tau0, lam0) is not an equilibrium: expected residuals below "
            f"{eq_tol:g} (relative force, constraint), got {np.max(np.abs(res)) / scale:.3g} and "
            f"{np.max(np.abs(phi), initial=0.0):.3g}", name="q0", expected="equilibrium",
            got=float(np.max(np.abs(res))))
    Af = Amat[:, free]
    U, sv, Vt = np.linalg.svd(Af)
    rank = int(np.sum(sv > rank_tol * sv[0])) if sv.size and sv[0] > 0 else 0
    N = Vt[rank:].T.copy()
    if N.shape[1] == 0:
        raise NonPhysicalError("linearize: the constraints leave no motion (rank = number of "
                               f"free coordinates {free.size})", name="locked",
                               expected="mobility > 0", got=0)
    M = planar.mass_matrix(asm, q0)[np.ix_(free, free)]
    Kf = _stiffness_fd(asm, q0, lam0, free, h)[free]
    Cf = _damping_fd(asm, q0, free, h)[free]
    Mr = N.T @ M @ N
    Mr = 0.5 * (Mr + Mr.T)
    Kr = N.T @ Kf @ N
    asym = float(np.max(np.abs(Kr - Kr.T)) / max(np.max(np.abs(Kr)), 1e-300))
    Kr = 0.5 * (Kr + Kr.T)
    Cr = N.T @ Cf @ N
    Cr = 0.5 * (Cr + Cr.T)
    w2, Z = scipy.linalg.eigh(Kr, Mr)
    for a in (q0, tau0, lam0, free, N, sv, Mr, Cr, Kr, w2, Z):
        a.setflags(write=False)
    return LinearModel(q0=q0, tau0=tau0, lam0=lam0, nv=asm.nv, free=free, N=N, rank=rank,
                       singular_values=sv, M=Mr, C=Cr, K=Kr, asymmetry=asym, omega2=w2,
                       modes_z=Z)


# --------------------------------------------------------------------------------------------
# slow / fast decomposition (S0)
# --------------------------------------------------------------------------------------------

def _flex(asm: Assembly, beam: str) -> FlexBody:
    if beam not in asm.by_name:
        raise UnknownFrameError(f"beam: expected one of {list(asm.by_name)}, got {beam!r}",
                                frame=beam, valid=list(asm.by_name))
    b = asm.by_name[beam]
    if not isinstance(b, FlexBody):
        raise NonPhysicalError(f"beam: expected a FlexBody, got {type(b).__name__} {beam!r}",
                               name="beam", expected="FlexBody", got=type(b).__name__)
    return b


def slow_accelerations(asm: Assembly, beam: str | Sequence[str], q: Any, v: Any,
                       tau: Any) -> tuple[Array, Array]:
    """Rigid-beam limit of the assembly (S0's slow model, mu -> 0): the constrained dynamics with
    the modal accelerations of the flexible bodies ``beam`` held at zero,

        [M   -A^T  -E^T] [a  ]   [tau - h(q, v)]
        [A    0     0  ] [lam] = [-Adot v      ],   E a = 0 (E selects the eta coordinates),
        [E    0     0  ] [mu ]   [0            ]

    at a state with undeformed beams (eta = 0, eta' = 0) this is the rigid object-space model
    M_cr Xdd + c_cr + G_cr = U_cr of :mod:`flexdyn.assembly.object_space`. Returns (a (nv,),
    lam (nc,))."""
    names = (beam,) if isinstance(beam, str) else tuple(beam)
    q = _vector("q", q, asm.nv)
    v = _vector("v", v, asm.nv)
    tau = _vector("tau", tau, asm.nv)
    rows = []
    for nm in names:
        _flex(asm, nm)  # raises for unknown or rigid bodies
        s = asm.slices[nm]
        rows += list(range(s.start + 3, s.stop))
    E = np.zeros((len(rows), asm.nv))
    E[np.arange(len(rows)), rows] = 1.0
    M = planar.mass_matrix(asm, q)
    hv = planar.bias(asm, q, v)
    _, Amat, ad = planar.constraints(asm, q, v)
    G = np.vstack([Amat, E])
    n, c = asm.nv, G.shape[0]
    Kkt = np.zeros((n + c, n + c))
    Kkt[:n, :n] = M
    Kkt[:n, n:] = -G.T
    Kkt[n:, :n] = G
    rhs = np.concatenate([tau - hv, -ad, np.zeros(len(rows))])
    sol = np.linalg.solve(Kkt, rhs)
    return sol[:n], sol[n:n + asm.nc]


@dataclass(frozen=True)
class FastModel:
    """S0's fast subsystem: the fixed-interface modes of one beam at a frozen slow state.

    State z = (eta_m, eta_m') (2n); z' = A_f z + B_motion w'' + B_load f, y = C_f z.
    Fields: n modes, n_interface boundary interface coordinates; M_mm, K_mm, D_mm (n, n); M_mB
    (n, 3 + n_interface) mass coupling with w = (x0, y0, theta, eta_b); F_map (n, 6) the
    generalised force of S0's F_ff f; A_f (2n, 2n); B_motion (2n, 3 + n_interface) [inputs
    m/s^2, m/s^2, rad/s^2, modal/s^2]; B_load (2n, 6) [inputs N, N, N m, N, N, N m]; stations
    (p,) [m] and C_f (p, 2n) (fast deflection v_f(s) = Phi_m(s) eta_m [m], chord-frame
    transverse); input_names.
    """

    n: int
    n_interface: int
    M_mm: Array
    K_mm: Array
    D_mm: Array
    M_mB: Array
    F_map: Array
    A_f: Array
    B_motion: Array
    B_load: Array
    stations: Array
    C_f: Array
    input_names: tuple[str, ...]

    @property
    def B_f(self) -> Array:
        """(2n, 3 + n_interface + 6): [B_motion, B_load]."""
        return np.hstack([self.B_motion, self.B_load])

    @property
    def frequencies_hz(self) -> Array:
        """Undamped frequencies [Hz] of (K_mm, M_mm), ascending."""
        w2 = scipy.linalg.eigh(self.K_mm, self.M_mm, eigvals_only=True)
        return np.sign(w2) * np.sqrt(np.abs(w2)) / (2.0 * np.pi)

    def as_statespace(self, inputs: str = "all") -> Any:
        """``control.StateSpace(A_f, B, C_f, 0)`` with B = B_motion ("motion"), B_load ("loads")
        or both ("all"). Needs python-control (imported here, not at module import)."""
        B = {"motion": self.B_motion, "loads": self.B_load, "all": self.B_f}.get(inputs)
        if B is None:
            raise NonPhysicalError(f"inputs: expected 'motion', 'loads' or 'all', got {inputs!r}",
                                   name="inputs", expected=("motion", "loads", "all"),
                                   got=inputs)
        try:
            import control
        except ImportError as exc:  # pragma: no cover - control is a test dependency
            raise ImportError("FastModel.as_statespace needs python-control: "
                              "pip install control") from exc
        return control.StateSpace(self.A_f, B, self.C_f, np.zeros((self.C_f.shape[0],
                                                                  B.shape[1])))


def fast_model(asm: Assembly, beam: str, q_slow: Any, *, stations: Sequence[float] | None = None,
               n_interface: int | None = None) -> FastModel:
    """Fast (beam-modal) subsystem of the flexible body ``beam`` of ``asm`` at the frozen slow
    state q_slow (nv,) (its beam deflection is replaced by zero): module docstring.

    n_interface: number of leading basis columns that are interface coordinates (default:
    ``len(basis.interface_dofs)`` for a Craig-Bampton basis, else 0); stations: output stations
    [m] (default L/4, L/2). Raises :class:`NonPhysicalError` if K_mB is not zero (a basis whose
    modes are not K-orthogonal to its interface columns).
    """
    fb = _flex(asm, beam)
    body = fb.body
    q_slow = _vector("q_slow", q_slow, asm.nv)
    qb = q_slow[asm.slices[beam]].copy()
    qb[3:] = 0.0
    nb = (len(getattr(body.basis, "interface_dofs", ())) if n_interface is None
          else int(n_interface))
    if not 0 <= nb < body.n:
        raise NonPhysicalError(f"n_interface: expected 0..{body.n - 1}, got {nb}",
                               name="n_interface", expected=f"0..{body.n - 1}", got=nb)
    L = body.length
    st = np.asarray([0.25 * L, 0.5 * L] if stations is None else stations, dtype=float)
    if st.ndim != 1 or st.size == 0 or st.min() < 0.0 or st.max() > L:
        raise NonPhysicalError(f"stations: expected a 1-D list in [0, {L}] m, got {st}",
                               name="stations", expected=f"[0, {L}]", got=st)
    M = body.mass_matrix(fb.data, qb).copy()
    m_idx = np.arange(3 + nb, body.nv)
    b_idx = np.arange(0, 3 + nb)
    n = m_idx.size
    Mmm = M[np.ix_(m_idx, m_idx)]
    Mmm = 0.5 * (Mmm + Mmm.T)
    MmB = M[np.ix_(m_idx, b_idx)]
    Kfull = np.asarray(body.K)
    Kmm = Kfull[nb:, nb:]
    Kmm = 0.5 * (Kmm + Kmm.T)
    KmB = Kfull[nb:, :nb]
    if KmB.size and np.max(np.abs(KmB)) > _KMB_TOL * np.max(np.abs(Kmm)):
        raise NonPhysicalError("fast_model: the modes are not K-orthogonal to the interface "
                               f"columns (|K_mB| / |K_mm| = "
                               f"{np.max(np.abs(KmB)) / np.max(np.abs(Kmm)):.3g}); expected a "
                               "Craig-Bampton basis", name="basis", expected="K_mB = 0",
                               got=float(np.max(np.abs(KmB))))
    Dmm = np.zeros((n, n)) if body.D is None else np.asarray(body.D)[nb:, nb:]
    th = qb[2]
    nvec = np.array([-np.sin(th), np.cos(th)])
    sel = np.zeros((2, 6))
    sel[0, 0] = sel[0, 3] = sel[1, 1] = sel[1, 4] = 1.0
    F_map = (M[np.ix_(m_idx, [0, 1])] @ nvec)[:, None] * (nvec @ sel)[None, :] / body.mass_total
    Mi = np.linalg.inv(Mmm)
    A_f = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Kmm, -Mi @ Dmm]])
    B_motion = np.vstack([np.zeros((n, b_idx.size)), -Mi @ MmB])
    B_load = np.vstack([np.zeros((n, 6)), Mi @ F_map])
    C_f = np.hstack([body.basis.shapes(st, "v", 0)[:, nb:], np.zeros((st.size, n))])
    names = (("x0dd", "y0dd", "thetadd") + tuple(f"etab{k + 1}dd" for k in range(nb))
             + ("F1x", "F1y", "M1", "F2x", "F2y", "M2"))
    arrays = (Mmm, Kmm, Dmm, MmB, F_map, A_f, B_motion, B_load, st, C_f)
    for a in arrays:
        a.setflags(write=False)
    return FastModel(n=n, n_interface=nb, M_mm=Mmm, K_mm=Kmm, D_mm=Dmm, M_mB=MmB, F_map=F_map,
                     A_f=A_f, B_motion=B_motion, B_load=B_load, stations=st, C_f=C_f,
                     input_names=names)
