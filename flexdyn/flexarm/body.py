"""The closed-form (minimal-coordinate) flexible arm as a body of the planar assembly.

A :class:`ClosedFormBody` wraps a :class:`~flexdyn.flexarm.closed_form.ClosedFormArm`
(De Luca & Siciliano, "Closed-form dynamic model of planar multilink lightweight robots",
IEEE Trans. SMC 21(4), 1991) behind the :class:`~flexdyn.assembly.planar.Body` interface:
coordinates q = nu = (theta, delta, q_m) (n_nu,), velocities v = nud, and

    M(q) = B(nu),     bias(q, v) = H(nu, nud) + K nu + D nud        (M a + bias = Q),

so that the arm's joint torques tau (nj,) [N m] enter as the generalised force Q = E tau
(:attr:`input_map`). Attachment points are the links' tips: ``"tip"`` (the last link),
``"link<i>"`` (1-based, e.g. ``"link1"``: the tip of link 1, where joint 2 sits) or the
0-based link index; each gives the tip pose (x, y, angle incl. the end slope) [m, m, rad] in
world axes, its Jacobian (3, n_nu) and its velocity-product acceleration Jdot v (3,), from the
same compiled kernel as B and H (:meth:`ClosedFormArm.tip_kinematics`). Flexible joints
(Spong's model, motor coordinates q_m in nu) are carried over unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from flexdyn.assembly.planar import Body
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.model import FlexArm

Array = NDArray[np.float64]

__all__ = ["ClosedFormBody"]


class ClosedFormBody(Body):
    """A :class:`ClosedFormArm` as a planar assembly body (module docstring).

    Parameters
    ----------
    name: the body's name in the assembly.
    arm: a :class:`FlexArm` (coupling "full") or an already built :class:`ClosedFormArm`.
    """

    def __init__(self, name: str, arm: FlexArm | ClosedFormArm) -> None:
        self.name = name
        self.cf = arm if isinstance(arm, ClosedFormArm) else ClosedFormArm(arm)
        self.nv = self.cf.n_nu
        self.input_map = self.cf.E
        self._zero = np.zeros(self.nv)

    # ---- points ------------------------------------------------------------------------------
    def resolve_point(self, point: object) -> int:
        nj = self.cf.nj
        if point == "tip":
            return nj - 1
        if isinstance(point, str) and point.startswith("link") and point[4:].isdigit():
            k = int(point[4:]) - 1
        elif isinstance(point, int | np.integer) and not isinstance(point, bool):
            k = int(point)
        else:
            k = -1
        if not 0 <= k < nj:
            valid = ["tip"] + [f"link{i + 1}" for i in range(nj)]
            raise NonPhysicalError(f"{self.name}: unknown point {point!r}, expected one of "
                                   f"{valid} or a link index 0..{nj - 1}", name="point",
                                   expected=valid, got=point)
        return k

    def check_point(self, point: object) -> None:
        self.resolve_point(point)

    def point_pose(self, q, point):
        P, _, _ = self.cf.tip_kinematics(q, self._zero)
        return P[self.resolve_point(point)].copy()

    def point_jacobian(self, q, point):
        _, J, _ = self.cf.tip_kinematics(q, self._zero)
        return J[self.resolve_point(point)].copy()

    def point_bias(self, q, v, point):
        _, _, A = self.cf.tip_kinematics(q, v)
        return A[self.resolve_point(point)].copy()

    # ---- dynamics ----------------------------------------------------------------------------
    def mass(self, q):
        return self.cf.mass(q).copy()

    def bias(self, q, v):
        _, h = self.cf.terms(q, v)
        return h + self.cf.K @ np.asarray(q, float) + self.cf.D @ np.asarray(v, float)

    def terms(self, q: Array, v: Array, points: Sequence[object]
              ) -> tuple[Array, Array, list[tuple]]:
        """(M, bias, [(pose, J, Jdot v) per point]) from one kernel call."""
        ks = [self.resolve_point(p) for p in points]
        P, J, A = self.cf.tip_kinematics(q, v)
        M = self.cf.M.copy()
        b = self.cf.h + self.cf.K @ np.asarray(q, float) + self.cf.D @ np.asarray(v, float)
        return M, b, [(P[k].copy(), J[k].copy(), A[k].copy()) for k in ks]

    def linear_forces(self) -> tuple[Array, Array]:
        return self.cf.K, self.cf.D

    def kinetic_energy(self, q, v):
        return self.cf.energies(q, v)[0]

    def potential_energy(self, q):
        return self.cf.energies(q, self._zero)[1]

    def dissipation_power(self, q, v):
        v = np.asarray(v, float)
        return float(v @ (self.cf.D @ v))
