"""Configuration-dependent natural frequencies of a planar two-link flexible arm (study S4,
group ``frequency_map``).

The arm is linearised about its static equilibrium at joint angles theta
(:func:`flexdyn.flexarm.frequencies`): with the joints locked the actuated coordinates are held
and the elastic coordinates eta obey B_ee eta_dd + K_ee eta = 0; with the joints free the hub
torques are zero and the joint rates join the eigenproblem, whose rigid-body (zero) roots are
dropped. Frequencies f = sqrt(lambda) / (2 pi) [Hz], ascending. In a horizontal plane (no
gravity) theta1 does not change them, so a map is a function of theta2 alone.

The models compared are assumed modes (clamped-free bases carrying the mass and inertia of what
each link holds: Meirovitch, 1967, *Analytical Methods in Vibrations*, ch. 7; the S4 thesis
uses the same bases) and FEM (Hermite cubic elements, the lowest modes of each clamped link as
its basis: Przemieniecki, 1968, *Theory of Matrix Structural Analysis*, ch. 11).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from flexdyn.flexarm import FlexArm, Skeleton, frequencies

__all__ = ["FrequencyMap", "frequency_map", "payload_table", "self_weight_frequency",
           "with_payload"]

Array = np.ndarray


@dataclasses.dataclass(frozen=True)
class FrequencyMap:
    """First ``n`` frequencies of two models of one arm over a list of configurations.

    Attributes
    ----------
    theta2 : ndarray, shape (k,)
        Elbow angles [rad] (theta1 = 0).
    f_amm_hz, f_fem_hz : ndarray, shape (k, n)
        Ascending frequencies [Hz] of the assumed-modes and the FEM model.
    """

    theta2: Array
    f_amm_hz: Array
    f_fem_hz: Array

    @property
    def max_rel(self) -> float:
        """max |f_amm / f_fem - 1| over every configuration and frequency."""
        return float(np.max(np.abs(self.f_amm_hz / self.f_fem_hz - 1.0)))


def _elastic(arm: FlexArm, theta: Array, joints: str, n: int) -> Array:
    """First n ascending elastic frequencies [Hz]; rigid-body roots dropped (joints free)."""
    f = np.sort(frequencies(arm, theta, joints=joints, n=None))
    if joints == "free":
        f = f[np.abs(f) > 1e-6 * max(1.0, float(np.max(np.abs(f))))]
    if f.size < n:
        raise ValueError(f"frequency map: expected {n} elastic frequencies, got {f.size}")
    return f[:n]


def frequency_map(amm: FlexArm, fem: FlexArm, theta2: Sequence[float], joints: str = "locked",
                  n: int = 4) -> FrequencyMap:
    """Frequencies of ``amm`` and ``fem`` at theta = (0, theta2_k) for every k.

    Parameters
    ----------
    amm, fem : FlexArm
        The same arm modelled two ways (gravity None: horizontal plane).
    theta2 : sequence of float, shape (k,)
        Elbow angles [rad].
    joints : str
        ``"locked"`` or ``"free"``.
    n : int
        Frequencies per configuration.
    """
    th = np.asarray(theta2, float)
    fa = np.array([_elastic(amm, np.array([0.0, t]), joints, n) for t in th])
    ff = np.array([_elastic(fem, np.array([0.0, t]), joints, n) for t in th])
    return FrequencyMap(th, fa, ff)


def with_payload(sk: Skeleton, mass: float) -> Skeleton:
    """The skeleton with the last link's tip body scaled to ``mass`` [kg] at the same radius of
    gyration (izz proportional to the mass); ``mass = 0`` removes it."""
    last = sk.links[-1]
    if last.tip is None or last.tip.m <= 0.0:
        raise ValueError("payload table: expected a tip body on the last link of the URDF")
    tip = dataclasses.replace(last.tip, m=float(mass), izz=last.tip.izz * float(mass) / last.tip.m)
    links = sk.links[:-1] + (dataclasses.replace(last, tip=tip),)
    return dataclasses.replace(sk, links=links)


def payload_table(sk: Skeleton, masses: Sequence[float], n_modes: int = 4, n: int = 2,
                  method: str = "amm", n_elements: int = 16) -> Array:
    """First ``n`` frequencies [Hz] of the last link clamped at its joint (earlier links rigid,
    joints locked) carrying a payload of each mass in ``masses`` (:func:`with_payload`).

    Returns
    -------
    ndarray, shape (len(masses), n)
    """
    rows = []
    last = len(sk.links) - 1
    for m in masses:
        arm = FlexArm(with_payload(sk, m), [last], method=method, n_modes=n_modes,
                      n_elements=n_elements, gravity=None)
        rows.append(_elastic(arm, np.zeros(len(sk.links)), "locked", n))
    return np.array(rows)


def self_weight_frequency(sk: Skeleton, link: int, load_parameter: float, n_modes: int = 4
                          ) -> tuple[float, float, float]:
    """First frequency [Hz] of one bare link of ``sk`` (no hub, no tip body), clamped at its
    joint and vertical under gravity g = 9.81 m/s^2, with its EI scaled so that the self-weight
    parameter q L^3 / EI (q = rho A g) equals ``|load_parameter|``: standing (pointing up,
    compressed by its weight) for a positive value, hanging for a negative one.

    The weight enters through the floating-frame model's foreshortening (geometric stiffness
    -+ q integral (L - x) phi_i' phi_j' dx): the heavy column of Greenhill (1881), buckling at
    q L^3 / EI = 7.837 (Timoshenko & Gere, 1961, *Theory of Elastic Stability*, sec. 2.13).

    Returns
    -------
    (f_gravity_hz, f_no_gravity_hz, stiffness_scale)
    """
    lk = sk.links[link]
    if lk.beam is None:
        raise ValueError(f"self-weight frequency: link {link} has no beam data")
    bare = dataclasses.replace(lk, hub=None, tip=None)
    one = dataclasses.replace(sk, links=(bare,))
    g = 9.81
    scale = lk.beam.rhoA * g * lk.length ** 3 / (abs(load_parameter) * lk.beam.EIz)
    theta = np.array([math.pi / 2 if load_parameter > 0 else -math.pi / 2])
    kw = {"method": "amm", "n_modes": n_modes, "stiffness_scale": scale}
    f_g = _elastic(FlexArm(one, [0], gravity=(0.0, -g), **kw), theta, "locked", 1)[0]
    f_0 = _elastic(FlexArm(one, [0], gravity=None, **kw), theta, "locked", 1)[0]
    return float(f_g), float(f_0), scale
