"""Spatial assemblies: arms (any Pinocchio arm), spatial floating-frame beams
(:class:`flexdyn.beam.floating.FloatingBeam3D`) joined by welds (full pose, 6 rows) or pins
(position, 3 rows), in 3-D.

The same constrained dynamics as :mod:`flexdyn.assembly.planar` (KKT with the
acceleration-level constraint, projection after each step), with configuration and velocity of
different sizes (a beam's frame orientation is a quaternion; its velocity uses the frame's
angular velocity), so configurations move by each body's ``integrate``.

Weld between point 1 (an arm frame, pose M1 = (R1, p1)) and point 2 (a beam station, pose
M2 = (R2, p2)) with a fixed relative rotation R_off (R1 = R2 R_off when closed; positions
coincide): residual phi = (p1 - p2, log3(R1 (R2 R_off)^T)) [m, rad] in world axes; its rate at
closure is (v1 - v2, w1 - w2), so the rows of A are J1 - J2 with LOCAL_WORLD_ALIGNED point
Jacobians (linear rows first), and Adot v = a1 - a2 from the classical accelerations. Body 1
receives J1^T lam, body 2 -J2^T lam: the wrench (force, moment, world axes) of the arm (body 1)
on the beam (body 2) is -lam. Source: Featherstone 2008 ch. 8; Bauchau 2011 ch. 12.

Paths: ``"compiled"`` (the default, :data:`DEFAULT_PATH`) evaluates the whole assembly (arms
through the serial-chain kernel, beams through the invariant kernel of
:mod:`flexdyn.beam.spatial_kernels`, welds, KKT solve, projection) in one call of
:mod:`flexdyn.assembly.spatial_kernels`, and integrates RK4 runs under joint-space PD laws in
one compiled loop (:meth:`AssemblySystem3D.fused_steps`; each call of the loop ends at an output
sample, projects it and evaluates its outputs in the same kernel call, so a recorded sample
costs one model evaluation and no Python arithmetic); ``"reference"`` is the numpy code
below, calling each body's own ``terms`` (the reference the compiled path is tested against,
tests/test_spatial_compiled.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from flexdyn.assembly import spatial_kernels as _sk
from flexdyn.beam.spatial_kernels import beam3d_work
from flexdyn.errors import NonPhysicalError, UnknownFrameError
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import ArmModel
from flexdyn.rigid.chain import arm_terms, chain_spec, chain_work

PATHS = ("compiled", "reference")
DEFAULT_PATH = "compiled"  # evaluate / constrained_dynamics / project / AssemblySystem3D path


def resolve_path(path: str | None) -> str:
    """``path`` (None: :data:`DEFAULT_PATH`) checked against :data:`PATHS`."""
    path = DEFAULT_PATH if path is None else path
    if path not in PATHS:
        raise NonPhysicalError(f"path: expected one of {PATHS}, got {path!r}", name="path",
                               expected=PATHS, got=path)
    return path




class FramePose(NamedTuple):
    """A frame placement as views (rotation (3, 3), translation (3,), world axes, m) into the
    compiled arm kernel's work arrays (valid until the body's next evaluation)."""

    rotation: np.ndarray
    translation: np.ndarray


class ArmBody3D:
    """A Pinocchio arm (nq == nv joints) in a spatial assembly; points are frame names.

    ``backend``: ``"compiled"`` (default) evaluates M, the bias forces, the point poses,
    Jacobians (LOCAL_WORLD_ALIGNED, linear rows first) and classical Jdot v in one call of the
    serial-chain kernel (:mod:`flexdyn.rigid.chain`, constants read from the Pinocchio model);
    ``"pinocchio"`` makes the same Pinocchio calls from Python (the reference the kernel is
    tested against: tests/test_chain_kernels.py, tests/test_spatial_constraint_dynamics.py).

    Parameters
    ----------
    arm : ArmModel
        The arm (nq == nv); its joint coordinates are the body's.
    damping : float or sequence of float, shape (nv,)
        Joint viscous damping D [N m s/rad]; it enters the bias as D v.
    backend : str
        ``"compiled"`` or ``"pinocchio"`` (see above).
    """

    def __init__(self, arm: ArmModel, damping: float | Sequence[float] = 0.0,
                 backend: str = "compiled") -> None:
        if arm.nq != arm.nv:
            raise NonPhysicalError(f"{arm.name}: expected nq == nv, got {arm.nq} != {arm.nv}",
                                   name="arm", expected="nq == nv", got=(arm.nq, arm.nv))
        if backend not in ("compiled", "pinocchio"):
            raise NonPhysicalError(f"backend: expected 'compiled' or 'pinocchio', got "
                                   f"{backend!r}", name="backend",
                                   expected=("compiled", "pinocchio"), got=backend)
        self.arm = arm
        self.name = arm.name
        self.nq = self.nv = arm.nv
        self.data = arm.create_data()
        self.damping = np.broadcast_to(np.asarray(damping, float), (arm.nv,)).copy()
        self.backend = backend
        self._chain: dict[tuple, tuple] = {}  # frames -> (spec, work), built once per list

    def resolve_point(self, point: object) -> int:
        """Frame index of the frame name ``point``
        (:class:`~flexdyn.errors.UnknownFrameError` if absent).

        Parameters
        ----------
        point : str
            Frame name of the arm.
        """
        return self.arm.frame_id(point)

    def terms(self, q, v, points):  # noqa: ANN001, ANN201
        """(M (nv, nv), bias (nv,), [(pose, J (6, nv), Jdot v (6,)) per point]) in one call:
        poses with ``rotation`` (3, 3) and ``translation`` (3,) [m], Jacobians
        LOCAL_WORLD_ALIGNED with linear rows first, classical Jdot v [m/s^2, rad/s^2].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Joint configuration [rad, m].
        v : ndarray, shape (nv,)
            Joint velocities [rad/s, m/s].
        points : sequence of int
            Frame indices (:meth:`resolve_point`).
        """
        if self.backend == "pinocchio":
            M, h, pts = A.spatial_terms(self.arm, self.data, q, v, points)
            return M, h + self.damping * v, pts
        frames = tuple(points)
        pair = self._chain.get(frames)
        if pair is None:
            spec = chain_spec(self.arm, frames=list(frames))
            pair = self._chain[frames] = (spec, chain_work(spec))
        spec, work = pair
        arm_terms(spec, work, q, v)
        pts = [(FramePose(work.oMf[k, :3, :3], work.oMf[k, :3, 3]), work.J[k], work.Jdv[k])
               for k in range(len(frames))]
        return work.M, work.nle + self.damping * v, pts

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """q + dv (joint space is a vector space), shape (nq,).

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        dv : ndarray, shape (nv,)
            Tangent increment (velocity-space coordinates).
        """
        return q + dv

    def kinetic_energy(self, q, v) -> float:  # noqa: ANN001
        """Kinetic energy of the arm [J].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        v : ndarray, shape (nv,)
            The body's velocities.
        """
        return A.kinetic_energy(self.arm, self.data, q, v)

    def potential_energy(self, q) -> float:  # noqa: ANN001
        """Gravity potential energy of the arm [J].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        """
        return A.potential_energy(self.arm, self.data, q)

    def dissipation_power(self, q, v) -> float:  # noqa: ANN001
        """Power dissipated by the joint damping, v^T D v [W].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        v : ndarray, shape (nv,)
            The body's velocities.
        """
        return float(v @ (self.damping * v))


class FlexBody3D:
    """A spatial floating-frame beam; points are registered point names or stations s [m].

    Parameters
    ----------
    name : str
        Label of the body.
    body : FloatingBeam3D
        The spatial floating-frame beam; its coordinates are the body's.
    """

    def __init__(self, name: str, body) -> None:  # noqa: ANN001 - FloatingBeam3D
        self.name = name
        self.body = body
        self.nq, self.nv = body.nq, body.nv
        self.data = body.create_data()

    def resolve_point(self, point: object) -> object:
        """``point`` itself, after checking that it is a station or a registered name of the
        beam.

        Parameters
        ----------
        point : float or str
            Station s [m] or a registered point name.
        """
        self.body.station(point)
        return point

    def terms(self, q, v, points):  # noqa: ANN001, ANN201
        """(M (nv, nv), bias (nv,), [(pose, J (6, nv), Jdot v (6,)) per point]) in one call:
        poses with ``rotation`` (3, 3) and ``translation`` (3,) [m], Jacobians
        LOCAL_WORLD_ALIGNED with linear rows first, classical Jdot v [m/s^2, rad/s^2].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Coordinates (p, quaternion xyzw, eta).
        v : ndarray, shape (nv,)
            Velocities (pdot world, omega frame axes, etadot).
        points : sequence of object
            Stations s [m] or registered point names.
        """
        b, d = self.body, self.data
        M = b.mass_matrix(d, q).copy()
        h = b.bias(d, q, v).copy()
        pts = [(b.point_pose(d, q, p), b.point_jacobian(d, q, p), b.point_bias(d, q, v, p))
               for p in points]
        return M, h, pts

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """q (+) dv on the beam's configuration manifold (:meth:`FloatingBeam3D.integrate`).

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        dv : ndarray, shape (nv,)
            Tangent increment (velocity-space coordinates).
        """
        return self.body.integrate(q, dv)

    def kinetic_energy(self, q, v) -> float:  # noqa: ANN001
        """Kinetic energy of the beam [J].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        v : ndarray, shape (nv,)
            The body's velocities.
        """
        return self.body.kinetic_energy(self.data, q, v)

    def potential_energy(self, q) -> float:  # noqa: ANN001
        """Gravity and strain energy of the beam [J].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        """
        return self.body.potential_energy(self.data, q)

    def dissipation_power(self, q, v) -> float:  # noqa: ANN001
        """Power dissipated by the modal damping, etadot^T D etadot [W].

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The body's coordinates.
        v : ndarray, shape (nv,)
            The body's velocities.
        """
        D = self.body.D
        return 0.0 if D is None else float(v[6:] @ D @ v[6:])


@dataclass(frozen=True)
class Weld3D:
    """Weld (``kind`` "weld", 6 rows) or pin ("pin", 3 rows) between ``point1`` of ``body1``
    and ``point2`` of ``body2``; ``rotation`` R_off (3, 3): R1 = R2 R_off when closed.

    Attributes
    ----------
    name : str
        Label of the weld (its multipliers' channel names).
    kind : str
        ``"weld"`` (position and orientation held, 6 rows) or ``"pin"`` (position, 3 rows).
    body1, body2 : str
        Names of the two bodies; body 1 is the arm (the wrench of body 1 on body 2 is -lam).
    point1, point2 : object
        The welded point of each body (frame name, station s [m] or registered name).
    rotation : ndarray, shape (3, 3)
        R_off, the held relative orientation (default identity).
    """

    name: str
    kind: str
    body1: str
    point1: object
    body2: str
    point2: object
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def rows(self) -> int:
        """Number of constraint rows: 6 for a weld, 3 for a pin."""
        return 6 if self.kind == "weld" else 3


class Assembly3D:
    """Immutable description: bodies and welds. ``qslices``/``vslices`` locate each body.

    Parameters
    ----------
    bodies : sequence
        Bodies (:class:`ArmBody3D`, :class:`FlexBody3D`), names unique; their order sets the
        stacking of q and v.
    welds : sequence of Weld3D
        The welds and pins between them.
    """

    def __init__(self, bodies: Sequence, welds: Sequence[Weld3D]) -> None:  # noqa: ANN001
        self.bodies = list(bodies)
        self.by_name = {b.name: b for b in self.bodies}
        self.qslices, self.vslices = {}, {}
        nq = nv = 0
        for b in self.bodies:
            self.qslices[b.name] = slice(nq, nq + b.nq)
            self.vslices[b.name] = slice(nv, nv + b.nv)
            nq += b.nq
            nv += b.nv
        self.nq, self.nv = nq, nv
        self.welds = list(welds)
        index = {b.name: i for i, b in enumerate(self.bodies)}
        self._points: list[list[object]] = [[] for _ in self.bodies]
        self._sides = []
        for w in self.welds:
            if w.kind not in ("weld", "pin"):
                raise NonPhysicalError(f"weld {w.name}: expected kind weld or pin, got "
                                       f"{w.kind!r}", name="kind", expected="weld | pin",
                                       got=w.kind)
            ids = []
            for bname, point in ((w.body1, w.point1), (w.body2, w.point2)):
                if bname not in index:
                    raise UnknownFrameError(f"weld {w.name}: unknown body {bname!r}; bodies: "
                                            f"{', '.join(index)}", frame=bname, valid=list(index))
                i = index[bname]
                self._points[i].append(self.bodies[i].resolve_point(point))
                ids += [i, len(self._points[i]) - 1]
            self._sides.append(tuple(ids))
        self.nc = sum(w.rows for w in self.welds)
        self._lin = np.concatenate([[True] * 3 + [False] * (w.rows - 3) for w in self.welds]
                                   ) if self.welds else np.zeros(0, bool)
        self._kernel: CompiledAssembly | None = None

    def compiled(self) -> CompiledAssembly:
        """The packed constants and work arrays of the compiled path (built once)."""
        if self._kernel is None:
            self._kernel = CompiledAssembly(self)
        return self._kernel

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """q (+) dv body by body, (nq,).

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Stacked coordinates.
        dv : ndarray, shape (nv,)
            Stacked tangent increment.
        """
        out = np.empty(self.nq)
        for b in self.bodies:
            out[self.qslices[b.name]] = b.integrate(q[self.qslices[b.name]],
                                                    dv[self.vslices[b.name]])
        return out


class CompiledAssembly:
    """The compiled path's arguments for an :class:`Assembly3D`: one :class:`~flexdyn.assembly.
    spatial_kernels.ArmSlot` per arm (chain constants over its weld frames), one
    :class:`~flexdyn.assembly.spatial_kernels.BeamSlot` per beam, the layout and the work
    arrays. Bodies other than :class:`ArmBody3D` and :class:`FlexBody3D` are not supported
    (NonPhysicalError naming the body)."""

    def __init__(self, asm: Assembly3D) -> None:
        arms, beams, rows = [], [], []
        damping = np.zeros(asm.nv)
        for b, pts in zip(asm.bodies, asm._points, strict=True):
            qs, vs = asm.qslices[b.name], asm.vslices[b.name]
            if isinstance(b, ArmBody3D):
                spec = chain_spec(b.arm, frames=list(pts))
                arms.append(_sk.ArmSlot(spec, chain_work(spec)))
                rows.append((_sk.ARM, len(arms) - 1, qs.start, vs.start, b.nq, b.nv))
                damping[vs] = b.damping
            elif isinstance(b, FlexBody3D):
                spec = b.body.kernel_spec(tuple(pts))
                beams.append(_sk.BeamSlot(spec, beam3d_work(spec)))
                rows.append((_sk.BEAM, len(beams) - 1, qs.start, vs.start, b.nq, b.nv))
            else:
                raise NonPhysicalError(f"body {b.name!r}: the compiled path expects ArmBody3D "
                                       f"or FlexBody3D bodies, got {type(b).__name__} (use "
                                       f"path='reference')", name=b.name,
                                       expected=("ArmBody3D", "FlexBody3D"),
                                       got=type(b).__name__)
        self.arms = tuple(arms) if arms else (_sk.empty_arm_slot(),)
        self.beams = tuple(beams) if beams else (_sk.empty_beam_slot(),)
        welds = np.array([[i1, k1, i2, k2, w.rows] for w, (i1, k1, i2, k2)
                          in zip(asm.welds, asm._sides, strict=True)],
                         dtype=np.int64).reshape(-1, 5)
        rot = np.array([np.asarray(w.rotation, float) for w in asm.welds]).reshape(-1, 3, 3)
        self.layout = _sk.Layout(bodies=_sk_ro(np.array(rows, dtype=np.int64).reshape(-1, 6)),
                                 welds=_sk_ro(welds), rotation=_sk_ro(rot),
                                 damping=_sk_ro(damping))
        self.work = _sk.assembly_work(asm.nv, asm.nc, len(asm.welds))
        self.nq, self.nv, self.nc = asm.nq, asm.nv, asm.nc
        # one entry point per kernel and assembly: the argument types are fixed here
        self._terms = _sk.EntryPoint(_sk.terms)
        self._constrained = _sk.EntryPoint(_sk.constrained)
        self._project = _sk.EntryPoint(_sk.project)
        self._record = _sk.EntryPoint(_sk.record)
        self.rk4 = _sk.EntryPoint(_sk.rk4_steps)

    def terms(self, q: np.ndarray, v: np.ndarray, dyn: bool = True) -> _sk.AssemblyWork:
        """Fill and return the work arrays (M, h, phi, A, Adot v; owned, overwritten)."""
        self._terms(_f64(q), _f64(v), self.arms, self.beams, self.layout, self.work, dyn)
        return self.work

    def constrained(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(a (nv,), lam (nc,)) new arrays."""
        self.work.tau[:] = tau
        self._constrained(_f64(q), _f64(v), self.arms, self.beams, self.layout, self.work)
        return self.work.sol[:self.nv].copy(), self.work.sol[self.nv:].copy()

    def project(self, q: np.ndarray, v: np.ndarray, tol: float, max_iter: int
                ) -> tuple[np.ndarray, np.ndarray]:
        return self._project(_f64(q), _f64(v), self.arms, self.beams, self.layout, self.work,
                        float(tol), int(max_iter))

    def record(self, t: float, x: np.ndarray, laws: _sk.JointLaws) -> np.ndarray:
        """The output sample of the state x (nq + nv + 2,) at time t [s] under the joint
        laws: (tau (nv,), lam (nc,), kinetic energy, potential energy [J], max weld residual
        [m], [rad]), the work array itself (overwritten by the next call)."""
        self._record(float(t), _f64(x), self.arms, self.beams, self.layout, laws, self.work)
        return self.work.rec


def _sk_ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _f64(x: np.ndarray) -> np.ndarray:
    if not (x.__class__ is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous):
        x = np.ascontiguousarray(x, dtype=np.float64)
    return x


def evaluate(asm: Assembly3D, q: np.ndarray, v: np.ndarray, path: str | None = None):  # noqa: ANN201
    """(M (nv, nv), bias (nv,), phi (nc,), A (nc, nv), Adot v (nc,)), new arrays;
    ``path`` :data:`PATHS` (None: :data:`DEFAULT_PATH`)."""
    if resolve_path(path) == "compiled":
        w = asm.compiled().terms(q, v)
        return w.M.copy(), w.h.copy(), w.phi.copy(), w.A.copy(), w.ad.copy()
    M = np.zeros((asm.nv, asm.nv))
    h = np.zeros(asm.nv)
    res = []
    for b, pts in zip(asm.bodies, asm._points, strict=True):
        qs, vs = asm.qslices[b.name], asm.vslices[b.name]
        Mb, hb, pk = b.terms(q[qs], v[vs], pts)
        M[vs, vs] = Mb
        h[vs] = hb
        res.append(pk)
    phi = np.zeros(asm.nc)
    Amat = np.zeros((asm.nc, asm.nv))
    ad = np.zeros(asm.nc)
    r = 0
    for w, (i1, k1, i2, k2) in zip(asm.welds, asm._sides, strict=True):
        M1, J1, a1 = res[i1][k1]
        M2, J2, a2 = res[i2][k2]
        n = w.rows
        phi[r:r + 3] = M1.translation - M2.translation
        if n == 6:
            phi[r + 3:r + 6] = pin.log3(M1.rotation @ (M2.rotation @ w.rotation).T)
        s1 = asm.vslices[asm.bodies[i1].name]
        s2 = asm.vslices[asm.bodies[i2].name]
        Amat[r:r + n, s1] += J1[:n]
        Amat[r:r + n, s2] -= J2[:n]
        ad[r:r + n] = (a1 - a2)[:n]
        r += n
    return M, h, phi, Amat, ad


def constrained_dynamics(asm: Assembly3D, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         path: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(a (nv,), lam (nc,)): M a + h = tau + A^T lam, A a + Adot v = 0 (KKT)."""
    if resolve_path(path) == "compiled":
        return asm.compiled().constrained(q, v, np.asarray(tau, dtype=float))
    M, h, _, Amat, ad = evaluate(asm, q, v, "reference")
    n, c = asm.nv, asm.nc
    K = np.zeros((n + c, n + c))
    K[:n, :n] = M
    K[:n, n:] = -Amat.T
    K[n:, :n] = Amat
    sol = np.linalg.solve(K, np.concatenate([tau - h, -ad]))
    return sol[:n], sol[n:]


def project(asm: Assembly3D, q: np.ndarray, v: np.ndarray, tol: float = 1e-13,
            max_iter: int = 8, path: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton onto phi(q) = 0 (steps on each body's manifold), then v onto A v = 0 in
    the mass metric; unchanged when both residuals are below ``tol``."""
    if resolve_path(path) == "compiled":
        return asm.compiled().project(q, v, tol, max_iter)
    M, _, phi, Amat, _ = evaluate(asm, q, v, "reference")
    scale = max(1.0, float(np.max(np.abs(v), initial=0.0)))
    if (np.max(np.abs(phi), initial=0.0) < tol
            and np.max(np.abs(Amat @ v), initial=0.0) < tol * scale):
        return q, v
    for _ in range(max_iter):
        if np.max(np.abs(phi), initial=0.0) < tol:
            break
        q = asm.integrate(q, -np.linalg.lstsq(Amat, phi, rcond=None)[0])
        M, _, phi, Amat, _ = evaluate(asm, q, v, "reference")
    MiAt = np.linalg.solve(M, Amat.T)
    v = v - MiAt @ np.linalg.lstsq(Amat @ MiAt, Amat @ v, rcond=None)[0]
    return q, v


class JointPDLaw(NamedTuple):
    """A joint-space PD law on one arm of the assembly, as data for the compiled loop
    (:class:`flexdyn.control.joint_pd.JointPD`: tau = Kp (q_c + a sin(2 pi f t) - q) - Kd qd
    (+ G(q)); gains scalar or per joint)."""

    arm: str
    kp: object
    kd: object
    center: object
    amplitude: object
    frequency: float
    gravity_compensation: bool


def pack_joint_laws(asm: Assembly3D, laws: Sequence[JointPDLaw]) -> _sk.JointLaws:
    """The packed :class:`~flexdyn.assembly.spatial_kernels.JointLaws` of ``laws`` (one per
    arm at most; arms without a law get zero torque)."""
    nv = asm.nv
    arr = {k: np.zeros(nv) for k in ("kp", "kd", "center", "amplitude", "frequency",
                                     "gravity")}
    qindex = np.full(nv, -1, dtype=np.int64)
    for law in laws:
        body = asm.by_name.get(law.arm)
        if not isinstance(body, ArmBody3D):
            raise NonPhysicalError(f"joint law: expected the name of an arm of the assembly, "
                                   f"got {law.arm!r}", name="arm", got=law.arm,
                                   expected=[b.name for b in asm.bodies
                                             if isinstance(b, ArmBody3D)])
        vs, qs = asm.vslices[law.arm], asm.qslices[law.arm]
        if np.any(qindex[vs] >= 0):
            raise NonPhysicalError(f"joint law: two laws on arm {law.arm!r}", name="arm",
                                   expected="one law per arm", got=law.arm)
        for key, val in (("kp", law.kp), ("kd", law.kd), ("center", law.center),
                         ("amplitude", law.amplitude), ("frequency", law.frequency)):
            arr[key][vs] = np.broadcast_to(np.asarray(val, dtype=float), (body.nv,))
        arr["gravity"][vs] = 1.0 if law.gravity_compensation else 0.0
        qindex[vs] = np.arange(qs.start, qs.stop)
    return _sk.JointLaws(**{k: _sk_ro(a) for k, a in arr.items()}, qindex=_sk_ro(qindex))


class AssemblySystem3D:
    """A spatial assembly under generalised forces ``torque(t, q, v)`` for the RK4/Euler/Heun
    integrators (state x = (q, v, W_in, W_diss), tangent dx = (dq in velocity space, dv, ...);
    ``retract`` moves q on the bodies' manifolds). Channels as in the planar AssemblySystem.

    Parameters
    ----------
    asm : Assembly3D
        The bodies and welds.
    torque : callable, optional
        ``torque(t, q, v) -> (nv,)`` generalised input [N m, N]; None: no input.
    projection : bool
        Project the state onto the welds (after every step, or at the output samples).
    loads : sequence of tuple
        External wrenches ``(body name, point, wrench)`` with ``wrench(t) -> (6,)`` (force
        [N], moment [N m]) in world axes.
    path : str, optional
        One of :data:`PATHS`: how the constrained dynamics and the projection are evaluated
        ("compiled" by default, "reference" the numpy path); None: the default.
    joint_laws : sequence of JointPDLaw, optional
        The same torques as ``torque`` written as :class:`JointPDLaw` data (every law
        evaluated at every stage, no other input); with them, the compiled path and no
        external loads, RK4 runs go through one compiled loop (:meth:`fused_steps`).
    project_at : str
        With ``projection``: ``"step"`` projects after every step, ``"output"`` only before an
        output sample is recorded (attribute ``project_at_output`` of the
        :mod:`flexdyn.sim.integrators` protocol). Between samples the welds then drift by the
        integrator's truncation error (RK4 at 0.25 ms on ``dual-arm-3d-beam``: 2e-12 m over
        0.5 s without any projection), and the recorded states are projected to 1e-13 either
        way.
    """

    def __init__(self, asm: Assembly3D, torque=None, projection: bool = True,  # noqa: ANN001
                 loads=(), path: str | None = None,  # noqa: ANN001
                 joint_laws: Sequence[JointPDLaw] | None = None,
                 project_at: str = "step") -> None:
        if project_at not in ("step", "output"):
            raise NonPhysicalError(f"project_at: expected 'step' or 'output', got "
                                   f"{project_at!r}", name="project_at",
                                   expected=("step", "output"), got=project_at)
        self.asm = asm
        self.path = resolve_path(path)
        self.joint_laws = None if joint_laws is None else list(joint_laws)
        self._laws = (None if joint_laws is None or self.path != "compiled"
                      else pack_joint_laws(asm, joint_laws))
        self.torque = torque
        # external wrenches: (body name, point, wrench(t) -> (force, moment) world axes)
        self.loads = [(asm.by_name[b], asm.qslices[b], asm.vslices[b], p, w)
                      for b, p, w in loads]
        self.projection = projection
        self.project_at_output = bool(projection) and project_at == "output"
        self._sample: tuple | None = None  # (state, time, outputs) of the fused loop's last run
        self.units = {"q": "rad|m|1", "v": "rad/s|m/s", "tau": "N m|N", "lam": "N|N m",
                      "kinetic_energy": "J", "potential_energy": "J", "work_in": "J",
                      "work_diss": "J", "residual_m": "m", "residual_rad": "rad"}

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Views (q (nq,), v (nv,)) of the state ``x``.

        Parameters
        ----------
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        """
        nq, nv = self.asm.nq, self.asm.nv
        return x[:nq], x[nq:nq + nv]

    def _tau(self, t, q, v):  # noqa: ANN001, ANN202
        """Generalised input: actuator torques plus J^T w of the external wrenches."""
        tau = (np.zeros(self.asm.nv) if self.torque is None
               else np.array(self.torque(t, q, v), dtype=float))  # a held command stays intact
        for body, qs, vs, point, wrench in self.loads:
            pt = body.resolve_point(point)
            _, _, [(_, J, _)] = body.terms(q[qs], v[vs], [pt])
            tau[vs] += J.T @ np.asarray(wrench(t), float)
        return tau

    def fused_steps(self, method: str):  # noqa: ANN201
        """The compiled RK4 loop (``flexdyn.sim.integrators.integrate`` protocol) when the
        path is compiled, the torques are joint laws given as data and no external load acts;
        None otherwise.

        Parameters
        ----------
        method : str
            Integration method name of ``integrate``; only ``"rk4"`` has a fused loop.

        Returns
        -------
        callable or None
            ``run(t0, k0, x, h, m, t_end) -> (x, n_rhs)``: ``m`` whole RK4 steps from step
            index ``k0`` (step j from t0 + j h [s], clipped at ``t_end``) of the state ``x``
            (nq + nv + 2,), and the number of right-hand-side evaluations (the protocol of
            :mod:`flexdyn.sim.integrators`); None when no fused loop applies.
        """
        if method != "rk4" or self._laws is None or self.loads:
            return None
        k = self.asm.compiled()
        nq, nv = self.asm.nq, self.asm.nv
        # (t0, h, t_end, nq, nv, tol, max_iter, project at the end, record, record time)
        clock = np.array([0.0, 0.0, 0.0, nq, nv, 1e-13, 8.0, 0.0, 1.0, 0.0])
        at_end = self.project_at_output
        clock[7] = 1.0 if at_end else 0.0
        proj = bool(self.projection) and not at_end

        def run(t0: float, k0: int, x: np.ndarray, h: float, m: int, t_end: float
                ) -> tuple[np.ndarray, int]:
            # the run ends at an output sample: the kernel projects the final state (at the
            # output samples only) and evaluates its outputs in the same call
            t_rec = min(t0 + (k0 + m) * h, t_end)
            clock[0], clock[1], clock[2], clock[9] = t0, h, t_end, t_rec
            x = k.rk4(_f64(x), clock, int(k0), int(m), k.arms, k.beams, k.layout, self._laws,
                      k.work, proj)
            self._sample = (x, t_rec, k.work.rec.copy()) if np.isfinite(x).all() else None
            return x, 4 * m

        return run

    def begin_step(self, t: float, x: np.ndarray) -> None:
        """Zero-order hold: sampled controllers inside ``torque`` latch their command here.

        Parameters
        ----------
        t : float
            Time at the start of the step [s].
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        """
        latch = getattr(self.torque, "latch", None)
        if latch is not None:
            q, v = self.split(x)
            latch(t, q, v)

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """State derivative in tangent coordinates: (v, a, tau . v, dissipation power), the
        constrained accelerations under the input and the loads.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        """
        q, v = self.split(x)
        tau = self._tau(t, q, v)
        a, _ = constrained_dynamics(self.asm, q, v, tau, self.path)
        pd = sum(b.dissipation_power(q[self.asm.qslices[b.name]], v[self.asm.vslices[b.name]])
                 for b in self.asm.bodies)
        return np.concatenate([v, a, [tau @ v, pd]])

    def retract(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """x (+) dx: q moved on the bodies' manifolds (:meth:`Assembly3D.integrate`), the
        other states added.

        Parameters
        ----------
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        dx : ndarray, shape (2 nv + 2,)
            Tangent increment (dq in velocity space, dv, dW_in, dW_diss).
        """
        nq, nv = self.asm.nq, self.asm.nv
        return np.concatenate([self.asm.integrate(x[:nq], dx[:nv]), x[nq:] + dx[nv:]])

    def project(self, t: float, x: np.ndarray) -> np.ndarray:
        """The state projected onto the welds (positions and velocities) when ``projection``
        is on; else ``x``.

        Parameters
        ----------
        t : float
            Time at the end of the step [s].
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        """
        if not self.projection:
            return x
        q, v = self.split(x)
        q, v = project(self.asm, q, v, path=self.path)
        return np.concatenate([q, v, x[self.asm.nq + self.asm.nv:]])

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded channels at one state (as the planar AssemblySystem; units in
        ``units``). With joint laws as data on the compiled path (no external loads) the
        channels come from one compiled kernel call (``spatial_kernels.record``; the fused
        loop's own evaluation for the sample it just computed), else from the numpy code.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nq + nv + 2,)
            State (q, v, W_in, W_diss).
        """
        q, v = self.split(x)
        if self._laws is not None and not self.loads:
            return self._compiled_outputs(t, x)
        tau = self._tau(t, q, v)
        _, lam = constrained_dynamics(self.asm, q, v, tau, self.path)
        _, _, phi, _, _ = evaluate(self.asm, q, v, self.path)
        T = V = 0.0
        for b in self.asm.bodies:
            qs, vs = self.asm.qslices[b.name], self.asm.vslices[b.name]
            T += b.kinetic_energy(q[qs], v[vs])
            V += b.potential_energy(q[qs])
        n = self.asm.nq + self.asm.nv
        lin = self.asm._lin
        return {"q": q.copy(), "v": v.copy(), "tau": tau, "lam": lam,
                "kinetic_energy": np.array(T), "potential_energy": np.array(V),
                "work_in": np.array(x[n]), "work_diss": np.array(x[n + 1]),
                "residual_m": np.array(np.max(np.abs(phi[lin]), initial=0.0)),
                "residual_rad": np.array(np.max(np.abs(phi[~lin]), initial=0.0))}

    def _compiled_outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`outputs` from the compiled record kernel (the joint laws as data): the
        sample the fused loop evaluated with its final state when ``x`` is that state at that
        time, else one kernel call."""
        s = self._sample
        if s is not None and s[0] is x and s[1] == t:
            rec = s[2]
        else:
            rec = self.asm.compiled().record(t, x, self._laws).copy()
        nv, nc = self.asm.nv, self.asm.nc
        n = self.asm.nq + nv
        return {"q": x[:self.asm.nq].copy(), "v": x[self.asm.nq:n].copy(), "tau": rec[:nv],
                "lam": rec[nv:nv + nc], "kinetic_energy": np.array(rec[nv + nc]),
                "potential_energy": np.array(rec[nv + nc + 1]),
                "work_in": np.array(x[n]), "work_diss": np.array(x[n + 1]),
                "residual_m": np.array(rec[nv + nc + 2]),
                "residual_rad": np.array(rec[nv + nc + 3])}

    def metrics(self, channels: dict[str, np.ndarray]) -> dict[str, float | None]:
        """Run metrics from the recorded channels: energy balance and the largest weld
        residuals.

        Parameters
        ----------
        channels : dict of str to ndarray
            Recorded time series by channel name.
        """
        return {"max_constraint_residual_m": float(np.max(channels["residual_m"])),
                "max_constraint_residual_rad": float(np.max(channels["residual_rad"]))}
