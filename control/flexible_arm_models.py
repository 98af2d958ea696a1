"""Flexible-arm models in singular-perturbation form, for the laws of
:mod:`flexdyn.control.dynamic_surface`.

A :class:`~flexdyn.flexarm.FlexArm` is presented through the ``SingularPerturbationModel``
protocol: slow coordinates theta (n,), fast coordinates delta (m,), the inertia B(theta, delta)
(n+m, n+m), the velocity terms H(theta, thetad, delta, deltad) (n+m,), the fast stiffness K,
damping D (m, m) and the slow (joint) damping Dr (n, n), so that

    B [theta'' ; delta''] + H + [Dr theta' ; K delta + D delta'] = [tau ; 0]

(the arm's own dissipative and elastic forces moved to the left; tau (n,) [N m]).

* :class:`FlexibleLinkModel`: flexible links, rigid joints. theta = the joint angles, delta =
  the links' modal amplitudes: the arm's own minimal coordinates nu = (theta, delta).
* :class:`FlexibleJointModel`: rigid links, every joint flexible (Spong 1987, "Modeling and
  control of elastic joint robots", ASME J. Dyn. Syst. Meas. Control 109). theta = the motor
  angles q_m, delta = theta_link - q_m (the joint deflections), nu = P (theta, delta) with
  P = [[I, I], [I, 0]] and B = P^T B_arm P, H = P^T H_arm, K = diag(k), D = diag(c),
  Dr = diag(b_m).

The terms come from the closed-form (minimal-coordinate) model when one is given
(:class:`~flexdyn.flexarm.closed_form.ClosedFormArm`), else from
:func:`~flexdyn.flexarm.flexible_arm_terms`. Units: SI; modal amplitudes in the units of the
arm's bases. The singular-perturbation form follows Siciliano and Book (1988), "A singular
perturbation approach to control of lightweight flexible manipulators"; the S1 study (Lochan
et al., "Chaotic Path Planning for a Two-Link Flexible Robot Manipulator Using a Composite
Control Technique"; docs/references.md) uses both readings.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, flexible_arm_terms
from flexdyn.flexarm.closed_form import ClosedFormArm

__all__ = ["FlexibleJointModel", "FlexibleLinkModel"]

Array = NDArray[np.float64]


class _TermsCache:
    """Shared cache: ``prime(theta, thetad)`` evaluates the S1-form terms ONCE on the manifold
    delta = 0, deltad = 0; the following B(theta, 0) and H(theta, thetad, 0, 0) calls of the
    controller hit the cache (any other argument is evaluated afresh)."""

    n: int
    m: int
    K: Array
    D: Array
    Dr: Array

    def __init__(self) -> None:
        self._key: tuple[bytes, bytes] | None = None
        self._BH: tuple[Array, Array] | None = None

    def _eval(self, theta: Array, thetad: Array, delta: Array, deltad: Array
              ) -> tuple[Array, Array]:
        raise NotImplementedError

    def _get(self, theta: Array, thetad: Array | None, delta: Array,
             deltad: Array | None) -> tuple[Array, Array]:
        th, de = np.asarray(theta, float), np.asarray(delta, float)
        key_pos = th.tobytes() + de.tobytes()
        if self._key is not None and self._key[0] == key_pos and (
                thetad is None or self._key[1] == np.asarray(thetad, float).tobytes()
                + np.asarray(deltad, float).tobytes()):
            return self._BH  # type: ignore[return-value]
        thd = np.zeros(self.n) if thetad is None else np.asarray(thetad, float)
        ded = np.zeros(self.m) if deltad is None else np.asarray(deltad, float)
        self._BH = self._eval(th, thd, de, ded)
        self._key = (key_pos, thd.tobytes() + ded.tobytes())
        return self._BH

    def prime(self, theta: Array, thetad: Array) -> None:
        self._get(theta, thetad, np.zeros(self.m), np.zeros(self.m))

    def B(self, theta: Array, delta: Array) -> Array:
        """Inertia (n+m, n+m) [kg m^2 / modal units]."""
        return self._get(theta, None, delta, None)[0]

    def H(self, theta: Array, thetad: Array, delta: Array, deltad: Array) -> Array:
        """Velocity terms (n+m,) [N m]."""
        return self._get(theta, thetad, delta, deltad)[1]


class FlexibleLinkModel(_TermsCache):
    """SingularPerturbationModel of a flexible-LINK :class:`FlexArm` with rigid joints (module
    docstring): theta (nj,) joint angles, delta (nd,) modal amplitudes (the arm's nu)."""

    def __init__(self, arm: FlexArm, cf: ClosedFormArm | None = None) -> None:
        super().__init__()
        self.cf = cf
        if arm.nm or not arm.nd:
            raise NonPhysicalError("FlexibleLinkModel: expected flexible links and rigid joints, "
                                   f"got {arm.nd} modes and {arm.nm} flexible joints",
                                   name="arm", expected="nd > 0, nm = 0", got=(arm.nd, arm.nm))
        self.arm = arm
        n, m = arm.nj, arm.nd
        self.n, self.m = n, m
        self.K = np.array(arm.K_body[n:, n:])
        self.D = np.array(arm.D_body[n:, n:])
        self.Dr = np.diag(arm.joint_damping)

    def _eval(self, theta, thetad, delta, deltad):  # noqa: ANN001, ANN202
        nu, nud = np.concatenate((theta, delta)), np.concatenate((thetad, deltad))
        if self.cf is not None:
            B, H = self.cf.terms(nu, nud)
            return B.copy(), H.copy()
        q, v = self.arm.configure(nu, nud)
        t = flexible_arm_terms(self.arm, q, v)
        return t.B, t.H


class FlexibleJointModel(_TermsCache):
    """SingularPerturbationModel of a flexible-JOINT :class:`FlexArm` with rigid links (module
    docstring): theta = motor angles q_m (nj,), delta = theta_link - q_m (nj,); B = P^T B_arm P,
    H = P^T H_arm, K = diag(k), D = diag(c), Dr = diag(b_m)."""

    def __init__(self, arm: FlexArm, cf: ClosedFormArm | None = None) -> None:
        super().__init__()
        self.cf = cf
        nj = arm.nj
        if arm.nd or arm.nm != nj:
            raise NonPhysicalError("FlexibleJointModel: expected rigid links and every joint "
                                   f"flexible, got {arm.nd} modes and {arm.nm} flexible joints",
                                   name="arm", expected=f"nd = 0, nm = {nj}",
                                   got=(arm.nd, arm.nm))
        self.arm = arm
        self.n = self.m = nj
        I = np.eye(nj)
        self.P = np.block([[I, I], [I, np.zeros((nj, nj))]])
        self.K = np.diag(arm.k_joint)
        self.D = np.diag(arm.c_joint)
        self.Dr = np.diag([jt.motor_damping for jt in arm.joints])

    def _eval(self, theta, thetad, delta, deltad):  # noqa: ANN001, ANN202
        P = self.P
        nu = P @ np.concatenate((theta, delta))
        nud = P @ np.concatenate((thetad, deltad))
        if self.cf is not None:
            B, H = self.cf.terms(nu, nud)
            return P.T @ B @ P, P.T @ H
        q, v = self.arm.configure(nu, nud)
        t = flexible_arm_terms(self.arm, q, v)
        return P.T @ t.B @ P, P.T @ t.H

    def split_state(self, nu: Array, nud: Array) -> tuple[Array, Array, Array, Array]:
        """(q_m, qd_m, delta, deltad) of the arm's nu = (theta_link, q_m) and its rates."""
        n = self.n
        return nu[n:], nud[n:], nu[:n] - nu[n:], nud[:n] - nud[n:]
