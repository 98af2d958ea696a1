"""The S0 study's plant set-up: where its two arms stand (:data:`S0_LAYOUT`) and the slow
(rigid-object) model of the two S0 arms holding the beam (:func:`s0_model`, S0 eq. 12-13), also
the plant of the S3 study. S0's layout and beam numbers are written once, in the base scenario
file ``flexdyn/scenarios/_s0-system.toml`` (the shipped S0 and S3 files extend it); this module
reads them from there (tests/test_s0_numbers_once.py)."""

from __future__ import annotations

import math
import tomllib
from typing import Any

from flexdyn.assembly.object_space import DualArmLayout, Grasp, ObjectSpaceModel
from flexdyn.errors import check_positive
from flexdyn.rigid.robots import load_arm
from flexdyn.scenarios import shipped_dir

__all__ = ["S0_BASE_FILE", "S0_BEAM_LENGTH", "S0_BEAM_MASS", "S0_LAYOUT", "s0_model"]

S0_BASE_FILE = shipped_dir() / "_s0-system.toml"
"""The base scenario file that holds S0's arms, layout and beam."""


def _base() -> dict[str, Any]:
    with open(S0_BASE_FILE, "rb") as f:
        return tomllib.load(f)


_BASE = _base()
S0_BEAM_MASS: float = float(_BASE["object"]["mass"])
"""Mass of S0's beam (S0 Table 2; ``[object] mass`` of the base file), kg."""
S0_BEAM_LENGTH: float = float(_BASE["object"]["length"])
"""Length of S0's beam and span of the grasps (S0 Table 2; ``[object] length``), m."""

S0_LAYOUT = DualArmLayout(bases=tuple((r["base"]["xyz"][0], r["base"]["xyz"][1],
                                        r["base"]["rpy"][2]) for r in _BASE["robots"]),
                          elbows=("up", "down"))
"""S0 placement chosen by this project (S0 gives only "bases 1 m apart", open point 2).

Bases at (-0.5, -0.26) and (+0.5, -0.26) m; the right arm is the left one turned by pi about z
(so both reach inwards); the left arm's elbow is "up" and the right arm's "down", which puts
both elbows OUTSIDE the shoulder-to-wrist lines (mirror-symmetric postures). Grasps: the beam
ends p = (-/+ L/2, 0) with angle offsets 0 (left ee along the beam) and pi (right ee pointing
back along the beam).

Why y_b = -0.26 m: along S0's desired path X_d = (0.1 sin t, 0.1 cos t + 0.1, 0) the wrist points
run on circles of radius 0.1 m whose centres lie 0.145 m inside and 0.1 - y_b above each base;
|det J_i| = l1 l2 |sin q2| is largest at the wrist distance sqrt(l1^2 + l2^2) = 0.396 m
(|q2| = 90 deg), and y_b = -0.26 puts the circle centres 0.388 m from the bases, so the wrist
distance stays in [0.288, 0.488] m. Measured over the path (721 samples) and X(0) = (0, 0, 0.1):
min |det J_i| = 0.0669 m^2 on the path (85 % of the maximum l1 l2 = 0.0783 m^2) and 0.0658 m^2
at X(0) (y_b = -0.26 maximises the smaller of the two within 5 mm); 59 <= |q2| <= 123 deg; every
wrist point at least 0.071 m inside the reach annulus [|l1 - l2|, l1 + l2] = [0.02, 0.56] m
(:func:`flexdyn.assembly.object_space.workspace_margin`);
every joint angle at least 0.83 rad away from the URDF limits +-pi.
Checked in tests/test_object_space.py.
"""


def s0_model(layout: DualArmLayout = S0_LAYOUT, *, mass: float = S0_BEAM_MASS,
             length: float = S0_BEAM_LENGTH, inertia: float | None = None,
             gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)) -> ObjectSpaceModel:
    """S0's two ``s0_arm`` arms (Table 1) placed by ``layout`` holding a rigid beam of mass
    ``mass`` (S0 Table 2: 0.68 kg) and length ``length`` (0.45 m) at its ends, grasps
    p = (-/+ L/2, 0) with angle offsets (0, pi); ``inertia`` defaults to m L^2 / 12 (S3's M_rd).
    This is the slow (rigid-object) model of S0 and the plant of S3."""
    length = check_positive("length", length)
    mass = check_positive("mass", mass)
    inertia = mass * length ** 2 / 12.0 if inertia is None else inertia
    arms = [load_arm("s0_arm", base=layout.base_se3(i), name=f"s0_arm_{i + 1}", gravity=gravity)
            for i in range(2)]
    grasps = (Grasp((-0.5 * length, 0.0), 0.0), Grasp((0.5 * length, 0.0), math.pi))
    return ObjectSpaceModel(arms, grasps, mass, inertia, elbows=layout.elbows)
