"""Flexible-link and flexible-joint planar serial arms.

:mod:`~flexdyn.flexarm.skeleton` reads the rigid skeleton (links, hubs, payload, beam data)
from a URDF through Pinocchio; :mod:`~flexdyn.flexarm.model` builds the arm on the planar
assembly (:class:`FlexArm`, :class:`FlexArmSystem`); :mod:`~flexdyn.flexarm.minimal_form` gives the
S1-form terms, the singular-perturbation slow and fast models, the alternate model and the
configuration-dependent natural frequencies; :mod:`~flexdyn.flexarm.moving_base` the momentum
and the generalised Jacobian of an arm on a moving base
(:class:`~flexdyn.assembly.platform.Platform2D`); :mod:`~flexdyn.flexarm.inversion` the
inversion (decoupling matrix, feedback-linearising torque, zero dynamics, transmission zeros)
and :mod:`~flexdyn.flexarm.collision` the signed distance of the deformed arm to obstacles.
"""

from flexdyn.flexarm.collision import Obstacle, signed_distance
from flexdyn.flexarm.inversion import (
    Inversion,
    LinearModel,
    ZeroDynamics,
    closed_form_inversion,
    linear_model,
    split_inversion,
    transmission_zeros,
    zero_dynamics,
)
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
from flexdyn.flexarm.moving_base import (
    Momentum,
    generalized_jacobian,
    momentum,
    zero_momentum_rates,
)
from flexdyn.flexarm.skeleton import LinkSpec, RigidPart, Skeleton, read_skeleton

__all__ = ["FlexArm", "FlexArmSystem", "FlexibleJoint", "FastModel", "FlexibleArmTerms",
           "SlowModel",
           "alternate_accelerations", "fast_model", "frequencies", "nu_accelerations",
           "flexible_arm_terms", "slow_model", "static_deflection", "velocity_map", "LinkSpec",
           "RigidPart", "Skeleton", "read_skeleton", "Momentum", "generalized_jacobian",
           "momentum", "zero_momentum_rates"]
__all__ += ["Inversion", "LinearModel", "ZeroDynamics", "linear_model",
            "transmission_zeros", "zero_dynamics", "Obstacle", "signed_distance",
            "split_inversion", "closed_form_inversion"]
