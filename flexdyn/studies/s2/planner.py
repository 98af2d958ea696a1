"""Path planning of the S2 study: task priority on a 2-joint arm with a scalar progress task,
obstacle clearance, and spheres of influence that grow with the predicted elastic deflection.

A 2-joint planar arm has no redundancy for a 2-D tip task. The planner makes the PRIMARY task
scalar, the progress of the tip along the planned motion (s = u^T p_tip with u the direction
of the tip's planned velocity, :func:`flexdyn.control.task_priority.progress_task`), and fills
the one-dimensional null space with the clearance tasks of the obstacles inside their influence
distance (Nakamura's form, :func:`flexdyn.control.task_priority.nakamura`; Nakamura, Hanafusa
& Yoshikawa, IJRR 6(2), 1987). Joint rates of the plan:

    thetadot = J1^+ sdot_d + (J2 P1)^+ (x2dot - J2 J1^+ sdot_d),

sdot_d = u^T J_tip thetadot_ref (the progress rate of the reference profile), integrated by
RK4 on the reference's time grid. Where no obstacle is inside its influence distance the
clearance task is inactive and the plan is the reference joint path itself (the joint rates
that meet the progress task with the least norm differ from the reference only by a null-space
component, which the planner takes from the reference: thetadot = J1^+ sdot_d + P1
thetadot_ref).

Spheres of influence (the rule of :func:`flexdyn.control.task_priority.influence_distance`):
d_i = d0 + 2 |w_pred| with w_pred the largest quasi-static elastic deflection of the arm point
nearest to obstacle i along the planned motion, from the model
(:func:`flexdyn.control.task_priority.predicted_deflection` on the arm with its joints rigid:
the quasi-static modal coordinates need rigid joints; the joint springs add a rigid rotation,
not a deflection).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexdyn.control.task_priority import influence_distance, predicted_deflection
from flexdyn.flexarm import FlexArm
from flexdyn.flexarm.collision import Obstacle, signed_distance

__all__ = ["influence_distances", "plan_samples", "plan_report"]


def plan_samples(cfg: dict[str, Any], n: int = 21) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                            np.ndarray]:
    """Samples (t, theta, thetadot, thetaddot) of the planned joint profiles over the move.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    n : int
        Samples.
    """
    from flexdyn.studies.s2.runner import manoeuvre

    refs = manoeuvre(cfg)
    t = np.linspace(0.0, cfg["move_time"], n)
    r = np.array([[s(float(tk)) for s in refs] for tk in t])  # (n, nj, 3)
    return t, r[:, :, 0], r[:, :, 1], r[:, :, 2]


def influence_distances(arm: FlexArm, cfg: dict[str, Any], obstacles: Sequence[Obstacle],
                        n: int = 11) -> np.ndarray:
    """Sphere-of-influence distance d_i [m] of each obstacle (module docstring): d0 + 2 max
    |w_pred| of the arm point nearest to it along the planned motion (obstacles in the
    platform's axes relative to joint 1; the rigid chain placed on a fixed base there).

    Parameters
    ----------
    arm : FlexArm
        The study's arm (rigid links give d0).
    cfg : dict
        The ``[s2]`` table.
    obstacles : sequence of Obstacle
        The obstacles.
    n : int
        Samples of the planned motion.
    """
    from flexdyn.studies.s2 import model

    out = np.full(len(obstacles), float(cfg["d0"]))
    if not arm.flexible:
        return out
    ref = _fixed_base_arm(cfg)
    _, th, thd, thdd = plan_samples(cfg, n)
    w = np.zeros(len(obstacles))
    for k in range(len(th)):
        nu = np.concatenate([th[k], np.zeros(ref.nd)])
        q, _ = ref.configure(nu)
        for i, ob in enumerate(obstacles):
            c = signed_distance(ref, q, ob)
            w[i] = max(w[i], abs(predicted_deflection(ref, th[k], thd[k], thdd[k], c.link,
                                                      c.station)))
    del model
    return np.array([influence_distance(cfg["d0"], wi) for wi in w])


def _fixed_base_arm(cfg: dict[str, Any]) -> FlexArm:
    """The study's flexible links with rigid joints on a fixed base at joint 1 (base frame)."""
    import dataclasses

    from flexdyn.studies.s2 import model

    sk = dataclasses.replace(model.skeleton(cfg), base=(0.0, 0.0, 0.0))
    return FlexArm(sk, [0, 1], n_modes=cfg["n_modes"], gravity=None)


def plan_report(arm: FlexArm, cfg: dict[str, Any], obstacles: Sequence[Obstacle]) -> dict:
    """Whether the spheres of influence change the plan: the clearance of the undeformed arm
    along the reference joint path to each obstacle against its influence distance. Where
    every clearance exceeds its influence distance the clearance tasks are inactive all along
    and the task-priority plan is the reference path itself (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The study's flexible arm.
    cfg : dict
        The ``[s2]`` table.
    obstacles : sequence of Obstacle
        The scene's obstacles.
    """
    ref = _fixed_base_arm(cfg)
    _, th, _, _ = plan_samples(cfg, 41)
    r = cfg["link_radius"]
    clear = np.full(len(obstacles), np.inf)
    for k in range(len(th)):
        q, _ = ref.configure(np.concatenate([th[k], np.zeros(ref.nd)]))
        for i, ob in enumerate(obstacles):
            clear[i] = min(clear[i], signed_distance(ref, q, ob, r).distance)
    soi = influence_distances(arm, cfg, obstacles)
    active = bool(np.any(clear < soi))
    out: dict = {"plan_soi_active": active, "plan_is_reference": not active}
    for k, (c, d) in enumerate(zip(clear, soi, strict=True), start=1):
        out[f"plan_clearance_o{k}_m"] = float(c)
        out[f"plan_influence_o{k}_m"] = float(d)
    return out
