"""A flexible arm on its compiled minimal-coordinate model under a joint feedback law, as a
system for :func:`flexdyn.sim.integrators.integrate`.

B(nu) nudd + H(nu, nud) + K nu + D nud = E tau (De Luca & Siciliano, 1991, "Closed-form
dynamic model of planar multilink lightweight robots", IEEE Trans. SMC 21(4)), with
nu = (theta, delta, q_m) and tau = law(t, theta, thetadot) [N m] from the joint angles theta
and rates the hub encoders measure [rad, rad/s]. A law with ``latch(t, theta, thetadot)`` (a
sampled law, :class:`flexdyn.control.sampled.ZeroOrderHold`) is latched at the start of every
step; any other law is evaluated at every integrator stage. State x = (nu, nud, W_in, W_diss):
the input work W_in' = (E tau) . nud and the dissipated energy W_diss' = nud . D nud are
integrated with it (energy bookkeeping).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm.closed_form import ClosedFormArm

__all__ = ["ClosedFormLoop"]

Array = np.ndarray


class ClosedFormLoop:
    """:class:`ClosedFormArm` + ``law(t, theta, thetadot) -> tau (nj,)`` (module docstring).

    Parameters
    ----------
    cf : ClosedFormArm
        The plant.
    law : callable
        The joint torque law [N m].
    """

    def __init__(self, cf: ClosedFormArm, law: Callable[[float, Array, Array], Array]) -> None:
        if not callable(law):
            raise NonPhysicalError(f"law: expected a callable law(t, theta, thetadot), got "
                                   f"{type(law).__name__}", name="law", expected="callable",
                                   got=type(law).__name__)
        self.cf, self.law, self.n = cf, law, cf.n_nu
        if callable(getattr(law, "latch", None)):
            self.begin_step = self._latch
        self.units = {"theta": "rad", "thetadot": "rad/s", "delta": "modal", "tau": "N m",
                      "tip_deflection": "m", "tip_x": "m", "tip_y": "m",
                      "kinetic_energy": "J", "potential_energy": "J", "work_in": "J",
                      "work_diss": "J"}

    def initial_state(self, theta0: Array, thetadot0: Array | None = None) -> Array:
        """x0 at rest in the elastic coordinates, joints at theta0 [rad] (rates thetadot0)."""
        x = np.zeros(2 * self.n + 2)
        nj = self.cf.nj
        x[:nj] = theta0
        if thetadot0 is not None:
            x[self.n:self.n + nj] = thetadot0
        return x

    def _latch(self, t: float, x: Array) -> None:
        nj = self.cf.nj
        self.law.latch(t, x[:nj].copy(), x[self.n:self.n + nj].copy())

    def torque(self, t: float, x: Array) -> Array:
        """tau [N m] at (t, x)."""
        nj = self.cf.nj
        return np.asarray(self.law(t, x[:nj].copy(), x[self.n:self.n + nj].copy()), float)

    def rhs(self, t: float, x: Array) -> Array:
        """dx/dt."""
        n = self.n
        nu, nud = x[:n], x[n:2 * n]
        tau = self.torque(t, x)
        a = self.cf.accelerations(nu, nud, tau)
        return np.concatenate([nud, a, [float((self.cf.E @ tau) @ nud),
                                        float(nud @ (self.cf.D @ nud))]])

    def outputs(self, t: float, x: Array) -> dict[str, Array]:
        """Channels: theta, thetadot, delta, tau, tip deflections (root frames), the last
        link's tip position, energies and work."""
        n, nj, nd = self.n, self.cf.nj, self.cf.nd
        nu, nud = x[:n], x[n:2 * n]
        T, V = self.cf.energies(nu, nud)
        P, _, _ = self.cf.tip_kinematics(nu, nud)
        tip = np.asarray(P)[-1]
        return {"theta": x[:nj].copy(), "thetadot": x[n:n + nj].copy(),
                "delta": x[nj:nj + nd].copy(), "tau": self.torque(t, x),
                "tip_deflection": self.cf.tip_deflections(nu),
                "tip_x": np.array(tip[0]), "tip_y": np.array(tip[1]),
                "kinetic_energy": np.array(T), "potential_energy": np.array(V),
                "work_in": np.array(x[2 * n]), "work_diss": np.array(x[2 * n + 1])}
