"""The S1 study's plants and their S1-form adapters (kind ``"s1-study"``, SEEDS.md S1):
the two readings of Table 4 as :class:`~flexdyn.flexarm.FlexArm` models (:func:`build_arm`,
:func:`with_payload`) and the adapters that present them to the controllers of
:mod:`flexdyn.control.dynamic_surface` through the ``SingularPerturbationModel`` protocol
(:class:`FlexLinkS1`, :class:`FlexJointS1`). The readings and every choice are documented in
:mod:`flexdyn.studies.s1.runner` (module docstring) and flexdyn/scenarios/s1.toml."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexibleJoint, flexible_arm_terms, read_skeleton
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.skeleton import Skeleton

Array = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# model adapters to the SingularPerturbationModel protocol of flexdyn.control.dynamic_surface
# --------------------------------------------------------------------------------------------
class _Adapter:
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


class FlexLinkS1(_Adapter):
    """SingularPerturbationModel of a flexible-LINK :class:`FlexArm` with rigid joints (module
    docstring):
    theta (nj,) joint angles, delta (nd,) modal amplitudes (S1 coordinates = the arm's nu)."""

    def __init__(self, arm: FlexArm, cf: ClosedFormArm | None = None) -> None:
        super().__init__()
        self.cf = cf
        if arm.nm or not arm.nd:
            raise NonPhysicalError("FlexLinkS1: expected flexible links and rigid joints, got "
                                   f"{arm.nd} modes and {arm.nm} flexible joints",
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


class FlexJointS1(_Adapter):
    """SingularPerturbationModel of a flexible-JOINT :class:`FlexArm` with rigid links (module
    docstring):
    theta = motor angles q_m (nj,), delta = theta_link - q_m (nj,); B = P^T B_arm P,
    H = P^T H_arm, K = diag(k), D = diag(c), Dr = diag(b_m)."""

    def __init__(self, arm: FlexArm, cf: ClosedFormArm | None = None) -> None:
        super().__init__()
        self.cf = cf
        nj = arm.nj
        if arm.nd or arm.nm != nj:
            raise NonPhysicalError("FlexJointS1: expected rigid links and every joint flexible, "
                                   f"got {arm.nd} modes and {arm.nm} flexible joints",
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

    def s1_state(self, nu: Array, nud: Array) -> tuple[Array, Array, Array, Array]:
        """(q_m, qd_m, delta, deltad) of the arm's nu = (theta_link, q_m) and its rates."""
        n = self.n
        return nu[n:], nud[n:], nu[:n] - nu[n:], nud[:n] - nud[n:]


# --------------------------------------------------------------------------------------------
# plant, sampled controller
# --------------------------------------------------------------------------------------------
def with_payload(skeleton: Skeleton, mass: float) -> Skeleton:
    """The skeleton with the tip body of the last link (the payload point mass) set to ``mass``
    [kg] (its izz kept)."""
    lk = skeleton.links[-1]
    if lk.tip is None:
        raise NonPhysicalError(f"{skeleton.urdf_path.name}: expected a payload at the tip of the "
                               "last link, got none", name="payload", expected="a tip body",
                               got=None)
    tip = dataclasses.replace(lk.tip, m=float(mass))
    return dataclasses.replace(skeleton, links=skeleton.links[:-1]
                               + (dataclasses.replace(lk, tip=tip),))


def build_arm(cfg: dict[str, Any], case: str) -> FlexArm:
    """The FlexArm of one case (module docstring) from the resolved [s1] table."""
    sk = read_skeleton(cfg["urdf"])
    payload = cfg["payload_heavy"] if case.endswith("_heavy") else cfg["payload_nominal"]
    sk = with_payload(sk, payload)
    if case.startswith("link"):
        if cfg.get("ei_scale", 1.0) != 1.0:
            f = float(cfg["ei_scale"])
            sk = dataclasses.replace(sk, links=tuple(
                lk if lk.beam is None else dataclasses.replace(
                    lk, beam=dataclasses.replace(lk.beam, EIz=f * lk.beam.EIz))
                for lk in sk.links))
        return FlexArm(sk, method="amm", n_modes=cfg["n_modes"], gravity=None,
                       modal_damping_ratio=cfg["modal_damping_ratio"],
                       joint_damping=tuple(cfg["beq"]) if cfg["link_joint_damping"]
                       else 0.0, hub_rotors=cfg["hub_rotors"])
    joints = [FlexibleJoint(stiffness=k, damping=0.0, motor_inertia=None, gear_ratio=N,
                            motor_damping=b)
              for k, N, b in zip(cfg["ks"], cfg["gear_ratio"], cfg["beq"], strict=True)]
    return FlexArm(sk, flexible=[], gravity=None, joints=joints)


