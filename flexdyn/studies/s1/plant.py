"""The S1 study's plants (kind ``"s1-study"``, SEEDS.md S1): the two readings of Table 4 as
:class:`~flexdyn.flexarm.FlexArm` models (:func:`build_arm`, :func:`with_payload`). The
controllers see them through the singular-perturbation models of
:mod:`flexdyn.control.flexible_arm_models`. The readings and every choice are documented in
:mod:`flexdyn.studies.s1.runner` (module docstring) and flexdyn/scenarios/s1.toml."""

from __future__ import annotations

import dataclasses
from typing import Any

from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexibleJoint, read_skeleton
from flexdyn.flexarm.skeleton import Skeleton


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


