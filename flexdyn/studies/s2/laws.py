"""Study-only laws of S2: the piezoelectric LQG of the orbiting arm, designed with the platform
held, and its switch-on near the end of the manoeuvre."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.control.arm_lqg import ArmLQG
from flexdyn.flexarm import FlexArm

Array = NDArray[np.float64]

__all__ = ["PlatformHeldLQG", "SwitchedVoltage", "saturation_gain"]


class PlatformHeldLQG(ArmLQG):
    """:class:`~flexdyn.control.arm_lqg.ArmLQG` designed on the fixed-base twin of the plant
    (:func:`flexdyn.studies.s2.model.fixed_base_twin`: the same links, joints and patches, the
    platform held) and measuring the plant's own sensor charges. The charges are C_p eta, the
    modal coordinates of the links, which the twin and the plant share; the voltages go to the
    same patches in the same order.

    Parameters
    ----------
    plant : FlexArm
        The arm on its platform (with the patches).
    design : FlexArm
        Its fixed-base twin.
    *args, **kwargs :
        As :class:`~flexdyn.control.arm_lqg.ArmLQG` after the arm.
    """

    def __init__(self, plant: FlexArm, design: FlexArm, *args: Any, **kwargs: Any) -> None:
        self.plant = plant
        super().__init__(design, *args, **kwargs)

    def measurement(self, x: ArrayLike) -> Array:
        """Sensor charges about the design equilibrium (n_sensors,) [C] at the plant state x.

        Parameters
        ----------
        x : array_like
            The plant's state (q first).
        """
        q = np.asarray(x, float)[:self.plant.nv]
        return self.plant.patch_charges(q)[list(self.model.sensors)] - self.model.charge0


class SwitchedVoltage:
    """A sampled voltage law switched on at ``t_on`` [s]: zero voltages before, the law
    (sampled from its first sample at or after t_on, its estimate starting at zero) after.

    Parameters
    ----------
    law : ArmLQG
        The voltage law (``latch`` and ``__call__``).
    t_on : float
        Switch-on time [s].
    n : int
        Number of patches.
    """

    def __init__(self, law: ArmLQG, t_on: float, n: int) -> None:
        self.law, self.t_on = law, float(t_on)
        self._zero = np.zeros(n)

    def latch(self, t: float, x: ArrayLike) -> None:
        """Latch the law once it is on.

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The state.
        """
        if t >= self.t_on - 1e-12:
            self.law.latch(t, x)

    def __call__(self, t: float, x: ArrayLike) -> Array:
        """Voltages (n,) [V].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The state.
        """
        return self.law(t, x) if t >= self.t_on - 1e-12 else self._zero


def saturation_gain(ratio: float) -> float:
    """Describing-function gain of a symmetric saturation at L for a sinusoid of amplitude
    A = ratio L (Gelb & Vander Velde, *Multiple-Input Describing Functions*, 1968):
    N = (2 / pi) (asin(1 / r) + sqrt(1 - 1 / r^2) / r) for r > 1, else 1.

    Parameters
    ----------
    ratio : float
        r = A / L (>= 0).
    """
    if ratio <= 1.0:
        return 1.0
    a = 1.0 / ratio
    return (2.0 / math.pi) * (math.asin(a) + a * math.sqrt(1.0 - a * a))
