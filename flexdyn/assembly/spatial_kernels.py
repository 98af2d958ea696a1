"""Compiled constrained dynamics of a spatial assembly (:mod:`flexdyn.assembly.spatial`): the
stacked terms of every body, the weld residuals and Jacobians, the KKT solve, the projection
onto the constraint manifold, and fixed-step RK4 runs with joint-space PD laws.

Equations (those of :mod:`flexdyn.assembly.spatial`; Featherstone 2008 ch. 8, Bauchau 2011
ch. 12): with M (nv, nv) block diagonal, h the bias forces, phi the weld residuals
(p1 - p2, log3(R1 (R2 R_off)^T)), A = J1 - J2 and Adot v = Jdot1 v - Jdot2 v,

    [[M, -A^T], [A, 0]] (a; lam) = (tau - h; -Adot v),

solved by the Schur complement (Cholesky of each body's block of M, then of A M^-1 A^T;
non-redundant welds), else densely by LU (``dgesv``, as the numpy reference). Projection
after a step: Gauss-Newton steps dq = -A^+ phi on each body's manifold (A^T (A A^T)^-1 phi
for A of full row rank, else ``dgelsd`` as ``numpy.linalg.lstsq``) until max |phi| < tol,
then v <- v - M^-1 A^T (A M^-1 A^T)^-1 A v (pseudo-inverse when singular). Arms come from
the serial-chain kernel (:data:`flexdyn.rigid.chain.KERNELS`), beams from
:func:`flexdyn.beam.spatial_kernels.evaluate`.

The joint-space PD law of :class:`flexdyn.control.joint_pd.JointPD` (Spong, Hutchinson &
Vidyasagar, *Robot Modeling and Control*, ch. 8), tau = Kp (q_c + a sin(2 pi f t) - q) - Kd qd
+ G(q), is evaluated at every RK4 stage with G(q) from the same chain evaluation; the RK4 step
and the retraction are those of :func:`flexdyn.sim.integrators.rk4_step` and
:meth:`flexdyn.assembly.spatial.AssemblySystem3D.retract`. The numpy code of
:mod:`flexdyn.assembly.spatial` (path ``"reference"``) is the REFERENCE
(tests/test_spatial_compiled.py).

Packed arguments: :class:`ArmSlot` / :class:`BeamSlot` (constants and outputs of one body),
tuples of them (padded with one empty slot when an assembly has no arm or no beam),
:class:`Layout` (where each body and weld sits), :class:`AssemblyWork` (outputs) and
:class:`JointLaws`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from flexdyn.beam.floating_kernels import least_norm, velocity_projection
from flexdyn.beam.spatial_invariants import SpatialInvariants
from flexdyn.beam.spatial_kernels import Beam3DSpec, Beam3DWork, beam3d_scratch, quaternion_rotation
from flexdyn.beam.spatial_kernels import evaluate as beam_evaluate
from flexdyn.jit import njit
from flexdyn.rigid.chain import KERNELS, WHAT, ChainSpec, ChainWork

__all__ = ["ArmSlot", "BeamSlot", "Layout", "AssemblyWork", "JointLaws", "ARM", "BEAM",
           "terms", "constrained", "project", "integrate_q", "rk4_steps", "record",
           "empty_arm_slot", "empty_beam_slot", "assembly_work", "EntryPoint"]

ARM = 0
BEAM = 1
_chain_evaluate = KERNELS["evaluate"]
_ARM_DYN = WHAT["all"] & ~WHAT["energy"]  # the loop needs no energies
_ARM_POS = WHAT["mass_matrix"] | WHAT["jacobian"]
_ARM_ENERGY = WHAT["energy"]
_BEAM_DYN = 15  # MASS | BIAS | POINTS | POINT_BIAS of flexdyn.beam.spatial_kernels
_BEAM_POS = 5  # MASS | POINTS


class ArmSlot(NamedTuple):
    """An arm: its chain constants (frames = its weld points, in order) and work arrays."""

    spec: ChainSpec
    work: ChainWork


class BeamSlot(NamedTuple):
    """A spatial beam: its kernel constants (points = its weld points) and work arrays."""

    spec: Beam3DSpec
    work: Beam3DWork


class Layout(NamedTuple):
    """Where the bodies and welds sit (int64 / float64 arrays, read-only).

    Attributes
    ----------
    bodies : int64 (nb, 6)
        Per body: kind (:data:`ARM`, :data:`BEAM`), slot index in its tuple, q offset,
        v offset, nq, nv.
    welds : int64 (nw, 5)
        Per weld: body 1, point index on body 1, body 2, point index on body 2, rows (6 weld,
        3 pin).
    rotation : float64 (nw, 3, 3)
        R_off of each weld (R1 = R2 R_off when closed).
    damping : float64 (nv,)
        Joint viscous damping of the arms (zero on beam coordinates), N m s/rad.
    """

    bodies: np.ndarray
    welds: np.ndarray
    rotation: np.ndarray
    damping: np.ndarray


class AssemblyWork(NamedTuple):
    """Outputs and scratch of the assembly kernels (overwritten by every call)."""

    M: np.ndarray  # (nv, nv)
    h: np.ndarray  # (nv,)
    phi: np.ndarray  # (nc,)
    A: np.ndarray  # (nc, nv)
    ad: np.ndarray  # (nc,)
    K: np.ndarray  # (nv + nc, nv + nc)
    rhs: np.ndarray  # (nv + nc,)
    tau: np.ndarray  # (nv,)
    sol: np.ndarray  # (nv + nc,) accelerations then multipliers
    # scratch of the KKT solve, the weld residuals and the retraction (no allocation per call)
    f: np.ndarray  # (nv,)
    col: np.ndarray  # (nv,)
    lam: np.ndarray  # (nc,)
    S: np.ndarray  # (nc, nc)
    C: np.ndarray  # (nc, nc)
    rv: np.ndarray  # (3,)
    m3: np.ndarray  # (4, 3, 3)
    # copied out of the bodies' work arrays by the body loop (the weld and law code reads
    # these instead of looking the bodies up again)
    wpose: np.ndarray  # (nw, 2, 4, 4) placements of the two sides of each weld
    g: np.ndarray  # (nv,) the arms' gravity torques G(q) (zero on beam coordinates)
    scal: np.ndarray  # (3,) kinetic energy [J], potential energy [J], dissipation power [W]
    rec: np.ndarray  # (nv + nc + 4,) output sample: tau, lam, T, V, max |phi| lin, rot


class JointLaws(NamedTuple):
    """Joint-space PD laws over the assembly's velocity indices (zero where no law acts).

    Attributes
    ----------
    kp, kd : (nv,)
        Gains, N m/rad and N m s/rad.
    center, amplitude, frequency : (nv,)
        q_c [rad], a [rad], f [Hz] of the reference q_c + a sin(2 pi f t).
    gravity : (nv,)
        1.0 where the law adds the arm's gravity torque G(q), else 0.0.
    qindex : int64 (nv,)
        The configuration index of each velocity index (arms: nq = nv), -1 where no law acts.
    """

    kp: np.ndarray
    kd: np.ndarray
    center: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    gravity: np.ndarray
    qindex: np.ndarray


class EntryPoint:
    """A kernel called through the entry point of its one compiled version (the packed
    arguments keep their types for an assembly; numba's dispatcher would re-type the nested
    namedtuples at every call)."""

    __slots__ = ("dispatcher", "entry")

    def __init__(self, dispatcher: object) -> None:
        self.dispatcher = dispatcher
        self.entry = None

    def __call__(self, *args: object) -> object:
        if self.entry is None:
            out = self.dispatcher(*args)  # compiles or loads from the cache
            sig = tuple(numba.typeof(a) for a in args)
            try:
                self.entry = self.dispatcher.overloads[sig].entry_point
            except (AttributeError, KeyError):
                self.entry = self.dispatcher
            return out
        return self.entry(*args)


def _ro(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    out = np.ascontiguousarray(np.array(a, dtype=dtype))
    out.setflags(write=False)
    return out


def empty_arm_slot() -> ArmSlot:
    """A slot with no joints and no frames (pads an assembly without arms)."""
    i0 = np.zeros((0, 4), dtype=np.int64)
    spec = ChainSpec(joints=_ro(i0, np.int64), axis=_ro(np.zeros((0, 3))),
                     placement=_ro(np.zeros((0, 4, 4))), mass=_ro(np.zeros(0)),
                     lever=_ro(np.zeros((0, 3))), inertia=_ro(np.zeros((0, 3, 3))),
                     frame_parent=_ro(np.zeros(0), np.int64),
                     frame_placement=_ro(np.zeros((0, 4, 4))),
                     frame_ids=_ro(np.zeros(0), np.int64), gravity=_ro(np.zeros(3)),
                     damping=_ro(np.zeros(0)), armature=_ro(np.zeros(0)))
    work = ChainWork(oMi=np.zeros((0, 4, 4)), oMf=np.zeros((0, 4, 4)), M=np.zeros((0, 0)),
                     nle=np.zeros(0), g=np.zeros(0), J=np.zeros((0, 6, 0)),
                     Jdv=np.zeros((0, 6)), energy=np.zeros(2), body=np.zeros((0, 4, 6)),
                     composite=np.zeros((0, 10)))
    return ArmSlot(spec, work)


def empty_beam_slot() -> BeamSlot:
    """A slot with no modes and no points (pads an assembly without beams)."""
    inv = SpatialInvariants(scalars=_ro(np.zeros(3)), modal_moment=_ro(np.zeros((3, 0))),
                            axial_modal=_ro(np.zeros((3, 0))),
                            modal_mass=_ro(np.zeros((3, 3, 0, 0))),
                            fs_mass=_ro(np.zeros((0, 0))), fs_axial=_ro(np.zeros((0, 0))),
                            fs_modal=_ro(np.zeros((3, 0, 0, 0))),
                            fs_fs=_ro(np.zeros((0, 0, 0, 0))))
    spec = Beam3DSpec(inv=inv, C=_ro(np.zeros((6, 6))), K=_ro(np.zeros((0, 0))),
                      D=_ro(np.zeros((0, 0))), gravity=_ro(np.zeros(3)), rotor=_ro(np.zeros(1)),
                      tip_inertia=_ro(np.zeros((3, 3))), tip_psi=_ro(np.zeros((3, 0))),
                      pa=_ro(np.zeros(0)), pS=_ro(np.zeros((0, 0, 0))),
                      pphi=_ro(np.zeros((0, 2, 0))), ppsi=_ro(np.zeros((0, 3, 0))))
    work = Beam3DWork(M=np.zeros((6, 6)), b=np.zeros(6), oMp=np.zeros((0, 4, 4)),
                      J=np.zeros((0, 6, 6)), Jdv=np.zeros((0, 6)), R=np.zeros((3, 3)),
                      scratch=beam3d_scratch(0))
    return BeamSlot(spec, work)


def assembly_work(nv: int, nc: int, nw: int = 0) -> AssemblyWork:
    """Zeroed outputs for an assembly of nv velocities, nc constraint rows and nw welds."""
    return AssemblyWork(M=np.zeros((nv, nv)), h=np.zeros(nv), phi=np.zeros(nc),
                        A=np.zeros((nc, nv)), ad=np.zeros(nc), K=np.zeros((nv + nc, nv + nc)),
                        rhs=np.zeros(nv + nc), tau=np.zeros(nv), sol=np.zeros(nv + nc),
                        f=np.zeros(nv), col=np.zeros(nv), lam=np.zeros(nc),
                        S=np.zeros((nc, nc)), C=np.zeros((nc, nc)), rv=np.zeros(3),
                        m3=np.zeros((4, 3, 3)), wpose=np.zeros((nw, 2, 4, 4)),
                        g=np.zeros(nv), scal=np.zeros(3), rec=np.zeros(nv + nc + 4))


# --------------------------------------------------------------------------------------------
# rotations
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _log3(R, out):
    """Rotation vector of R (3, 3) (``pin.log3``): angle in [0, pi], axis from the
    antisymmetric part, from the symmetric part near pi."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = 0.5 * (tr - 1.0)
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    x = 0.5 * (R[2, 1] - R[1, 2])
    y = 0.5 * (R[0, 2] - R[2, 0])
    z = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(x * x + y * y + z * z)
    theta = math.atan2(s, c)
    if theta < 1e-4:
        t2 = theta * theta
        f = 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0
        out[0] = f * x
        out[1] = f * y
        out[2] = f * z
        return
    if theta < math.pi - 1e-3:
        f = theta / s
        out[0] = f * x
        out[1] = f * y
        out[2] = f * z
        return
    # near pi: R = c 1 + (1 - c) u u^T + s [u]x
    k = 0
    if R[1, 1] > R[0, 0]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    u = np.zeros(3)
    uk = math.sqrt(max((R[k, k] - c) / (1.0 - c), 0.0))
    sk = (x, y, z)[k]
    if sk < 0.0:
        uk = -uk
    u[k] = uk
    for j in range(3):
        if j != k:
            u[j] = 0.5 * (R[k, j] + R[j, k]) / ((1.0 - c) * uk)
    nrm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    for j in range(3):
        out[j] = theta * u[j] / nrm


@njit(nogil=True)
def _exp3(w, R):
    """Rotation matrix of the rotation vector w (``pin.exp3``, Rodrigues)."""
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    t = math.sqrt(t2)
    if t2 > 1e-8:
        ct = math.cos(t)
        a = math.sin(t) / t
        b = (1.0 - ct) / t2
    else:
        ct = 1.0 - 0.5 * t2
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    R[0, 0] = ct + b * w[0] * w[0]
    R[1, 1] = ct + b * w[1] * w[1]
    R[2, 2] = ct + b * w[2] * w[2]
    R[0, 1] = b * w[0] * w[1] - a * w[2]
    R[1, 0] = b * w[0] * w[1] + a * w[2]
    R[0, 2] = b * w[0] * w[2] + a * w[1]
    R[2, 0] = b * w[0] * w[2] - a * w[1]
    R[1, 2] = b * w[1] * w[2] - a * w[0]
    R[2, 1] = b * w[1] * w[2] + a * w[0]


@njit(nogil=True)
def _quaternion_of(R, out):
    """Unit quaternion (x, y, z, w) of R into out[0:4] (Eigen's conversion, then
    normalised)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        x = (R[2, 1] - R[1, 2]) * t
        y = (R[0, 2] - R[2, 0]) * t
        z = (R[1, 0] - R[0, 1]) * t
    else:
        i = 0
        if R[1, 1] > R[0, 0]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j = (i + 1) % 3
        k = (j + 1) % 3
        t = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        qv = np.zeros(3)
        qv[i] = 0.5 * t
        t = 0.5 / t
        w = (R[k, j] - R[j, k]) * t
        qv[j] = (R[j, i] + R[i, j]) * t
        qv[k] = (R[k, i] + R[i, k]) * t
        x, y, z = qv[0], qv[1], qv[2]
    n = math.sqrt(x * x + y * y + z * z + w * w)
    out[0] = x / n
    out[1] = y / n
    out[2] = z / n
    out[3] = w / n


@njit(nogil=True)
def _mm3(A, B, out):
    """out = A[:3, :3] @ B[:3, :3] by loops."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(nogil=True)
def integrate_q(q, dv, lay, out):
    """q (+) dv body by body into out (nq,): arms q + dv; beams p + dp, R exp3(domega)
    (quaternion renormalised), eta + deta."""
    _integrate_q(q, dv, lay, out, np.zeros((3, 3, 3)))


@njit(nogil=True)
def _integrate_q(q, dv, lay, out, m3):
    """:func:`integrate_q` with the work matrices m3 (>= 3, 3, 3)."""
    R = m3[0]
    E = m3[1]
    RE = m3[2]
    for i in range(lay.bodies.shape[0]):
        kind = lay.bodies[i, 0]
        qo = lay.bodies[i, 2]
        vo = lay.bodies[i, 3]
        nq = lay.bodies[i, 4]
        nv = lay.bodies[i, 5]
        if kind == ARM:
            for j in range(nq):
                out[qo + j] = q[qo + j] + dv[vo + j]
        else:
            for j in range(3):
                out[qo + j] = q[qo + j] + dv[vo + j]
            quaternion_rotation(q[qo + 3], q[qo + 4], q[qo + 5], q[qo + 6], R)
            _exp3(dv[vo + 3:vo + 6], E)
            _mm3(R, E, RE)
            _quaternion_of(RE, out[qo + 3:qo + 7])
            for j in range(nv - 6):
                out[qo + 7 + j] = q[qo + 7 + j] + dv[vo + 6 + j]


# --------------------------------------------------------------------------------------------
# terms
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _weld_rows(lay, out, i, P, J, a, dyn):
    """The weld sides on body i (first velocity index vo, nv_i velocities): its point
    placements P[k] into out.wpose, +J[k] (body 1) or -J[k] (body 2) into the weld's rows of
    out.A, and (with ``dyn``) +-Jdot v into out.ad (A and ad zeroed by the caller)."""
    vo = lay.bodies[i, 3]
    nb = lay.bodies[i, 5]
    row = 0
    for j in range(lay.welds.shape[0]):
        nr = lay.welds[j, 4]
        for side in range(2):
            if lay.welds[j, 2 * side] != i:
                continue
            k = lay.welds[j, 2 * side + 1]
            sgn = 1.0 if side == 0 else -1.0
            for r in range(4):
                for c in range(4):
                    out.wpose[j, side, r, c] = P[k, r, c]
            for r in range(nr):
                for c in range(nb):
                    out.A[row + r, vo + c] += sgn * J[k, r, c]
                if dyn:
                    out.ad[row + r] += sgn * a[k, r]
        row += nr


@njit(nogil=True)
def _assemble(q, v, arms, beams, lay, out, dyn, energy):
    """M, h (with ``dyn``; M only otherwise), phi, A and (with ``dyn``) Adot v, G(q) and the
    dissipation power into out; with ``energy`` also the kinetic and potential energies
    (out.scal). Each body's tuple slot is read once: its weld points are copied out in the
    body loop (:func:`_weld_rows`)."""
    M = out.M
    M[:, :] = 0.0
    out.A[:, :] = 0.0
    out.ad[:] = 0.0
    if dyn:
        out.h[:] = 0.0
    out.g[:] = 0.0
    ke = 0.0
    pe = 0.0
    pd = 0.0
    for i in range(lay.bodies.shape[0]):
        kind = lay.bodies[i, 0]
        slot = lay.bodies[i, 1]
        qo = lay.bodies[i, 2]
        vo = lay.bodies[i, 3]
        nq = lay.bodies[i, 4]
        nv = lay.bodies[i, 5]
        if kind == ARM:
            a = arms[slot]
            what = _ARM_DYN if dyn else _ARM_POS
            if energy:
                what |= _ARM_ENERGY
            _chain_evaluate(a.spec, a.work, q[qo:qo + nq], v[vo:vo + nv], what)
            Mb = a.work.M
            for r in range(nv):
                for c in range(nv):
                    M[vo + r, vo + c] = Mb[r, c]
                if dyn:
                    out.h[vo + r] = a.work.nle[r] + lay.damping[vo + r] * v[vo + r]
                    out.g[vo + r] = a.work.g[r]
                    pd += v[vo + r] * (lay.damping[vo + r] * v[vo + r])
            if energy:
                ke += a.work.energy[0]
                pe += a.work.energy[1]
            _weld_rows(lay, out, i, a.work.oMf, a.work.J, a.work.Jdv, dyn)
        else:
            bm = beams[slot]
            beam_evaluate(bm.spec, bm.work, q[qo:qo + nq], v[vo:vo + nv],
                          _BEAM_DYN if dyn else _BEAM_POS)
            Mb = bm.work.M
            for r in range(nv):
                for c in range(nv):
                    M[vo + r, vo + c] = Mb[r, c]
                if dyn:
                    out.h[vo + r] = bm.work.b[r]
            if dyn:
                pd += _beam_dissipation(bm.spec.D, v[vo + 6:vo + nv])
            if energy:
                ke += _quadratic(Mb, v[vo:vo + nv])
                pe += _beam_potential(bm.spec, bm.work.R, q[qo:qo + nq])
            _weld_rows(lay, out, i, bm.work.oMp, bm.work.J, bm.work.Jdv, dyn)
    out.scal[0] = ke
    out.scal[1] = pe
    out.scal[2] = pd
    Rt = out.m3[0]
    R2o = out.m3[1]
    rv = out.rv
    row = 0
    for j in range(lay.welds.shape[0]):
        nr = lay.welds[j, 4]
        P1 = out.wpose[j, 0]
        P2 = out.wpose[j, 1]
        for k in range(3):
            out.phi[row + k] = P1[k, 3] - P2[k, 3]
        if nr == 6:
            Ro = lay.rotation[j]
            # R1 (R2 R_off)^T = R1 R_off^T R2^T
            _mm3(P2, Ro, R2o)
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for m in range(3):
                        acc += P1[r, m] * R2o[c, m]
                    Rt[r, c] = acc
            _log3(Rt, rv)
            for k in range(3):
                out.phi[row + 3 + k] = rv[k]
        row += nr


@njit(nogil=True)
def _quadratic(M, v):
    """v^T M v / 2."""
    acc = 0.0
    for r in range(v.shape[0]):
        s = 0.0
        for c in range(v.shape[0]):
            s += M[r, c] * v[c]
        acc += v[r] * s
    return 0.5 * acc


@njit(nogil=True)
def _beam_dissipation(D, etad):
    """etad^T D etad [W]."""
    return 2.0 * _quadratic(D, etad)


@njit(nogil=True)
def _beam_potential(spec, R, q):
    """V = -g . (m p + R c) + eta^T K eta / 2 [J] of a beam (c = sum m r, F axes:
    :func:`flexdyn.beam.spatial_invariants.first_moment`), R the frame rotation at q."""
    iv = spec.inv
    n = spec.K.shape[0]
    eta = q[7:]
    ese = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += iv.fs_mass[i, j] * eta[j]
        ese += eta[i] * acc
    pe = 0.0
    for a in range(3):
        c = 0.0
        for i in range(n):
            c += iv.modal_moment[a, i] * eta[i]
        if a == 0:
            c += iv.scalars[1] - 0.5 * ese
        for b in range(3):
            pe -= spec.gravity[b] * R[b, a] * c
    for b in range(3):
        pe -= spec.gravity[b] * iv.scalars[0] * q[b]
    return pe + _quadratic(spec.K, eta)


@njit(nogil=True)
def _block_cholesky(M, lay, L):
    """Cholesky factors of the diagonal blocks of M (one per body) into L (lower triangles of
    the blocks, zero elsewhere); False when a block is not positive definite."""
    L[:, :] = 0.0
    for b in range(lay.bodies.shape[0]):
        o = lay.bodies[b, 3]
        nb = lay.bodies[b, 5]
        for j in range(nb):
            d = M[o + j, o + j]
            for k in range(j):
                d -= L[o + j, o + k] * L[o + j, o + k]
            if not d > 0.0:
                return False
            d = math.sqrt(d)
            L[o + j, o + j] = d
            for i in range(j + 1, nb):
                s = M[o + i, o + j]
                for k in range(j):
                    s -= L[o + i, o + k] * L[o + j, o + k]
                L[o + i, o + j] = s / d
    return True


@njit(nogil=True)
def _block_solve(L, lay, x):
    """x <- M^-1 x in place with the block factors L of :func:`_block_cholesky`."""
    for b in range(lay.bodies.shape[0]):
        o = lay.bodies[b, 3]
        nb = lay.bodies[b, 5]
        for i in range(nb):
            s = x[o + i]
            for k in range(i):
                s -= L[o + i, o + k] * x[o + k]
            x[o + i] = s / L[o + i, o + i]
        for i in range(nb - 1, -1, -1):
            s = x[o + i]
            for k in range(i + 1, nb):
                s -= L[o + k, o + i] * x[o + k]
            x[o + i] = s / L[o + i, o + i]


@njit(nogil=True)
def _cholesky_solve(S, x, C):
    """x <- S^-1 x for a small symmetric S by Cholesky (the factor into C, same shape, lower
    triangle); False (x unchanged) when S is not numerically positive definite (pivot below
    1e-12 of the largest diagonal)."""
    n = S.shape[0]
    big = 0.0
    for i in range(n):
        big = max(big, S[i, i])
    for j in range(n):
        d = S[j, j]
        for k in range(j):
            d -= C[j, k] * C[j, k]
        if not d > 1e-12 * big:
            return False
        d = math.sqrt(d)
        C[j, j] = d
        for i in range(j + 1, n):
            s = S[i, j]
            for k in range(j):
                s -= C[i, k] * C[j, k]
            C[i, j] = s / d
    for i in range(n):
        s = x[i]
        for k in range(i):
            s -= C[i, k] * x[k]
        x[i] = s / C[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= C[k, i] * x[k]
        x[i] = s / C[i, i]
    return True


@njit(nogil=True)
def _weld_bodies(lay, j):
    """(body 1, body 2) of weld j, body 2 = -1 when both sides are on one body."""
    b1 = lay.welds[j, 0]
    b2 = lay.welds[j, 2]
    return b1, (-1 if b2 == b1 else b2)


@njit(nogil=True)
def _schur(out, lay):
    """With the block factors of M in out.K[:n, :n]: Y = M^-1 A^T into out.K[:n, n:] and
    S = A Y into out.K[n:, n:]. A row of weld j is zero outside the blocks of its two
    bodies, so each column of Y is solved on those blocks only and S sums over them."""
    n = out.M.shape[0]
    nc = out.A.shape[0]
    K = out.K
    L = K[:n, :n]
    A = out.A
    for i in range(n):
        for r in range(nc):
            K[i, n + r] = 0.0
    row = 0
    for j in range(lay.welds.shape[0]):
        nr = lay.welds[j, 4]
        bs = _weld_bodies(lay, j)
        for b in bs:
            if b < 0:
                continue
            o = lay.bodies[b, 3]
            nb = lay.bodies[b, 5]
            for r in range(row, row + nr):
                # forward then back substitution on the block: K[o:o+nb, n+r] = M_b^-1 A_rb^T
                for i in range(nb):
                    acc = A[r, o + i]
                    for k in range(i):
                        acc -= L[o + i, o + k] * K[o + k, n + r]
                    K[o + i, n + r] = acc / L[o + i, o + i]
                for i in range(nb - 1, -1, -1):
                    acc = K[o + i, n + r]
                    for k in range(i + 1, nb):
                        acc -= L[o + k, o + i] * K[o + k, n + r]
                    K[o + i, n + r] = acc / L[o + i, o + i]
        row += nr
    row = 0
    for j in range(lay.welds.shape[0]):
        nr = lay.welds[j, 4]
        bs = _weld_bodies(lay, j)
        for r in range(row, row + nr):
            for c in range(nc):
                acc = 0.0
                for b in bs:
                    if b < 0:
                        continue
                    o = lay.bodies[b, 3]
                    for i in range(o, o + lay.bodies[b, 5]):
                        acc += A[r, i] * K[i, n + c]
                K[n + r, n + c] = acc
        row += nr


@njit(nogil=True)
def _kkt_schur(out, lay):
    """The KKT solution by the Schur complement (block-diagonal M): a = f + Y lam with
    f = M^-1 (tau - h), Y = M^-1 A^T, (A Y) lam = -Adot v - A f; False when M or A Y is not
    positive definite (the caller falls back to the dense solve)."""
    n = out.M.shape[0]
    nc = out.A.shape[0]
    K = out.K
    if not _block_cholesky(out.M, lay, K[:n, :n]):
        return False
    _schur(out, lay)
    f = out.f
    for i in range(n):
        f[i] = out.tau[i] - out.h[i]
    _block_solve(K[:n, :n], lay, f)
    lam = out.lam
    for r in range(nc):
        acc = -out.ad[r]
        for i in range(n):
            acc -= out.A[r, i] * f[i]
        lam[r] = acc
    S = out.S
    for r in range(nc):
        for c in range(nc):
            S[r, c] = K[n + r, n + c]
    if nc > 0 and not _cholesky_solve(S, lam, out.C):
        return False
    for i in range(n):
        acc = f[i]
        for r in range(nc):
            acc += K[i, n + r] * lam[r]
        out.sol[i] = acc
    for r in range(nc):
        out.sol[n + r] = lam[r]
    return True


@njit(nogil=True)
def _kkt(out, lay):
    """Solve the KKT system with out.M, out.h, out.A, out.ad and out.tau into out.sol: the
    Schur complement when M and A M^-1 A^T are positive definite (non-redundant welds), else
    the dense KKT matrix by LU (``dgesv``)."""
    if _kkt_schur(out, lay):
        return
    n = out.M.shape[0]
    nc = out.A.shape[0]
    K = out.K
    for i in range(n):
        for j in range(n):
            K[i, j] = out.M[i, j]
        out.rhs[i] = out.tau[i] - out.h[i]
    for r in range(nc):
        for j in range(n):
            K[n + r, j] = out.A[r, j]
            K[j, n + r] = -out.A[r, j]
        for c in range(nc):
            K[n + r, n + c] = 0.0
        out.rhs[n + r] = -out.ad[r]
    out.sol[:] = np.linalg.solve(K, out.rhs)


@njit(nogil=True)
def terms(q, v, arms, beams, lay, out, dyn):
    """Fill out (M, h, phi, A, Adot v; M, phi, A only when ``dyn`` is False)."""
    _assemble(q, v, arms, beams, lay, out, dyn, False)


@njit(nogil=True)
def constrained(q, v, arms, beams, lay, out):
    """Terms and the KKT solve with the torques already in out.tau: out.sol = (a; lam)."""
    _assemble(q, v, arms, beams, lay, out, True, False)
    _kkt(out, lay)


@njit(nogil=True)
def project(q, v, arms, beams, lay, out, tol, max_iter):
    """(q, v) projected onto phi(q) = 0 and A(q) v = 0 (module docstring); returns the
    projected copies, or the inputs themselves when both residuals are below tol (the
    velocity residual relative to max(1, max |v|))."""
    _assemble(q, v, arms, beams, lay, out, False, False)
    scale = 1.0
    for x in v:
        if abs(x) > scale:
            scale = abs(x)
    ok = np.max(np.abs(out.phi)) < tol if out.phi.size else True
    if ok:
        for r in range(out.A.shape[0]):
            acc = 0.0
            for c in range(v.shape[0]):
                acc += out.A[r, c] * v[c]
            if not abs(acc) < tol * scale:
                ok = False
    if ok:
        return q, v
    q = q.copy()
    qn = np.empty_like(q)
    for _ in range(max_iter):
        if np.max(np.abs(out.phi)) < tol:
            break
        dq = -_min_norm(out.A, out.phi)
        integrate_q(q, dq, lay, qn)
        q[:] = qn
        _assemble(q, v, arms, beams, lay, out, False, False)
    n = out.M.shape[0]
    nc = out.A.shape[0]
    if _block_cholesky(out.M, lay, out.K[:n, :n]):
        _schur(out, lay)
        x = out.A @ v if nc > 0 else np.zeros(0)
        if nc == 0 or _cholesky_solve(out.K[n:, n:].copy(), x, np.zeros((nc, nc))):
            vn = v.copy()
            for i in range(n):
                acc = 0.0
                for r in range(nc):
                    acc += out.K[i, n + r] * x[r]
                vn[i] -= acc
            return q, vn
    return q, velocity_projection(out.M, out.A, v)


@njit(nogil=True)
def _min_norm(A, b):
    """Least-norm solution A^T (A A^T)^-1 b of A x = b for A of full row rank, else the
    least-squares least-norm solution (``dgelsd``)."""
    nc = A.shape[0]
    n = A.shape[1]
    G = np.zeros((nc, nc))
    for r in range(nc):
        for c in range(r, nc):
            acc = 0.0
            for i in range(n):
                acc += A[r, i] * A[c, i]
            G[r, c] = acc
            G[c, r] = acc
    y = b.copy()
    if not _cholesky_solve(G, y, np.zeros((nc, nc))):
        return least_norm(A, b)
    x = np.zeros(n)
    for r in range(nc):
        for i in range(n):
            x[i] += A[r, i] * y[r]
    return x


@njit(nogil=True)
def _law(t, q, v, lay, laws, out):
    """out.tau = Kp (q_c + a sin(2 pi f t) - q) - Kd v (+ G(q)) on the law indices, zero
    elsewhere (out.g must hold the arms' G at q)."""
    tau = out.tau
    tau[:] = 0.0
    for c in range(v.shape[0]):
        iq = laws.qindex[c]
        if iq < 0:
            continue
        ref = laws.center[c] + laws.amplitude[c] * math.sin(
            2.0 * math.pi * laws.frequency[c] * t)
        u = laws.kp[c] * (ref - q[iq]) - laws.kd[c] * v[c]
        if laws.gravity[c] != 0.0:
            u += out.g[c]
        tau[c] = u


@njit(nogil=True)
def _rhs(t, x, nq, nv, arms, beams, lay, laws, out, dx):
    """dx = (v, a, tau . v, P_diss) of the state x = (q, v, W_in, W_diss)."""
    q = x[:nq]
    v = x[nq:nq + nv]
    _assemble(q, v, arms, beams, lay, out, True, False)
    _law(t, q, v, lay, laws, out)
    _kkt(out, lay)
    pw = 0.0
    for i in range(nv):
        dx[i] = v[i]
        dx[nv + i] = out.sol[i]
        pw += out.tau[i] * v[i]
    dx[2 * nv] = pw
    dx[2 * nv + 1] = out.scal[2]


@njit(nogil=True)
def _record(t, x, nq, nv, arms, beams, lay, laws, out):
    """The output sample of the state x into out.rec: tau (nv,), lam (nc,), kinetic and
    potential energy [J], the largest weld residuals (positions [m], rotations [rad]), as
    :meth:`flexdyn.assembly.spatial.AssemblySystem3D.outputs`."""
    q = x[:nq]
    v = x[nq:nq + nv]
    _assemble(q, v, arms, beams, lay, out, True, True)
    _law(t, q, v, lay, laws, out)
    _kkt(out, lay)
    nc = out.A.shape[0]
    rec = out.rec
    for i in range(nv):
        rec[i] = out.tau[i]
    for r in range(nc):
        rec[nv + r] = out.sol[nv + r]
    rec[nv + nc] = out.scal[0]
    rec[nv + nc + 1] = out.scal[1]
    lin = 0.0
    rot = 0.0
    row = 0
    for j in range(lay.welds.shape[0]):
        nr = lay.welds[j, 4]
        for k in range(nr):
            e = abs(out.phi[row + k])
            if k < 3:
                lin = max(lin, e)
            else:
                rot = max(rot, e)
        row += nr
    rec[nv + nc + 2] = lin
    rec[nv + nc + 3] = rot


@njit(nogil=True)
def record(t, x, arms, beams, lay, laws, out):
    """:func:`_record` of the state x = (q, v, W_in, W_diss) at time t into out.rec."""
    nv = out.M.shape[0]
    nq = x.shape[0] - nv - 2
    _record(t, x, nq, nv, arms, beams, lay, laws, out)


@njit(nogil=True)
def _retract(x, dx, nq, nv, lay, out, m3):
    _integrate_q(x[:nq], dx[:nv], lay, out[:nq], m3)
    for i in range(nq, x.shape[0]):
        out[i] = x[i] + dx[i - nq + nv]


@njit(nogil=True)
def rk4_steps(x, clock, k0, m, arms, beams, lay, laws, out, proj):
    """m RK4 steps from step index k0 of the state x = (q, v, W_in, W_diss) under the joint
    laws, each followed by the projection when ``proj``; ``clock`` = (t0, h, t_end, nq, nv,
    tol, max_iter[, project at the end, record, record time]): step j starts at t0 + j h and
    lasts min(h, t_end - t); with clock[7] nonzero the final state is projected, with
    clock[8] nonzero its output sample at time clock[9] is written to out.rec
    (:func:`_record`). Returns the new state (non-finite values are left for the caller to
    detect)."""
    t0 = clock[0]
    h = clock[1]
    t_end = clock[2]
    nq = int(clock[3])
    nv = int(clock[4])
    tol = clock[5]
    max_iter = int(clock[6])
    n = x.shape[0]
    nt = 2 * nv + 2
    k1 = np.empty(nt)
    k2 = np.empty(nt)
    k3 = np.empty(nt)
    k4 = np.empty(nt)
    dx = np.empty(nt)
    xs = np.empty(n)
    x = x.copy()
    for j in range(k0, k0 + m):
        t = t0 + j * h if j > 0 else t0
        hk = min(h, t_end - t)
        _rhs(t, x, nq, nv, arms, beams, lay, laws, out, k1)
        for i in range(nt):
            dx[i] = 0.5 * hk * k1[i]
        _retract(x, dx, nq, nv, lay, xs, out.m3)
        _rhs(t + 0.5 * hk, xs, nq, nv, arms, beams, lay, laws, out, k2)
        for i in range(nt):
            dx[i] = 0.5 * hk * k2[i]
        _retract(x, dx, nq, nv, lay, xs, out.m3)
        _rhs(t + 0.5 * hk, xs, nq, nv, arms, beams, lay, laws, out, k3)
        for i in range(nt):
            dx[i] = hk * k3[i]
        _retract(x, dx, nq, nv, lay, xs, out.m3)
        _rhs(t + hk, xs, nq, nv, arms, beams, lay, laws, out, k4)
        for i in range(nt):
            dx[i] = (hk / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        _retract(x, dx, nq, nv, lay, xs, out.m3)
        x[:] = xs
        if proj:
            qp, vp = project(x[:nq], x[nq:nq + nv], arms, beams, lay, out, tol, max_iter)
            x[:nq] = qp
            x[nq:nq + nv] = vp
        if not np.isfinite(x).all():
            return x
    if clock.shape[0] > 7 and clock[7] != 0.0:  # project the state at the end of the run
        qp, vp = project(x[:nq], x[nq:nq + nv], arms, beams, lay, out, tol, max_iter)
        x[:nq] = qp
        x[nq:nq + nv] = vp
    if clock.shape[0] > 9 and clock[8] != 0.0 and np.isfinite(x).all():
        _record(clock[9], x, nq, nv, arms, beams, lay, laws, out)
    return x
