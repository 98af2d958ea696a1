"""Rigid base platforms for planar assemblies: inertial (free-floating) or in a circular orbit.

Axes (stated once here, used by every orbital term of the package). The plane of motion is the
orbit plane. The orbiting frame is Hill's local-vertical local-horizontal frame of a circular
orbit of rate n [rad/s]: x radial (away from the Earth), y along-track (the orbital velocity),
z the orbit normal; it rotates at +n about z. With no orbit the same axes are inertial. The
platform's body axes are a (its long axis, body x), t (body y, in the plane) and p (body z, the
orbit normal); its principal inertias are I_a, I_t, I_p about them. The pitch theta is the
angle from the frame's x axis to the body's a axis, about z (positive counter-clockwise).

Gravity gradient (Hughes, *Spacecraft Attitude Dynamics*, 1986, ch. 8; Kaplan, *Modern
Spacecraft Dynamics and Control*, 1976): the torque on a rigid body at the orbit's reference
point is 3 n^2 r x (I r) (r the radial unit vector); in the plane

    I_p theta'' = -3 n^2 (I_t - I_a) sin(theta) cos(theta) + u,             (1)

u the pitch control moment [N m]. The radial equilibrium theta = 0 is stable when I_t > I_a
(long axis radial); theta = pi/2 (long axis along the orbital velocity) is unstable: the
linearisation about it has eigenvalues +-n sqrt(3 (I_t - I_a) / I_p).

Libration period (closed form, :func:`libration_period`). With psi = 2 theta, (1) with u = 0 is
the pendulum psi'' = -w0^2 sin(psi), w0^2 = 3 n^2 (I_t - I_a) / I_p; from rest at theta_0 the
pendulum amplitude is psi_0 = 2 theta_0 and its period is 4 K(k) / w0 with the modulus
k = sin(psi_0 / 2) = sin(theta_0), so

    T = (2 pi / w0) (2 / pi) K(m),   m = k^2 = sin^2(theta_0)                  (2)

(K the complete elliptic integral of the first kind in the PARAMETER m, as
``scipy.special.ellipk`` takes it).

Translation (``translation=True``): the platform's centre of mass moves in the plane too.
In orbit it obeys Hill's (Clohessy-Wiltshire) equations relative to the reference point,
m (x'' - 2 n y' - 3 n^2 x) = f_x, m (y'' + 2 n x') = f_y; the Coriolis part is gyroscopic (no
work). In the orbiting frame the per-unit-mass effective potential (tidal + centrifugal) is
-3/2 n^2 x^2 (Hill); integrated over the platform it gives

    V = -3/2 n^2 m x_c^2 + 3/2 n^2 (I_t - I_a) sin^2(theta) + const,           (3)

so kinetic energy relative to the orbiting frame plus V is the Jacobi integral. Without an
orbit (n = None) the platform is free-floating: no external force or moment.

Pitch only (``translation=False``): the centre of mass stays at the frame origin (the orbit's
reference point): q = (theta,), the idealisation of a platform much heavier than what it
carries (the reaction forces are taken by the orbit).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.assembly.planar import Body
from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative, check_positive

Array = NDArray[np.float64]

__all__ = ["Platform2D", "orbit_rate", "libration_period", "pitch_stiffness"]


class _Offset(NamedTuple):
    """A resolved point: offset (2,) [m] in the body axes and angle [rad]."""

    p: Array
    angle: float


def orbit_rate(period: float) -> float:
    """Mean motion n = 2 pi / period [rad/s] of a circular orbit.

    Parameters
    ----------
    period : float
        Orbit period [s] (> 0).

    Returns
    -------
    float
        n [rad/s].
    """
    return 2.0 * math.pi / check_positive("period", period)


def pitch_stiffness(n: float, inertia_axial: float, inertia_transverse: float,
                    inertia_pitch: float) -> float:
    """w0^2 = 3 n^2 (I_t - I_a) / I_p [rad^2/s^2] of the pitch equation (1) about theta = 0.

    Parameters
    ----------
    n : float
        Orbit rate [rad/s].
    inertia_axial, inertia_transverse, inertia_pitch : float
        I_a, I_t, I_p [kg m^2] (module docstring).

    Returns
    -------
    float
        w0^2; negative when the radial long axis is unstable (I_t < I_a).
    """
    return 3.0 * n * n * (inertia_transverse - inertia_axial) / inertia_pitch


def libration_period(n: float, inertia_axial: float, inertia_transverse: float,
                     inertia_pitch: float, amplitude: float) -> float:
    """Exact pitch libration period (2) [s] from rest at the pitch ``amplitude``.

    Parameters
    ----------
    n : float
        Orbit rate [rad/s].
    inertia_axial, inertia_transverse, inertia_pitch : float
        I_a, I_t, I_p [kg m^2] (I_t > I_a: a stable radial equilibrium).
    amplitude : float
        theta_0 [rad], 0 <= |theta_0| < pi/2.

    Returns
    -------
    float
        T = 2 pi / w0 (2 / pi) K(sin^2 theta_0) [s].
    """
    from scipy.special import ellipk

    w2 = pitch_stiffness(n, inertia_axial, inertia_transverse, inertia_pitch)
    if not w2 > 0.0:
        raise NonPhysicalError("libration_period: expected I_t > I_a (a stable radial "
                               f"equilibrium), got I_t - I_a = "
                               f"{inertia_transverse - inertia_axial:g}", name="inertia",
                               expected="I_t > I_a", got=inertia_transverse - inertia_axial)
    if not abs(amplitude) < 0.5 * math.pi:
        raise NonPhysicalError(f"libration_period: expected |amplitude| < pi/2, got {amplitude}",
                               name="amplitude", expected="< pi/2", got=amplitude)
    w0 = math.sqrt(w2)
    return 2.0 * math.pi / w0 * (2.0 / math.pi) * float(ellipk(math.sin(amplitude) ** 2))


class Platform2D(Body):
    """A rigid platform as a planar assembly body (module docstring for axes and equations).

    Coordinates: q = (theta,) (``translation=False``: centre of mass fixed at the frame origin)
    or q = (x, y, theta) of the centre of mass [m, m, rad] in the orbiting (or inertial) frame.
    M = diag(m, m, I_p) (or (I_p,)); the bias holds the gravity-gradient torque (1) and, with
    translation, Hill's terms; ``potential_energy`` is (3). Points are named offsets
    (px, py[, angle]) [m, m, rad] in the body axes (a, t), or such offsets themselves.

    Parameters
    ----------
    mass : float
        m [kg] (> 0).
    inertia_axial : float
        I_a [kg m^2] about the long axis a (>= 0).
    inertia_transverse : float
        I_t [kg m^2] about the in-plane transverse axis t (>= 0).
    inertia_pitch : float
        I_p [kg m^2] about the orbit normal (> 0).
    orbit_rate : float, optional
        n [rad/s] of the circular orbit (:func:`orbit_rate` from a period); None: inertial
        frame (free-floating).
    translation : bool
        Free translation of the centre of mass in the plane.
    points : mapping of str to tuple, optional
        Named offsets {name: (px, py[, angle])} in the body axes.
    name : str
        Label of the body.
    """

    def __init__(self, mass: float, inertia_axial: float, inertia_transverse: float,
                 inertia_pitch: float, *, orbit_rate: float | None = None,
                 translation: bool = False, points: dict | None = None,
                 name: str = "platform") -> None:
        self.name = name
        self.mass_kg = check_positive("mass", mass)
        self.inertia_axial = check_nonnegative("inertia_axial", inertia_axial)
        self.inertia_transverse = check_nonnegative("inertia_transverse", inertia_transverse)
        self.inertia_pitch = check_positive("inertia_pitch", inertia_pitch)
        self.orbit_rate = None if orbit_rate is None else check_positive("orbit_rate",
                                                                         orbit_rate)
        self.translation = bool(translation)
        self.nv = 3 if self.translation else 1
        self.pitch_index = self.nv - 1
        self._pts: dict[str, _Offset] = {}
        for k, p in (points or {}).items():
            self._pts[k] = self._parse(p)
        if self.translation:
            self._M = np.diag([self.mass_kg, self.mass_kg, self.inertia_pitch])
        else:
            self._M = np.array([[self.inertia_pitch]])
        n = self.orbit_rate or 0.0
        self._k_gg = 3.0 * n * n * (self.inertia_transverse - self.inertia_axial)

    # -- construction ---------------------------------------------------------------------
    def _parse(self, point: object) -> _Offset:
        p = np.asarray(point, float)
        if p.shape not in ((2,), (3,)) or not np.all(np.isfinite(p)):
            raise ShapeError(f"{self.name}: point offset: expected finite (px, py[, angle]), got "
                             f"{point!r}", name="point", expected="(2,) or (3,)", got=p.shape)
        return _Offset(p[:2].copy(), float(p[2]) if p.size == 3 else 0.0)

    def with_points(self, points: dict) -> Platform2D:
        """A copy of the platform with the named points ``points`` added.

        Parameters
        ----------
        points : mapping of str to tuple
            Named offsets {name: (px, py[, angle])} [m, m, rad] in the body axes.

        Returns
        -------
        Platform2D
            The new platform (this one is unchanged).
        """
        pts = {k: (*p, a) for k, (p, a) in self._pts.items()}
        pts.update(points)
        return Platform2D(self.mass_kg, self.inertia_axial, self.inertia_transverse,
                          self.inertia_pitch, orbit_rate=self.orbit_rate,
                          translation=self.translation, points=pts, name=self.name)

    def resolve_point(self, point: object) -> object:
        return self._pts[point] if isinstance(point, str) else self._parse(point)

    def check_point(self, point: object) -> None:
        """Raise :class:`~flexdyn.errors.NonPhysicalError` for an unknown point name, or
        :class:`~flexdyn.errors.ShapeError` for a malformed offset.

        Parameters
        ----------
        point : str or array_like
            A point name or an offset (px, py[, angle]) [m, m, rad].
        """
        if isinstance(point, str):
            if point not in self._pts:
                raise NonPhysicalError(f"{self.name}: unknown point {point!r}, expected one of "
                                       f"{list(self._pts)}", name="point",
                                       expected=list(self._pts), got=point)
        else:
            self._parse(point)

    # -- kinematics -----------------------------------------------------------------------
    def _xy_theta(self, q: Array) -> tuple[float, float, float]:
        if self.translation:
            return float(q[0]), float(q[1]), float(q[2])
        return 0.0, 0.0, float(q[0])

    def _resolved(self, point: object) -> _Offset:
        return point if isinstance(point, _Offset) else self.resolve_point(point)

    def point_pose(self, q, point):
        p, ang = self._resolved(point)
        x, y, th = self._xy_theta(q)
        c, s = math.cos(th), math.sin(th)
        return np.array([x + c * p[0] - s * p[1], y + s * p[0] + c * p[1], th + ang])

    def point_jacobian(self, q, point):
        p, _ = self._resolved(point)
        _, _, th = self._xy_theta(q)
        c, s = math.cos(th), math.sin(th)
        rx, ry = c * p[0] - s * p[1], s * p[0] + c * p[1]
        col = np.array([-ry, rx, 1.0])
        if self.translation:
            return np.array([[1.0, 0.0, col[0]], [0.0, 1.0, col[1]], [0.0, 0.0, 1.0]])
        return col[:, None].copy()

    def point_bias(self, q, v, point):
        p, _ = self._resolved(point)
        _, _, th = self._xy_theta(q)
        w = float(v[self.pitch_index])
        c, s = math.cos(th), math.sin(th)
        return np.array([-w * w * (c * p[0] - s * p[1]), -w * w * (s * p[0] + c * p[1]), 0.0])

    # -- dynamics -------------------------------------------------------------------------
    def mass(self, q):
        return self._M.copy()

    def bias(self, q, v):
        x, _, th = self._xy_theta(q)
        h = np.zeros(self.nv)
        h[self.pitch_index] = self._k_gg * math.sin(th) * math.cos(th)
        if self.translation and self.orbit_rate is not None:
            n, m = self.orbit_rate, self.mass_kg
            h[0] = -2.0 * n * m * v[1] - 3.0 * n * n * m * x
            h[1] = 2.0 * n * m * v[0]
        return h

    def terms(self, q, v, points):
        return (self.mass(q), self.bias(q, v),
                [(self.point_pose(q, p), self.point_jacobian(q, p), self.point_bias(q, v, p))
                 for p in points])

    def kinetic_energy(self, q, v):
        """Kinetic energy relative to the orbiting (or inertial) frame [J].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Coordinates [m, rad].
        v : ndarray, shape (nv,)
            Velocities [m/s, rad/s].
        """
        v = np.asarray(v, float)
        return 0.5 * float(v @ self._M @ v)

    def potential_energy(self, q):
        """Gravity-gradient + centrifugal potential (3) [J] (zero at theta = 0, x = 0; zero
        without an orbit).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Coordinates [m, rad].
        """
        if self.orbit_rate is None:
            return 0.0
        x, _, th = self._xy_theta(q)
        n = self.orbit_rate
        V = 0.5 * self._k_gg * math.sin(th) ** 2
        if self.translation:
            V -= 1.5 * n * n * self.mass_kg * x * x
        return V

    def rigid_motion(self, q: ArrayLike) -> Array:
        """Generalised velocities (nv, 3) of a rigid motion of the whole plane: unit
        translation along x, along y, unit rotation about the frame origin (columns).
        ``U^T M v`` is then (p_x, p_y, angular momentum about the origin).

        Parameters
        ----------
        q : array_like, shape (nv,)
            Coordinates [m, rad].
        """
        q = np.asarray(q, float)
        if self.translation:
            return np.array([[1.0, 0.0, -q[1]], [0.0, 1.0, q[0]], [0.0, 0.0, 1.0]])
        return np.array([[0.0, 0.0, 1.0]])
