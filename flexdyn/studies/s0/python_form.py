"""The ``s0-passive`` scenario written with the public Python objects only.

Two S0 arms (``urdf/s0_arm.urdf``) welded to the ends of the S0 aluminium beam (0.45 m,
rect 0.056 x 0.01 m, E = 71 GPa, rho = 2700 kg/m^3), a Craig-Bampton basis of 16 elements with
two modes, gravity along -y, released at rest with the beam horizontal and undeformed at
X = (0, 0.1, 0) m; the chain closed by planar IK of each grip. The numbers are those of the
study's base file ``flexdyn/scenarios/_s0-system.toml`` (Samewoi et al., "Computed Torque and
Velocity Feedback Control of Cooperative Manipulators Handling a Flexible Beam", S0 in
``docs/references.md``); ``tests/test_public_api.py`` checks that this system reproduces
``flexdyn run s0-passive`` to round-off, and the documentation shows the two side by side.
"""

from __future__ import annotations

import numpy as np

import flexdyn as fd

__all__ = ["s0_passive_in_python"]


def s0_passive_in_python() -> tuple[fd.AssemblySystem, np.ndarray, fd.FloatingBeam]:
    """Build the ``s0-passive`` system in Python.

    Returns
    -------
    system : AssemblySystem
        The planar assembly (two arms, one floating-frame beam, two welds) with projection onto
        the welds after every step.
    q0 : ndarray, shape (nv,)
        Closed initial configuration: arm joint angles [rad] from IK, beam pose (x, y, theta)
        [m, m, rad] = (0, 0.1, 0) and modal coordinates zero.
    beam : FloatingBeam
        The beam body's model (its basis and attachment points "left", "mid", "right").
    """
    g = (0.0, -9.81, 0.0)  # gravity [m/s^2], world frame
    L = 0.45  # beam length [m]
    arms = {name: fd.load_arm("s0_arm", base=(xyz, (0.0, 0.0, yaw)), name=name, ee_frame="ee",
                              gravity=g)
            for name, xyz, yaw in (("left", (-0.5, -0.26, 0.0), 0.0),
                                   ("right", (0.5, -0.26, 0.0), np.pi))}
    seeds = {"left": [1.956, -1.612, -0.345], "right": [-1.956, 1.612, 0.345]}  # elbow branch
    props = fd.BeamProperties.from_material(L, fd.Material(E=71e9, rho=2700.0),
                                            fd.Section.parse("rect:0.056x0.01"))
    basis = fd.CraigBamptonBasis(props, 16, fixed=[(0.0, "v"), (L, "v")],
                                 interface=[(0.0, "theta"), (L, "theta")], n_modes=2)
    beam = fd.FloatingBeam(basis, s_ref=L / 2, s_origin=L / 2, gravity=g[:2],
                           points={"left": 0.0, "mid": L / 2, "right": L})
    grips = [fd.Attachment("left_grip", "weld", "left", "ee", "beam", "left", 0.0),
             fd.Attachment("right_grip", "weld", "right", "ee", "beam", "right", np.pi)]
    asm = fd.Assembly([fd.ArmBody(arms["left"]), fd.ArmBody(arms["right"]),
                       fd.FlexBody("beam", beam)], grips)
    q = np.zeros(asm.nv)
    q[asm.slices["beam"]][:3] = [0.0, 0.1, 0.0]  # beam horizontal, undeformed
    for att in grips:  # close the chain: planar IK of each grip, seeded on its elbow branch
        target = asm.by_name["beam"].point_pose(q[asm.slices["beam"]], att.point2).copy()
        target[2] += att.angle_offset
        sl = asm.slices[att.body1]
        q[sl] = fd.solve_ik(arms[att.body1], asm.by_name[att.body1].data, "ee", target,
                            np.array(seeds[att.body1]), planar=True, tol=1e-13, max_iter=500).q
    return fd.AssemblySystem(asm, projection=True), q, beam
