"""Flexible-link and flexible-joint planar serial arms.

:mod:`~flexdyn.flexarm.skeleton` reads the rigid skeleton (links, hubs, payload, beam data)
from a URDF through Pinocchio; :mod:`~flexdyn.flexarm.model` builds the arm on the planar
assembly (:class:`FlexArm`, :class:`FlexArmSystem`); :mod:`~flexdyn.flexarm.minimal_form` gives the
S1-form terms, the singular-perturbation slow and fast models, the alternate model and the
configuration-dependent natural frequencies.
"""

from flexdyn.flexarm.minimal_form import (
    FastModel,
    FlexibleArmTerms,
    SlowModel,
    alternate_accelerations,
    fast_model,
    flexible_arm_terms,
    frequencies,
    nu_accelerations,
    slow_model,
    static_deflection,
    velocity_map,
)
from flexdyn.flexarm.model import FlexArm, FlexArmSystem, FlexibleJoint
from flexdyn.flexarm.skeleton import LinkSpec, RigidPart, Skeleton, read_skeleton

__all__ = ["FlexArm", "FlexArmSystem", "FlexibleJoint", "FastModel", "FlexibleArmTerms",
           "SlowModel",
           "alternate_accelerations", "fast_model", "frequencies", "nu_accelerations",
           "flexible_arm_terms", "slow_model", "static_deflection", "velocity_map", "LinkSpec",
           "RigidPart", "Skeleton", "read_skeleton"]
