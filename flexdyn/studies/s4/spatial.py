"""The two-link arm as a space frame (study S4, group ``spatial``): both links as straight
strips in the X-Y plane, joint 1 clamped, joint 2 locked at theta2, meshed with space-frame
elements (:class:`flexdyn.beam.frame.SpaceFrame`), so that bending in the arm's plane, bending
out of it and torsion appear together; each mode is labelled by where its kinetic energy lies.
"""

from __future__ import annotations

import math

import numpy as np

from flexdyn.beam.frame import FrameMember, SpaceFrame
from flexdyn.flexarm import Skeleton

__all__ = ["classify_modes", "two_link_frame"]

Array = np.ndarray


def two_link_frame(sk: Skeleton, theta2: float, n_elements: int = 8, bodies: bool = False
                   ) -> SpaceFrame:
    """The arm of ``sk`` at theta = (0, theta2) as a frame clamped at joint 1.

    Parameters
    ----------
    sk : Skeleton
        A two-link skeleton whose links carry frame-kind beam data (EIy, GJ, rhoIp).
    theta2 : float
        Elbow angle [rad].
    n_elements : int
        Elements per link.
    bodies : bool
        Lump hub 2 and the payload at their nodes (in-plane izz; the out-of-plane inertias
        taken equal to it) instead of bare strips.
    """
    l1, l2 = sk.links
    tip = np.array([l1.length + l2.length * math.cos(theta2), l2.length * math.sin(theta2), 0.0])
    nodes = np.array([[0.0, 0.0, 0.0], [l1.length, 0.0, 0.0], tip])
    members = [FrameMember(0, 1, l1.beam, n_elements), FrameMember(1, 2, l2.beam, n_elements)]
    lumped = {}
    if bodies:
        for node, part in ((1, l2.hub), (2, l2.tip)):
            if part is not None and part.m > 0:
                lumped[node] = (part.m, part.izz * np.eye(3))
    return SpaceFrame(nodes, members, clamped=(0,), bodies=lumped)


def classify_modes(frame: SpaceFrame, modes: Array) -> list[str]:
    """Label each mode by where its kinetic energy phi^T M phi lies, split dof by dof as
    phi_i (M phi)_i: ``"in_plane"`` (u_X, u_Y, theta_Z) when that share exceeds the rest; else
    ``"torsion"`` when the rotations theta_X, theta_Y (the twist of members lying in the X-Y
    plane; the consistent bending mass gives them a few percent in a bending mode) outweigh the
    out-of-plane translation u_Z, and ``"out_of_plane"`` otherwise.

    Parameters
    ----------
    frame : SpaceFrame
        The frame (all members in the X-Y plane).
    modes : ndarray, shape (N, 6, n)
        Mode shapes from :meth:`SpaceFrame.modes`.
    """
    Mfull = np.zeros((6 * frame.n_nodes,) * 2)
    Mfull[np.ix_(frame.free, frame.free)] = frame.M
    out = []
    for c in range(modes.shape[2]):
        v = modes[:, :, c]
        e = (Mfull @ v.reshape(-1)).reshape(frame.n_nodes, 6) * v
        in_plane = float(np.sum(e[:, [0, 1, 5]]))
        w, rot = float(np.sum(e[:, 2])), float(np.sum(e[:, [3, 4]]))
        if in_plane >= w + rot:
            out.append("in_plane")
        else:
            out.append("torsion" if rot > w else "out_of_plane")
    return out
