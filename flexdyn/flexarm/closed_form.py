"""Closed-form minimal-coordinate model of a planar :class:`~flexdyn.flexarm.FlexArm` (numba).

Model (De Luca & Siciliano, "Closed-form dynamic model of planar multilink lightweight robots",
IEEE Trans. SMC 21(4), 1991: the chain written directly in the minimal coordinates
nu = (theta, delta, q_m), kinetic energy summed over the links' mass elements), built from the
SAME data as the arm's assembly: every flexible link's assumed-mode (or FEM) basis, its Gauss
mass points (``gauss_points(basis.breakpoints, quad_order)``, masses rhoA w_g, the tip body as
the last point at s = L), its foreshortening matrices S(s) (:func:`foreshortening_matrices`),
hub and tip rotary inertias, rigid links as (m, COM, izz), motors and joint-rate hub rotors
(``hub_rotors="joint"``) as constant diagonal inertias.

Kinematics (same as :mod:`flexdyn.beam.floating` + :mod:`flexdyn.flexarm.model`): link i has a
root frame with origin o_i (world) and angle alpha_i, LINEAR in nu:

    alpha_1 = yaw0 + theta_1,   alpha_{i+1} = alpha_i + phi_i'(L_i) eta_i + theta_{i+1},
    o_1 = base,                 o_{i+1} = o_i + R(alpha_i) r_i(L_i),

and a mass point at station s of link i sits at p = o_i + R(alpha_i) r_i(s) with
r_i(s) = (s - eta^T S(s) eta / 2, phi(s) eta) (inextensible beam, foreshortening u_f). With
the angle row J_alpha (constant), the point's Jacobian and velocity-product acceleration are

    J_p = J_o + R [ (E r) J_alpha + [0 .. (-S eta; phi) .. 0] ],   E = [[0, -1], [1, 0]],
    a_p = a_o + R [ -alphad^2 r + 2 alphad E rdot + (-etad^T S etad, 0) ],

propagated from root to tip (o_{i+1} = the tip point of link i). Kane's equations then give

    B(nu) = sum_g m_g J_g^T J_g + sum_b I_b J_w,b^T J_w,b + B_motors + B_rotor,
    H(nu, nud) = sum_g m_g J_g^T (a_g - g)       (velocity and gravity terms),
    B nudd + H + K nu + D nud = E tau,

K = K_body + K_joint, D = D_body + D_joint, E the arm's input map (identical matrices). Rotary
inertias (hubs: J_w = J_alpha; tip bodies: J_alpha + phi'(L) on eta) have constant angle rows,
hence no velocity terms in the plane. This is the same Lagrangian as the assembly's projected
equations (:mod:`flexdyn.flexarm.minimal_form`: B = T^T M T), so B and H agree to round-off (tests:
1e-10 relative at random states) and trajectories to integration accuracy.

Speed: one :func:`ClosedFormArm.terms` call is a compiled loop over the mass points
(~2-4 us for the S1 arm against ~1 ms for the assembly + null-space route);
:meth:`ClosedFormArm.rk4_step` is a whole RK4 step under a held torque (zero-order hold).
Only ``coupling="full"`` arms (the alternate model is not a Lagrangian chain).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.basis import gauss_points
from flexdyn.beam.floating import foreshortening_matrices
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.model import FlexArm, HubBeamBody
from flexdyn.jit import njit

Array = NDArray[np.float64]

__all__ = ["ClosedFormArm"]


@njit
def _terms(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr,
           Jframe, Jtip, Mconst, M, h, want_h):  # pragma: no cover - compiled
    """Fill M (nv, nv), h (nv,) (module docstring); returns the gravity potential [J]."""
    return _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL,
                         slopeL, Lr, Jframe, Jtip, Mconst, M, h, want_h, np.empty((0, 3)),
                         np.empty((0, 3, 0)), np.empty((0, 3)))


@njit
def _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr,
                  Jframe, Jtip, Mconst, M, h, want_h, tipP, tipJ,
                  tipA):  # pragma: no cover - compiled
    """:func:`_terms` that also fills, when tipP has nl rows, each link's tip pose
    tipP (nl, 3) = (x, y, angle incl. the end slope) [m, rad], its Jacobian tipJ (nl, 3, nv)
    and velocity-product acceleration tipA (nl, 3) (angle row 0: the angle is linear in nu)."""
    nv = nu.size
    want_pts = tipP.shape[0] > 0
    nl = nmode.size
    for a in range(nv):
        h[a] = 0.0
        for b in range(nv):
            M[a, b] = Mconst[a, b]
    Ja = np.zeros(nv)
    Jo = np.zeros((2, nv))
    Jp = np.zeros((2, nv))
    JF = np.zeros((2, nv))
    ao = np.zeros(2)
    o = np.zeros(2)
    o[0] = base[0]
    o[1] = base[1]
    alpha = base[2]
    Vg = 0.0
    Se = np.zeros(8)
    for i in range(nl):
        alpha += nu[i]
        Ja[i] += 1.0
        ad = 0.0
        for a in range(nv):
            ad += Ja[a] * nud[a]
        c = np.cos(alpha)
        s = np.sin(alpha)
        n = nmode[i]
        off = doff[i]
        # hub / rigid-link rotary inertia on the frame angle
        jf = Jframe[i]
        if jf != 0.0:
            for a in range(nv):
                if Ja[a] != 0.0:
                    for b in range(nv):
                        M[a, b] += jf * Ja[a] * Ja[b]
        for p in range(npts[i] + 1):
            tip = p == npts[i]
            if tip:
                m = 0.0
                apos = Lr[i]
            else:
                m = sm[i, p]
                apos = sa[i, p]
                if m == 0.0:
                    continue
            # r, rdot in F
            rx = apos
            ry = 0.0
            rdx = 0.0
            rdy = 0.0
            sdd = 0.0
            for k in range(n):
                acc = 0.0
                accd = 0.0
                for l in range(n):
                    skl = SL[i, k, l] if tip else S[i, p, k, l]
                    acc += skl * nu[off + l]
                    accd += skl * nud[off + l]
                Se[k] = acc
                ph = phiL[i, k] if tip else phi[i, p, k]
                rx -= 0.5 * acc * nu[off + k]
                ry += ph * nu[off + k]
                rdx -= acc * nud[off + k]
                rdy += ph * nud[off + k]
                sdd += accd * nud[off + k]
            # F-axes Jacobian: (E r) J_alpha + deformation columns
            for a in range(nv):
                JF[0, a] = -ry * Ja[a]
                JF[1, a] = rx * Ja[a]
            for k in range(n):
                JF[0, off + k] -= Se[k]
                JF[1, off + k] += phiL[i, k] if tip else phi[i, p, k]
            for a in range(nv):
                Jp[0, a] = Jo[0, a] + c * JF[0, a] - s * JF[1, a]
                Jp[1, a] = Jo[1, a] + s * JF[0, a] + c * JF[1, a]
            bx = -ad * ad * rx - 2.0 * ad * rdy - sdd
            by = -ad * ad * ry + 2.0 * ad * rdx
            apx = ao[0] + c * bx - s * by
            apy = ao[1] + s * bx + c * by
            if tip:
                o[0] += c * rx - s * ry
                o[1] += s * rx + c * ry
                for a in range(nv):
                    Jo[0, a] = Jp[0, a]
                    Jo[1, a] = Jp[1, a]
                ao[0] = apx
                ao[1] = apy
            else:
                px = o[0] + c * rx - s * ry
                py = o[1] + s * rx + c * ry
                Vg -= m * (grav[0] * px + grav[1] * py)
                for a in range(nv):
                    ja0 = m * Jp[0, a]
                    ja1 = m * Jp[1, a]
                    if ja0 == 0.0 and ja1 == 0.0:
                        continue
                    for b in range(a, nv):
                        M[a, b] += ja0 * Jp[0, b] + ja1 * Jp[1, b]
                    if want_h:
                        h[a] += ja0 * (apx - grav[0]) + ja1 * (apy - grav[1])
        # tip body rotary inertia: angle alpha + phi'(L) eta; next frame angle row
        for k in range(n):
            alpha += slopeL[i, k] * nu[off + k]
            Ja[off + k] += slopeL[i, k]
        jt = Jtip[i]
        if jt != 0.0:
            for a in range(nv):
                if Ja[a] != 0.0:
                    for b in range(nv):
                        M[a, b] += jt * Ja[a] * Ja[b]
        if want_pts:
            tipP[i, 0] = o[0]
            tipP[i, 1] = o[1]
            tipP[i, 2] = alpha
            for a in range(nv):
                tipJ[i, 0, a] = Jo[0, a]
                tipJ[i, 1, a] = Jo[1, a]
                tipJ[i, 2, a] = Ja[a]
            tipA[i, 0] = ao[0]
            tipA[i, 1] = ao[1]
            tipA[i, 2] = 0.0
    # the point loop filled the upper triangle of the point part; symmetrise it (the rotary
    # parts were added as full outer products, Mconst is symmetric)
    for a in range(nv):
        for b in range(a + 1, nv):
            M[b, a] = M[a, b]
    return Vg


@njit
def _accel(nu, nud, tau, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst) = pars
    _terms(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr,
           Jframe, Jtip, Mconst, M, h, True)
    rhs = E @ tau - h - Kt @ nu - Dt @ nud
    return np.linalg.solve(M, rhs)


@njit
def _rk4(x, dt, tau, n_steps, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    """n_steps RK4 steps of x = (nu, nud, W_in, W_diss) under the held tau; in place. Returns
    max |(nu, nud)| after the steps (NaN if non-finite), a cheap divergence monitor."""
    nv = (x.size - 2) // 2
    Etau = E @ tau
    k = np.zeros((4, x.size))
    xs = np.empty(x.size)
    for _ in range(n_steps):
        for st in range(4):
            if st == 0:
                xs[:] = x
            else:
                fac = 0.5 * dt if st < 3 else dt
                for a in range(x.size):
                    xs[a] = x[a] + fac * k[st - 1, a]
            nu = xs[:nv]
            nud = xs[nv:2 * nv]
            acc = _accel(nu, nud, tau, pars, Kt, Dt, E, M, h)
            k[st, :nv] = nud
            k[st, nv:2 * nv] = acc
            k[st, 2 * nv] = Etau @ nud
            k[st, 2 * nv + 1] = nud @ (Dt @ nud)
        for a in range(x.size):
            x[a] += dt / 6.0 * (k[0, a] + 2.0 * k[1, a] + 2.0 * k[2, a] + k[3, a])
    big = 0.0
    for a in range(2 * nv):
        v = abs(x[a])
        if not v <= big:  # also catches NaN
            big = v
    return big


@njit
def _rk4_table(x, dt, taus, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    """taus.shape[0] RK4 steps of x = (nu, nud, W_in, W_diss), the torque held at row k of
    taus (nsteps, nj) over step k (zero-order hold at the step); in place. Returns max
    |(nu, nud)| after the steps (NaN if non-finite)."""
    big = 0.0
    for k in range(taus.shape[0]):
        big = _rk4(x, dt, taus[k], 1, pars, Kt, Dt, E, M, h)
        if not big <= 1e300:
            return big
    return big


@njit
def _rk4_record(x, dt, taus, rec, k0, X, row0, limit, pars, Kt, Dt, E, M,
                h):  # pragma: no cover - compiled
    """taus.shape[0] RK4 steps as :func:`_rk4_table` (global step numbers k0, k0 + 1, ...), x
    copied into X[row0 + j] (j = 0, 1, ...) after every step whose global number + 1 is a
    multiple of rec, and after a step that leaves max |(nu, nud)| >= limit or non-finite
    (then the loop stops). Returns (rows written, steps done)."""
    nrow = 0
    n = taus.shape[0]
    for k in range(n):
        big = _rk4(x, dt, taus[k], 1, pars, Kt, Dt, E, M, h)
        bad = not big < limit
        if (k0 + k + 1) % rec == 0 or bad:
            X[row0 + nrow, :] = x
            nrow += 1
        if bad:
            return nrow, k + 1
    return nrow, n


@njit
def _outputs(X, pars, nv, T, V, tipP):  # pragma: no cover - compiled
    """Per row of X (N, 2 nv + 2): kinetic and potential energy T, V (N,) [J] (V without the
    elastic part K, added by the caller) and the tip poses tipP (N, nl, 3)."""
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst) = pars
    nl = nmode.size
    M = np.zeros((nv, nv))
    h = np.zeros(nv)
    tJ = np.zeros((nl, 3, nv))
    tA = np.zeros((nl, 3))
    tP = np.zeros((nl, 3))
    for r in range(X.shape[0]):
        nu = X[r, :nv].copy()
        nud = X[r, nv:2 * nv].copy()
        V[r] = _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL,
                             SL, slopeL, Lr, Jframe, Jtip, Mconst, M, h, False, tP, tJ, tA)
        T[r] = 0.5 * (nud @ (M @ nud))
        tipP[r] = tP


class ClosedFormArm:
    """The closed-form model of a :class:`FlexArm` (module docstring).

    ``terms(nu, nud) -> (B (n_nu, n_nu), H (n_nu,))`` the S1-form inertia and velocity +
    gravity terms (owned work arrays: copy to keep); ``accelerations(nu, nud, tau)``;
    ``rk4_step(x, dt, tau, n=1)`` advances x = (nu, nud, W_in, W_diss) (2 n_nu + 2,) in place
    (W_in, W_diss the input work and the dissipated energy [J]); ``energies(nu, nud)`` ->
    (T, V) [J]; ``tip_deflections(nu)`` -> (nj,) v_i(L_i) [m] in link i's root frame (0 for
    rigid links). K, D, E: the arm's nu-space stiffness, damping and input map.
    """

    def __init__(self, arm: FlexArm) -> None:
        if not isinstance(arm, FlexArm):
            raise NonPhysicalError(f"ClosedFormArm: expected a FlexArm, got "
                                   f"{type(arm).__name__}", name="arm", expected="FlexArm",
                                   got=type(arm).__name__)
        if arm.coupling != "full":
            raise NonPhysicalError("ClosedFormArm: expected coupling='full' (the alternate model "
                                   f"is not a Lagrangian chain), got {arm.coupling!r}",
                                   name="coupling", expected="full", got=arm.coupling)
        self.arm = arm
        nj, nv = arm.nj, arm.n_nu
        self.nj, self.n_nu = nj, nv
        nmode = np.zeros(nj, dtype=np.int64)
        doff = np.zeros(nj, dtype=np.int64)
        tables = []
        Jframe, Jtip, Lr = np.zeros(nj), np.zeros(nj), np.zeros(nj)
        for i in range(nj):
            b = arm.body(i)
            if isinstance(b, HubBeamBody):
                fb = b.body
                basis = fb.basis
                n = int(fb.n)
                if n > 8:
                    raise NonPhysicalError(f"ClosedFormArm: expected <= 8 modes per link, got {n}",
                                           name="n_modes", expected="<= 8", got=n)
                L = float(fb.length)
                xg, wg = gauss_points(np.asarray(basis.breakpoints, float), fb.quad_order)
                s = np.concatenate(([0.0], xg, [L]))
                m = np.concatenate(([b.hub_mass], float(fb.props.rhoA) * wg, [fb.tip_mass]))
                ph = np.asarray(basis.shapes(s, "v", 0), float)
                Sm = (foreshortening_matrices(basis, s, 0.0, ("v",), fb.quad_order)
                      if fb.foreshortening else np.zeros((s.size, n, n)))
                slope = np.asarray(basis.shapes(np.array([L]), "v", 1), float)[0]
                nmode[i] = n
                doff[i] = nj + int(np.arange(arm.nd)[arm.delta_slices[i]][0]) if n else 0
                tables.append((s, m, ph, Sm, ph[-1], Sm[-1], slope))
                Jframe[i] = b.hub_inertia
                Jtip[i] = fb.tip_inertia
                Lr[i] = L
            else:  # _RigidLink: COM on the link axis at com_x, tip at the link length
                L = float(arm.skeleton.links[i].length)
                s = np.array([float(b.com_x)])
                tables.append((s, np.array([float(b.m)]), np.zeros((1, 0)), np.zeros((1, 0, 0)),
                               np.zeros(0), np.zeros((0, 0)), np.zeros(0)))
                Jframe[i] = float(b.inertia)
                Lr[i] = L
        P = max(t[0].size for t in tables)
        nmx = max(1, int(nmode.max()))
        sa, sm = np.zeros((nj, P)), np.zeros((nj, P))
        phi, S = np.zeros((nj, P, nmx)), np.zeros((nj, P, nmx, nmx))
        phiL, SL, slopeL = np.zeros((nj, nmx)), np.zeros((nj, nmx, nmx)), np.zeros((nj, nmx))
        npts = np.zeros(nj, dtype=np.int64)
        for i, (s, m, ph, Sm, pL, sL, sl) in enumerate(tables):
            k, n = s.size, int(nmode[i])
            npts[i] = k
            sa[i, :k], sm[i, :k] = s, m
            phi[i, :k, :n], S[i, :k, :n, :n] = ph, Sm
            phiL[i, :n], SL[i, :n, :n], slopeL[i, :n] = pL, sL, sl
        Mconst = np.array(arm.B_rotor, dtype=float)  # hub rotors on the joint rates (if any)
        if arm.nm:
            r = nj + arm.nd + np.arange(arm.nm)
            Mconst[r, r] = arm.asm.by_name["motors"].inertia
        self.K = np.ascontiguousarray(arm.K_body + arm.K_joint)
        self.D = np.ascontiguousarray(arm.D_body + arm.D_joint)
        self.E = np.ascontiguousarray(arm.E, dtype=float)
        base = np.asarray(arm.skeleton.base, float)
        self._pars = (base, np.asarray(arm.gravity, float).copy(), nmode, doff, npts, sa, sm,
                      phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip, Mconst)
        self._phiL, self._doff, self._nmode = phiL, doff, nmode
        self.M = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self.tip_pose = np.zeros((nj, 3))
        self.tip_jacobian = np.zeros((nj, 3, nv))
        self.tip_bias = np.zeros((nj, 3))
        # compile (or load from numba's cache) outside any timed loop
        x = np.zeros(2 * nv + 2)
        _rk4(x, 1e-6, np.zeros(nj), 1, self._pars, self.K, self.D, self.E, self.M, self.h)
        _terms(x[:nv], x[:nv], *self._pars, self.M, self.h, True)
        _rk4_table(x, 1e-6, np.zeros((1, nj)), self._pars, self.K, self.D, self.E, self.M,
                   self.h)
        self.tip_kinematics(x[:nv], x[:nv])
        self.simulate(x, 1e-6, np.zeros((1, nj)), 1, np.zeros((2, x.size)))
        self.outputs(np.zeros((1, x.size)))

    def _check(self, name: str, x: ArrayLike, n: int) -> Array:
        a = np.ascontiguousarray(x, dtype=float)
        if a.shape != (n,):
            raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                             expected=(n,), got=a.shape)
        return a

    def terms(self, nu: ArrayLike, nud: ArrayLike) -> tuple[Array, Array]:
        """(B (n_nu, n_nu), H (n_nu,)) at (nu, nud) [SI]; arrays owned by the model."""
        n = self.n_nu
        _terms(self._check("nu", nu, n), self._check("nud", nud, n), *self._pars, self.M,
               self.h, True)
        return self.M, self.h

    def mass(self, nu: ArrayLike) -> Array:
        """B(nu) (n_nu, n_nu) (owned work array)."""
        n = self.n_nu
        _terms(self._check("nu", nu, n), np.zeros(n), *self._pars, self.M, self.h, False)
        return self.M

    def accelerations(self, nu: ArrayLike, nud: ArrayLike, tau: ArrayLike) -> Array:
        """nudd (n_nu,) of B nudd + H + K nu + D nud = E tau."""
        n = self.n_nu
        return _accel(self._check("nu", nu, n), self._check("nud", nud, n),
                      self._check("tau", tau, self.nj), self._pars, self.K, self.D, self.E,
                      self.M, self.h)

    def tip_kinematics(self, nu: ArrayLike, nud: ArrayLike) -> tuple[Array, Array, Array]:
        """Every link's tip as an attachment point, from the same kernel as :meth:`terms`:
        pose (nj, 3) = (x, y, angle) [m, m, rad] in world axes (the angle includes the end
        slope: the frame angle of the next link before its joint angle), Jacobian
        (nj, 3, n_nu) with tip velocity = J nud, and the velocity-product acceleration
        (nj, 3) with tip acceleration = J nudd + bias (angle entry 0: the angle is linear in
        nu). Arrays owned by the model (also fills B, H: :meth:`terms`)."""
        n = self.n_nu
        _terms_points(self._check("nu", nu, n), self._check("nud", nud, n), *self._pars,
                      self.M, self.h, True, self.tip_pose, self.tip_jacobian, self.tip_bias)
        return self.tip_pose, self.tip_jacobian, self.tip_bias

    def rk4_table(self, x: Array, dt: float, taus: Array) -> float:
        """Advance x = (nu, nud, W_in, W_diss) by taus.shape[0] RK4 steps of dt [s], the torque
        held at row k of taus (nsteps, nj) [N m] over step k (in place). Returns max
        |(nu, nud)| after the steps (NaN if not finite)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        taus = np.ascontiguousarray(taus, dtype=float)
        if taus.ndim != 2 or taus.shape[1] != self.nj:
            raise ShapeError(f"taus: expected shape (nsteps, {self.nj}), got {taus.shape}",
                             name="taus", expected=("nsteps", self.nj), got=taus.shape)
        return float(_rk4_table(x, float(dt), taus, self._pars, self.K, self.D, self.E, self.M,
                                self.h))

    def simulate(self, x: Array, dt: float, taus: Array, rec: int, X: Array, row0: int = 0,
                 k0: int = 0, limit: float = 1e8) -> tuple[int, int]:
        """RK4 steps as :meth:`rk4_table` (torque row k held over step k; global step numbers
        from k0), x copied into X[row0 + j] after every step whose global number + 1 is a
        multiple of rec; stops early (after recording) when max |(nu, nud)| >= limit or not
        finite. X needs row0 + taus.shape[0] // rec + 1 rows. Returns (rows written, steps
        done)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        taus = np.ascontiguousarray(taus, dtype=float)
        rec = max(1, int(rec))
        need = (row0 + taus.shape[0] // rec + 1, x.size)
        if X.ndim != 2 or X.shape[1] != x.size or X.shape[0] < need[0]:
            raise ShapeError(f"X: expected shape (>= {need[0]}, {x.size}), got {X.shape}",
                             name="X", expected=need, got=X.shape)
        r, k = _rk4_record(x, float(dt), taus, rec, int(k0), X, int(row0), float(limit),
                           self._pars, self.K, self.D, self.E, self.M, self.h)
        return int(r), int(k)

    def outputs(self, X: Array) -> tuple[Array, Array, Array]:
        """(T (N,), V (N,), tip poses (N, nj, 3)) [J, J, m/rad] of the states X (N, 2 n_nu + 2)
        (rows as in :meth:`rk4_step`), one compiled pass (:meth:`energies`,
        :meth:`tip_kinematics`)."""
        X = np.ascontiguousarray(X, dtype=float)
        N, n = X.shape[0], self.n_nu
        T, V = np.zeros(N), np.zeros(N)
        P = np.zeros((N, self.nj, 3))
        _outputs(X, self._pars, n, T, V, P)
        nu = X[:, :n]
        V += 0.5 * np.einsum("ij,jk,ik->i", nu, self.K, nu)
        return T, V, P

    def rk4_step(self, x: Array, dt: float, tau: ArrayLike, n: int = 1) -> float:
        """Advance x = (nu, nud, W_in, W_diss) by n RK4 steps of dt [s] under the held tau
        (in place; x must be a contiguous float array of size 2 n_nu + 2). Returns
        max |(nu, nud)| after the steps (NaN if the state is not finite)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        return float(_rk4(x, float(dt), self._check("tau", tau, self.nj), int(n), self._pars,
                          self.K, self.D, self.E, self.M, self.h))

    def energies(self, nu: ArrayLike, nud: ArrayLike) -> tuple[float, float]:
        """(T, V) [J]: kinetic, and elastic + joint-spring + gravity potential."""
        n = self.n_nu
        nu, nud = self._check("nu", nu, n), self._check("nud", nud, n)
        Vg = _terms(nu, nud, *self._pars, self.M, self.h, False)
        return 0.5 * float(nud @ self.M @ nud), 0.5 * float(nu @ self.K @ nu) + float(Vg)

    def tip_deflections(self, nu: ArrayLike) -> Array:
        """v_i(L_i) (nj,) [m] in link i's root frame (0 for rigid links)."""
        nu = self._check("nu", nu, self.n_nu)
        out = np.zeros(self.nj)
        for i in range(self.nj):
            n, o = int(self._nmode[i]), int(self._doff[i])
            out[i] = float(self._phiL[i, :n] @ nu[o:o + n])
        return out
