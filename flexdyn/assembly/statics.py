"""Static equilibrium of a planar assembly in which actuated arms hold a passive flexible beam.

Problem
-------
A :class:`~flexdyn.assembly.planar.FlexBody` beam (floating frame in the CHORD frame: a basis
with v = 0 at both held ends, ``s_ref = s_origin = L/2``, see :mod:`flexdyn.beam.floating`) is
welded to N >= 1 planar arms (:class:`~flexdyn.assembly.planar.ArmBody`), one weld each; the
equations are written below for the two-arm case (ends held) and generalised at the end of this
section. Everything
is at rest (v = a = 0). Prescribed: the chord-frame pose X = (x0, y0, theta) [m, m, rad], the end
slopes of the beam relative to the chord v'(s_left), v'(s_right) [rad] (0, 0: both ends clamped
along the chord, "the beam horizontal" for theta = 0) and the internal axial force ``tension``
[N]. Unknowns: the modal coordinates eta (n,), the wrenches W_L, W_R (3 each: fx, fy [N] world,
mz [N m]) of the arms on the beam, then the joint angles and the holding torques of the arms.

Beam equations (rows of ``M a + h = Q`` of the beam at v = a = 0; planar.py conventions)::

    h_b(X, eta) - J_L(X, eta)^T W_L - J_R(X, eta)^T W_R = 0          (3 + n)
    v'(s_L) = slopes[0],  v'(s_R) = slopes[1]   i.e. Phi_v'(s_end) eta  (2)
    (W_R[:2] - W_L[:2]) . e / 2 = tension,  e = (cos theta, sin theta)   (1)

with h_b(q, 0) = K eta - Q_gravity(q) and J_end the planar point Jacobians of the held stations
(:meth:`FloatingBeam.point_jacobian`). n + 6 equations in n + 6 unknowns (eta, W_L, W_R).
N holders at stations s_1 < ... < s_N: the sum runs over the N wrenches, one slope row per
station whose slope is a beam coordinate (``slopes``), one transverse row v(s_k) = offsets[k]
per station whose displacement is one (interior holders: a Craig-Bampton basis with v and v'
interface coordinates there), and N - 1 segment tensions; n + 3 N equations in n + 3 N
unknowns (checked: otherwise the wrenches are indeterminate or over-constrained). The
residual is a polynomial of degree <= 2 in eta (the foreshortening u_f = eta^T S eta / 2 is
quadratic, the rest linear) and linear in W, so Newton's method with a central-difference
Jacobian in eta (exact for quadratics) and the exact W columns converges quadratically; the
coupling through the foreshortening is weak (it vanishes at theta = 0 with zero tension).

Why ``tension`` must be prescribed: the beam axis is inextensible, so an equal and opposite pair
of forces along the chord does no work on any beam coordinate at eta = 0 (only through the
second-order foreshortening) - the beam's equations alone leave that internal component
undetermined; the arms can squeeze or stretch the beam at will. ``tension`` is the axial force
at mid-span, (W_R - W_L) . e / 2 (= the normal force N(L/2) of small-deflection statics; > 0
stretches). Default 0.

Why the end moments are determined (and by what)
-------------------------------------------------
A rigid beam held by two welds has 3 equations for 6 wrench components: the tension, a shear
pair and a bending pair are internal wrenches that do no work on the rigid body, so the static
problem is indeterminate (3 times). A flexible model determines the bending/shear pairs only if
the end slopes are coordinates of the beam, i.e. if the end moments are work-conjugate to beam
coordinates. A Craig-Bampton basis (Craig & Bampton, AIAA J. 6(7), 1968) with the end slopes as
interface coordinates has exactly that: its constraint modes are the static shapes of unit end
slopes, which for a uniform Euler-Bernoulli beam with cubic Hermite elements are the exact cubics
x (1 - x/L)^2 and -x^2/L (1 - x/L) [rad^-1 scale], and they are K-orthogonal to the
fixed-interface modes. With the slopes held at zero the interface rows read
M_L = int w psi_L dx = w L^2/12 and M_R = -w L^2/12: the consistent fixed-end moments of a
uniformly loaded clamped-clamped beam (e.g. Timoshenko & Gere, *Mechanics of Materials*;
Przemieniecki, *Theory of Matrix Structural Analysis*, 1968, ch. 5), independent of the number of
fixed-interface modes. A pure clamped-clamped modal basis has v'(0) = v'(L) = 0 in every column:
the end moments enter only the rigid rotation row through their sum, their difference is a
workless internal wrench again, and the equations are singular
(:class:`SingularConfigurationError` here). The mid-span sag converges to the closed form
w L^4 / (384 EI) as fixed-interface modes are added (symmetric modes 1, 3, 5, ... carry it).

Arms
----
With eta known, the held points' poses follow (:meth:`FloatingBeam.point_pose`); each arm's
end frame is put there (weld: angle + ``angle_offset``) by planar IK,
:func:`flexdyn.rigid.ik.solve_ik` (planar target) seeded by ``q_seed`` or, for standard planar
3R arms, by the closed form :func:`flexdyn.rigid.ik.ik_planar_3r` on the ``elbows`` branch
(default for two arms: the first "up", the second "down", mirror-image postures of two arms
facing each other across the beam), then
polished to ``tol``. Holding torques (arm rows of M a + h = tau + A^T lam, a = 0; the beam pushes
on the arm with -W)::

    tau_arm = h_arm(q, 0) + J_arm(q)^T W          (= h - J^T lam for the arm as body 1).

Multipliers: lam = -W when the arm is body 1 of the attachment (planar.py convention: the wrench
of body 1 on body 2 is -lam), +W when the beam is body 1.

The returned :class:`StaticSolution` checks itself: ``residual`` = max(|phi(q)|, |a|) with a from
``constrained_dynamics(asm, q, 0, tau)``; ``lam_mismatch`` compares the KKT multipliers with lam.
SI units, world axes, moments about +z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.assembly.object_space import closed_form_3r
from flexdyn.assembly.planar import (
    ArmBody,
    Assembly,
    Attachment,
    FlexBody,
    constrained_dynamics,
    constraints,
)
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnknownFrameError,
    UnreachablePoseError,
    check_positive,
)
from flexdyn.rigid.arm import planar_jacobian
from flexdyn.rigid.ik import ik_planar_3r, solve_ik

Array = NDArray[np.float64]

__all__ = ["StaticSolution", "static_hold"]

_FD_STEP = 1e-3  # eta perturbation for the Jacobian (exact for the quadratic residual)
_MAX_NEWTON = 30
_FLOOR = 10.0  # accepted residual when Newton stalls at round-off: 10 tol m |g|
_RANK_TOL = 1e-12  # smallest / largest singular value of the equilibrated Jacobian
_ARM_RANK_TOL = 1e-8  # same for an arm's planar Jacobian at the holding posture
_END_V_TOL = 1e-9  # |v(s_k)| per unit shape, relative to the largest |Phi_v|: fixed by the basis
_SCALE_STATIONS = 33  # stations sampled for the largest |Phi_v|, |Phi_v'| of the basis
_MIRROR_ELBOWS = ("up", "down")  # two arms facing each other: mirror-image elbow branches


@dataclass(frozen=True)
class StaticSolution:
    """Static equilibrium of an assembly holding a flexible beam (see the module docstring).

    q: (nv,) assembly coordinates [rad | m]; tau: (nv,) holding torques [N m], zeros on the beam;
    lam: (nc,) attachment multipliers (planar.py order and sign); wrenches: {attachment name:
    (3,) wrench (fx [N], fy [N], mz [N m]) of the arm ON THE BEAM, world axes}; left / right:
    attachment names of the ends at the smaller / larger station; constraint_residual
    (max |phi|, m | rad), acceleration_residual (max |a| from constrained_dynamics at v = 0,
    m/s^2 | rad/s^2 | modal), residual = max of the two; lam_mismatch: max |lam_KKT - lam|;
    beam_residual: max |beam equations| at the end of Newton; iterations; metrics:
    ``vertical_force_sum_n``, ``horizontal_force_sum_n``, ``end_moment_left_nm``,
    ``end_moment_right_nm``, ``beam_weight_n`` (m |g|), ``tension_n`` (mid-span axial force),
    ``shear_left_n`` / ``shear_right_n`` (end forces along the chord normal
    (-sin theta, cos theta)), ``midspan_deflection_m`` (v(L/2) in the chord frame, + along the
    normal), ``end_slope_left_rad``, ``end_slope_right_rad``.
    """

    q: Array
    tau: Array
    lam: Array
    wrenches: dict[str, Array]
    left: str
    right: str
    constraint_residual: float
    acceleration_residual: float
    lam_mismatch: float
    beam_residual: float
    iterations: int
    metrics: dict[str, float] = field(default_factory=dict)
    holders: tuple[str, ...] = ()

    @property
    def residual(self) -> float:
        """max(constraint residual, acceleration residual)."""
        return max(self.constraint_residual, self.acceleration_residual)

    @property
    def wrench_left(self) -> Array:
        """Wrench (fx, fy, mz) of the left arm on the beam."""
        return self.wrenches[self.left]

    @property
    def wrench_right(self) -> Array:
        """Wrench (fx, fy, mz) of the right arm on the beam."""
        return self.wrenches[self.right]


def _vec(name: str, value: ArrayLike, n: int) -> Array:
    a = np.asarray(value, dtype=float)
    if a.shape != (n,):
        raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                         expected=(n,), got=a.shape)
    if not np.all(np.isfinite(a)):
        raise NonPhysicalError(f"{name}: expected finite values, got {a.tolist()}", name=name,
                               expected="finite", got=a.tolist())
    return a


def _check_rank(Jm: Array, what: str, rtol: float) -> None:
    """Raise SingularConfigurationError if the row/column-equilibrated Jm is rank deficient."""
    B = np.abs(Jm)
    if np.any(B.max(axis=1) == 0.0) or np.any(B.max(axis=0) == 0.0):
        ratio = 0.0
    else:
        # alternate row and column max-scaling (a few passes equilibrate entries spread over
        # many decades, e.g. a stiffness scaled by 1e6 next to unit slope rows)
        Js = np.array(Jm, dtype=float)
        for _ in range(6):
            Js /= np.max(np.abs(Js), axis=1)[:, None]
            Js /= np.max(np.abs(Js), axis=0)[None, :]
        sv = np.linalg.svd(Js, compute_uv=False)
        ratio = float(sv[-1] / sv[0])
    if ratio < rtol:
        raise SingularConfigurationError(
            f"{what}: expected a non-singular Jacobian (smallest/largest singular value >= "
            f"{rtol:g}), got {ratio:.3e}", expected=rtol, got=ratio)


def _beam_attachments(asm: Assembly, beam: str) -> list[tuple[Attachment, int]]:
    """The beam's attachments with the beam's side (1 or 2)."""
    out = []
    for att in asm.attachments:
        if att.body2 == beam:
            out.append((att, 2))
        elif att.body1 == beam:
            out.append((att, 1))
    return out


def static_hold(asm: Assembly, beam: str, X: ArrayLike, *,
                slopes: ArrayLike | None = None, tension: float | ArrayLike = 0.0,
                offsets: ArrayLike | None = None,
                q_seed: ArrayLike | None = None,
                elbows: Sequence[str] | None = None, tol: float = 1e-12) -> StaticSolution:
    """Static equilibrium of ``asm`` with the flexible body ``beam`` held at frame pose ``X``.

    Parameters
    ----------
    asm : Assembly
        Planar assembly of the flexible body ``beam`` and N >= 1 :class:`ArmBody` arms, each
        welded once to ``beam`` (no other bodies or attachments).
    beam : str
        Name of the flexible body.
    X : array_like, shape (3,)
        (3,) pose (x0, y0, theta) [m, m, rad] of the beam's floating frame (the chord frame
        for a basis with v = 0 at both outer held stations, the root frame for a clamped
        one).
    slopes : array_like, shape (N,), optional
        (N,) slopes v'(s_k) [rad] relative to the frame at the held stations in station
        order (default zeros: clamped along the frame axis); used where the slope is a beam
        coordinate, and must be 0 where the basis fixes it.
    tension : float or array_like, shape (N - 1,)
        Axial force [N] (> 0 stretches) of each of the N - 1 segments between consecutive
        holders, T_k = (sum_{j>k} W_j - sum_{j<=k} W_j) . e / 2 (the mid-span normal force
        for N = 2); a scalar is used for every segment. Undetermined by the inextensible
        beam.
    offsets : array_like, shape (N,), optional
        (N,) transverse displacements v(s_k) [m] of the held stations relative to the frame
        axis (default zeros), used where v(s_k) is a beam coordinate (interior holders of a
        chord-framed beam) and must be 0 where the basis fixes it.
    q_seed : array_like, shape (nv,), optional
        (asm.nv,) optional seed for the arms' IK (beam entries ignored).
    elbows : sequence of str, optional
        (N,) elbow branches ("up"/"down") for the closed-form 3R seed when ``q_seed`` is
        None; default ("up", "down") for N = 2 (mirror-image postures of two arms facing
        each other), "up" for every arm otherwise.
    tol : float
        Newton / IK tolerance (beam equations scaled by the beam weight m |g|; IK residual
        norm [m, rad]).

    Returns
    -------
    StaticSolution
        The equilibrium (equations in the module docstring).

    Notes
    -----
    Unknowns: eta (n) and the N wrenches W_k (3N). Equations: the 3 + n beam rows, one slope
    row per station whose slope is a coordinate, one transverse row per station whose v is a
    coordinate, and the N - 1 tensions; the counts must match (else NonPhysicalError naming
    them).

    Raises
    ------
    UnknownFrameError: ``beam`` is not a body of ``asm``.
    NonPhysicalError: ``beam`` is not a FlexBody (rigid: statically indeterminate), attachments
        are not welds to distinct arms, the equation count does not match the unknowns, a
        slope or offset is prescribed where the basis fixes it; non-finite input.
    ShapeError: X, slopes, offsets, tension, q_seed, elbows of the wrong shape.
    SingularConfigurationError: the beam equations are singular (e.g. a basis without end-slope
        coordinates), Newton does not converge, or an arm is singular at the holding posture.
    UnreachablePoseError: an arm cannot reach its station of the beam.
    """
    if beam not in asm.by_name:
        raise UnknownFrameError(f"static_hold: expected a body of the assembly, got {beam!r}; "
                                f"bodies: {', '.join(asm.by_name)}", frame=beam,
                                valid=list(asm.by_name))
    body = asm.by_name[beam]
    if not isinstance(body, FlexBody):
        raise NonPhysicalError(
            f"static_hold: body {beam!r}: expected a FlexBody (a rigid beam held by two welds is "
            f"statically indeterminate), got {type(body).__name__}", name="beam",
            expected="FlexBody", got=type(body).__name__)
    X = _vec("X", X, 3)
    tol = check_positive("tol", tol)
    seed = None if q_seed is None else _vec("q_seed", q_seed, asm.nv)

    atts = _beam_attachments(asm, beam)
    if not atts or any(a.kind != "weld" for a, _ in atts):
        raise NonPhysicalError(
            f"static_hold: expected the beam {beam!r} welded to its holders, got "
            f"{[(a.name, a.kind) for a, _ in atts]}", name="attachments",
            expected="welds", got=[(a.name, a.kind) for a, _ in atts])
    others = [asm.by_name[a.body1 if side == 2 else a.body2] for a, side in atts]
    if (any(not isinstance(o, ArmBody) for o in others)
            or len({o.name for o in others}) != len(others)):
        raise NonPhysicalError(
            "static_hold: expected each weld of the beam to its own ArmBody, got "
            f"{[type(o).__name__ + ' ' + o.name for o in others]}", name="attachments",
            expected="one ArmBody per weld", got=[o.name for o in others])
    involved = {beam} | {o.name for o in others}
    if set(asm.by_name) != involved or len(asm.attachments) != len(atts):
        raise NonPhysicalError(
            "static_hold: expected an assembly of the beam and its holding arms only, got "
            f"bodies {list(asm.by_name)} and {len(asm.attachments)} attachments",
            name="assembly", expected=sorted(involved), got=list(asm.by_name))
    N = len(atts)
    slopes = np.zeros(N) if slopes is None else _vec("slopes", slopes, N)
    offsets = np.zeros(N) if offsets is None else _vec("offsets", offsets, N)
    tension_arr = np.asarray(tension, dtype=float)
    tensions = (np.full(N - 1, float(tension_arr)) if tension_arr.ndim == 0
                else _vec("tension", tension_arr, N - 1))
    if not np.all(np.isfinite(tensions)):
        raise NonPhysicalError(f"tension: expected finite values, got {tensions.tolist()}",
                               name="tension", expected="finite", got=tensions.tolist())

    fb = body.body  # FloatingBeam
    bpoint = [a.point2 if side == 2 else a.point1 for a, side in atts]
    st = [fb.station(p) for p in bpoint]
    order = np.argsort([float(s.s[0]) for s in st])
    atts = [atts[k] for k in order]
    others = [others[k] for k in order]
    bpoint = [bpoint[k] for k in order]
    st = [st[k] for k in order]

    # which station conditions are equations: a row of the basis that is identically zero is
    # fixed by the basis itself (v = 0 at a chord end, v = v' = 0 at a clamped root)
    grid = [fb.station(x) for x in np.linspace(0.0, fb.length, _SCALE_STATIONS)]
    scale_v = max(max(float(np.max(np.abs(g.phi_v))) for g in grid), 1.0e-300)
    scale_s = max(max(float(np.max(np.abs(g.dphi_v))) for g in grid), 1.0e-300)
    v_rows, v_vals, s_rows, s_vals = [], [], [], []
    for k, s in enumerate(st):
        for row, val, rows, vals, scale, what in (
                (s.phi_v[0], offsets[k], v_rows, v_vals, scale_v, "offsets"),
                (s.dphi_v[0], slopes[k], s_rows, s_vals, scale_s, "slopes")):
            if np.max(np.abs(row)) > _END_V_TOL * scale:
                rows.append(row)
                vals.append(val)
            elif val != 0.0:
                raise NonPhysicalError(
                    f"static_hold: {what}[{k}]: the basis fixes it at the held station "
                    f"s = {float(s.s[0])} m (expected 0), got {val}", name=what,
                    expected=0.0, got=float(val))
    n = fb.n
    n_eq = 3 + n + len(v_rows) + len(s_rows) + (N - 1)
    if n_eq < n + 3 * N:  # a held station whose slope or position no beam coordinate moves
        raise SingularConfigurationError(
            f"static_hold: equations of beam {beam!r}: expected {n + 3 * N} equations (eta and "
            f"{N} wrenches), got {n_eq}: the wrenches are statically indeterminate (the held "
            "stations' slopes must be beam coordinates, e.g. Craig-Bampton interface modes)",
            expected=n + 3 * N, got=n_eq)
    if n_eq > n + 3 * N:
        raise NonPhysicalError(
            f"static_hold: expected {n + 3 * N} equations (eta and {N} wrenches), got {n_eq} "
            f"({len(v_rows)} transverse and {len(s_rows)} slope conditions at the held "
            "stations): a beam held at both ends needs a chord-framed basis (v = 0 at the "
            "outer held stations)", name="basis", expected=n + 3 * N, got=n_eq)
    cond_rows = np.array(v_rows + s_rows).reshape(-1, n)
    cond_vals = np.array(v_vals + s_vals, dtype=float)
    slope_rows = np.vstack([s.dphi_v[0] for s in st])  # (N, n)

    data = fb.create_data()
    c, s_ = math.cos(X[2]), math.sin(X[2])
    e = np.array([c, s_])
    # tension row k: (sum_{j>k} W_j[:2] - sum_{j<=k} W_j[:2]) . e / 2
    sign = np.where(np.arange(N)[None, :] > np.arange(N - 1)[:, None], 0.5, -0.5)
    weight = fb.mass_total * float(np.linalg.norm(fb.gravity))
    fscale = max(weight, 1.0)
    zeros_v = np.zeros(fb.nv)

    def beam_q(eta: Array) -> Array:
        return np.concatenate([X, eta])

    def force_rows(eta: Array, W: Array) -> Array:
        qb = beam_q(eta)
        r = fb.bias(data, qb, zeros_v).copy()
        for k in range(N):
            r -= fb.point_jacobian(data, qb, bpoint[k]).T @ W[3 * k:3 * k + 3]
        return r

    def tension_rows(W: Array) -> Array:
        return sign @ (W.reshape(N, 3)[:, :2] @ e) - tensions

    def residual(z: Array) -> Array:
        eta, W = z[:n], z[n:]
        return np.concatenate([force_rows(eta, W), cond_rows @ eta - cond_vals,
                               tension_rows(W)])

    nc_rows = len(cond_vals)

    def jacobian(z: Array) -> Array:
        eta, W = z[:n], z[n:]
        Jm = np.zeros((n + 3 * N, n + 3 * N))
        qb = beam_q(eta)
        for j in range(n):
            d = np.zeros(n)
            d[j] = _FD_STEP
            Jm[:n + 3, j] = (force_rows(eta + d, W) - force_rows(eta - d, W)) / (2 * _FD_STEP)
        for k in range(N):
            Jm[:n + 3, n + 3 * k:n + 3 * k + 3] = -fb.point_jacobian(data, qb, bpoint[k]).T
        Jm[n + 3:n + 3 + nc_rows, :n] = cond_rows
        r0 = n + 3 + nc_rows
        for k in range(N):
            Jm[r0:, n + 3 * k:n + 3 * k + 2] = sign[:, k:k + 1] * e[None, :]
        return Jm

    z = np.zeros(n + 3 * N)
    F = residual(z)
    it = 0
    Jm = jacobian(z)
    _check_rank(Jm, f"static_hold: equations of beam {beam!r} (end slopes must be beam "
                    "coordinates, e.g. Craig-Bampton interface modes)", _RANK_TOL)
    rnorm = float(np.max(np.abs(F)))
    while rnorm > tol * fscale and it < _MAX_NEWTON:
        if it:
            Jm = jacobian(z)
        z_new = z - np.linalg.solve(Jm, F)
        F_new = residual(z_new)
        r_new = float(np.max(np.abs(F_new)))
        it += 1
        if r_new >= rnorm:  # no progress: round-off floor (accepted below) or divergence
            break
        z, F, rnorm = z_new, F_new, r_new
    if not rnorm <= _FLOOR * tol * fscale:
        raise SingularConfigurationError(
            f"static_hold: Newton on the beam equations: expected max residual <= "
            f"{_FLOOR * tol * fscale:.3e} N, got {rnorm:.3e} after {it} iterations",
            expected=_FLOOR * tol * fscale, got=rnorm)
    eta, W = z[:n], z[n:]
    qb = beam_q(eta)

    # arms: planar IK onto the held points, then the holding torques
    q = np.zeros(asm.nv)
    tau = np.zeros(asm.nv)
    lam = np.zeros(asm.nc)
    q[asm.slices[beam]] = qb
    if elbows is None:
        elb = _MIRROR_ELBOWS if N == 2 else ("up",) * N
    else:
        elb = tuple(elbows)
    if len(elb) != N or any(b not in ("up", "down") for b in elb):
        raise NonPhysicalError(f"elbows: expected {N} of 'up'/'down', got {elb!r}",
                               name="elbows", expected=("up", "down"), got=elb)
    rows = {}
    r0 = 0
    for att in asm.attachments:
        rows[att.name] = r0
        r0 += att.rows
    wrenches: dict[str, Array] = {}
    for k, ((att, side), arm_body) in enumerate(zip(atts, others, strict=True)):
        arm = arm_body.arm
        apoint = att.point1 if side == 2 else att.point2
        pose = fb.point_pose(data, qb, bpoint[k]).copy()
        pose[2] += att.angle_offset if side == 2 else -att.angle_offset
        sl = asm.slices[arm_body.name]
        if seed is not None:
            start = seed[sl]
        else:
            cf = closed_form_3r(arm) if arm.frame_id(apoint) == arm.ee_frame_id else None
            if cf is not None:
                lengths, bx, by, yaw = cf
                cy, sy = math.cos(yaw), math.sin(yaw)
                dx, dy = pose[0] - bx, pose[1] - by
                try:
                    start = ik_planar_3r(lengths, (cy * dx + sy * dy, -sy * dx + cy * dy,
                                                   pose[2] - yaw), elbow=elb[k])
                except UnreachablePoseError as exc:
                    raise UnreachablePoseError(
                        f"static_hold: arm {arm.name!r} cannot reach the beam end "
                        f"{att.name!r} at {pose.tolist()}: {exc.message}", arm=arm.name,
                        **exc.fields) from exc
            else:
                start = arm.q_neutral
        try:
            qa = solve_ik(arm, arm_body.data, apoint, pose, start, planar=True, tol=tol).q
        except UnreachablePoseError as exc:
            raise UnreachablePoseError(
                f"static_hold: arm {arm.name!r} cannot reach the beam end {att.name!r} at "
                f"{pose.tolist()}: {exc.message}", arm=arm.name, **exc.fields) from exc
        Ja = planar_jacobian(arm, arm_body.data, qa, apoint)
        _check_rank(Ja, f"static_hold: arm {arm.name!r} at the holding posture", _ARM_RANK_TOL)
        Wk = W[3 * k:3 * k + 3].copy()
        q[sl] = qa
        tau[sl] = arm_body.bias(qa, np.zeros(arm.nv)) + Ja.T @ Wk
        lam[rows[att.name]:rows[att.name] + 3] = -Wk if side == 2 else Wk
        wrenches[att.name] = Wk

    # self-check on the assembly's own equations
    phi, _, _ = constraints(asm, q)
    a, lam_kkt = constrained_dynamics(asm, q, np.zeros(asm.nv), tau)
    WL, WR = W[0:3], W[3 * N - 3:3 * N]
    Wsum = W.reshape(N, 3).sum(axis=0)
    nrm = np.array([-s_, c])
    mid = float(fb.station(0.5 * fb.length).phi_v[0] @ eta)
    metrics = {
        "vertical_force_sum_n": float(Wsum[1]),
        "horizontal_force_sum_n": float(Wsum[0]),
        "end_moment_left_nm": float(WL[2]),
        "end_moment_right_nm": float(WR[2]),
        "beam_weight_n": weight,
        "tension_n": float(tension_rows(W)[0] + tensions[0]) if N > 1 else 0.0,
        "shear_left_n": float(WL[:2] @ nrm),
        "shear_right_n": float(WR[:2] @ nrm),
        "midspan_deflection_m": mid,
        "end_slope_left_rad": float(slope_rows[0] @ eta),
        "end_slope_right_rad": float(slope_rows[-1] @ eta),
    }
    return StaticSolution(
        q=q, tau=tau, lam=lam, wrenches=wrenches, left=atts[0][0].name, right=atts[-1][0].name,
        constraint_residual=float(np.max(np.abs(phi), initial=0.0)),
        acceleration_residual=float(np.max(np.abs(a), initial=0.0)),
        lam_mismatch=float(np.max(np.abs(lam_kkt - lam), initial=0.0)),
        beam_residual=rnorm, iterations=it, metrics=metrics,
        holders=tuple(a.name for a, _ in atts))
