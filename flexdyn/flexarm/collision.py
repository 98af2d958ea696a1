"""Collision geometry of a deformed planar flexible arm: signed distances to circular
obstacles, clearance histories and contact times.

The arm is its true-scale deformed centre line: link i's material points at stations
s in [0, L_i] placed by the link body itself (:meth:`flexdyn.beam.floating.FloatingBeam.point_pose`:
root pose, transverse deflection v(s) = phi_v(s) . eta and the second-order foreshortening of
the modal coordinates; a rigid link is straight), thickened by a link radius r (the half
thickness of the swept cross-section, a property of the study's arm). The centre line is
sampled at n + 1 equally spaced stations per link and joined by straight chords; the distance
of a circle (centre c, radius R) is min over the chords of the point-segment distance from c,
minus R + r: negative when the thickened arm and the circle overlap (penetration depth).

Convergence: n is doubled from ``n0`` until two successive distances differ by less than
``tol`` (default 1 mm), so the reported distance is the finer of the two. The chord error of a
curve of curvature k between samples h apart is k h^2 / 8: for the small deflections of the
model the first doubling usually meets 1 mm.

Contact time: from a clearance history d(t_k), the first instant where d crosses zero,
linearly interpolated between the two samples that bracket it (None when d stays positive).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.minimal_form import velocity_map
from flexdyn.flexarm.model import FlexArm

Array = NDArray[np.float64]

__all__ = ["Obstacle", "Clearance", "centre_line", "polyline_distance", "signed_distance",
           "clearance_history", "contact_time", "point_jacobian"]


@dataclass(frozen=True)
class Obstacle:
    """A circle (planar, centre (2,)) or sphere (centre (3,)) of radius ``radius`` [m].

    Parameters
    ----------
    centre : tuple of float
        Centre [m], 2 or 3 coordinates.
    radius : float
        Radius [m] (>= 0).
    name : str
        Label.
    """

    centre: tuple[float, ...]
    radius: float
    name: str = "obstacle"

    def __post_init__(self) -> None:
        if len(self.centre) not in (2, 3) or not self.radius >= 0.0:
            raise NonPhysicalError(f"obstacle {self.name}: expected a 2-D or 3-D centre and "
                                   f"radius >= 0, got {self.centre}, {self.radius}",
                                   name="obstacle", expected="centre (2|3,), radius >= 0",
                                   got=(self.centre, self.radius))


def centre_line(arm: FlexArm, q: ArrayLike, n: int) -> list[Array]:
    """The deformed centre line, per link the (n + 1, 2) world points [m] at the stations
    s_k = k L_i / n (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The arm.
    q : array_like, shape (nv,)
        Assembly coordinates.
    n : int
        Chords per link (>= 1).
    """
    q = np.asarray(q, float)
    if q.shape != (arm.nv,):
        raise ShapeError(f"q: expected shape ({arm.nv},), got {q.shape}", name="q",
                         expected=(arm.nv,), got=q.shape)
    if n < 1:
        raise NonPhysicalError(f"n: expected >= 1 chords per link, got {n}", name="n",
                               expected=">= 1", got=n)
    out = []
    for i in range(arm.nj):
        b = arm.body(i)
        qi = q[arm.asm.slices[b.name]]
        L = arm.skeleton.links[i].length
        st = np.linspace(0.0, L, n + 1)
        if i in arm.flexible:
            pts = np.array([b.point_pose(qi, float(s))[:2] for s in st])
        else:
            pts = np.array([b.point_pose(qi, (float(s) - b.com_x, 0.0))[:2] for s in st])
        out.append(pts)
    return out


def polyline_distance(points: ArrayLike, centre: ArrayLike) -> tuple[float, int, float]:
    """Smallest distance from ``centre`` (k,) to the polyline through ``points`` (p, k):
    (distance [m], index of the nearest chord, its parameter in [0, 1]).

    Parameters
    ----------
    points : array_like, shape (p, k)
        Vertices, p >= 1.
    centre : array_like, shape (k,)
        The point [m].
    """
    P = np.atleast_2d(np.asarray(points, float))
    c = np.asarray(centre, float)
    if P.shape[0] == 1:
        return float(np.linalg.norm(P[0] - c)), 0, 0.0
    a, b = P[:-1], P[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.where(L2 > 0, np.einsum("ij,ij->i", c - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    d = np.linalg.norm(a + t[:, None] * ab - c, axis=1)
    k = int(np.argmin(d))
    return float(d[k]), k, float(t[k])


@dataclass(frozen=True)
class Clearance:
    """Signed distance of one obstacle to the thickened deformed arm.

    Parameters
    ----------
    distance : float
        Signed distance [m] (negative: penetration).
    link : int
        The nearest link (0-based).
    station : float
        The nearest station s on that link [m] (at the converged sampling).
    n : int
        Chords per link at convergence.
    change : float
        |d_n - d_(n/2)| at convergence [m].
    """

    distance: float
    link: int
    station: float
    n: int
    change: float


def _nearest(arm: FlexArm, q: Array, centre: Array, n: int) -> tuple[float, int, float]:
    best = (np.inf, 0, 0.0)
    for i, pts in enumerate(centre_line(arm, q, n)):
        d, k, t = polyline_distance(pts, centre)
        if d < best[0]:
            best = (d, i, (k + t) * arm.skeleton.links[i].length / n)
    return best


def signed_distance(arm: FlexArm, q: ArrayLike, obstacle: Obstacle, link_radius: float = 0.0,
                    tol: float = 1e-3, n0: int = 4, max_n: int = 4096) -> Clearance:
    """Signed distance between the thickened deformed arm at q and a circle (module
    docstring), the sampling doubled from n0 chords per link until it changes by < tol.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    q : array_like, shape (nv,)
        Assembly coordinates.
    obstacle : Obstacle
        A circle (2-D centre).
    link_radius : float
        r [m] (>= 0).
    tol : float
        Convergence of the distance [m] (> 0).
    n0 : int
        Initial chords per link (>= 1).
    max_n : int
        Largest number of chords per link; beyond it the call raises.
    """
    c = np.asarray(obstacle.centre, float)
    if c.shape != (2,):
        raise ShapeError(f"obstacle {obstacle.name}: the planar arm needs a 2-D centre, got "
                         f"{c.shape}", name="centre", expected=(2,), got=c.shape)
    if not (link_radius >= 0.0 and tol > 0.0):
        raise NonPhysicalError(f"expected link_radius >= 0 and tol > 0, got {link_radius}, "
                               f"{tol}", name="tol", expected="> 0", got=tol)
    q = np.asarray(q, float)
    n = int(n0)
    d_prev = _nearest(arm, q, c, n)
    while True:
        n *= 2
        if n > max_n:
            raise NonPhysicalError(f"signed distance to {obstacle.name}: no convergence to {tol} "
                                   f"m within {max_n} chords per link", name="max_n",
                                   expected=f"change < {tol}", got=n // 2)
        d = _nearest(arm, q, c, n)
        change = abs(d[0] - d_prev[0])
        if change < tol:
            return Clearance(distance=d[0] - obstacle.radius - link_radius, link=d[1],
                             station=d[2], n=n, change=change)
        d_prev = d


def clearance_history(arm: FlexArm, qs: ArrayLike, obstacles: Sequence[Obstacle],
                      link_radius: float = 0.0, tol: float = 1e-3) -> Array:
    """Signed distances (ns, len(obstacles)) [m] of each obstacle along the assembly
    coordinates qs (ns, nv).

    Parameters
    ----------
    arm : FlexArm
        The arm.
    qs : array_like, shape (ns, nv)
        Assembly coordinates at the samples.
    obstacles : sequence of Obstacle
        Circles.
    link_radius : float
        r [m].
    tol : float
        Convergence of each distance [m].
    """
    Q = np.atleast_2d(np.asarray(qs, float))
    return np.array([[signed_distance(arm, qk, ob, link_radius, tol).distance
                      for ob in obstacles] for qk in Q]).reshape(len(Q), len(obstacles))


def contact_time(t: ArrayLike, clearance: ArrayLike) -> float | None:
    """First time [s] the clearance reaches zero (linear interpolation between samples),
    t[0] when it starts non-positive, None when it stays positive.

    Parameters
    ----------
    t : array_like, shape (ns,)
        Sample times [s], increasing.
    clearance : array_like, shape (ns,)
        Signed distances [m].
    """
    t = np.asarray(t, float)
    d = np.asarray(clearance, float)
    if t.shape != d.shape or t.ndim != 1:
        raise ShapeError(f"t and clearance: expected equal shapes (ns,), got {t.shape}, "
                         f"{d.shape}", name="clearance", expected=t.shape, got=d.shape)
    hit = np.flatnonzero(d <= 0.0)
    if hit.size == 0:
        return None
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (t[k] - t[k - 1]) * d[k - 1] / (d[k - 1] - d[k]))


def point_jacobian(arm: FlexArm, q: ArrayLike, link: int, station: float) -> tuple[Array, Array]:
    """World position (2,) [m] of the material point at ``station`` s [m] of link ``link``
    on the deformed arm, and its Jacobian (2, n_nu) with respect to the minimal coordinates'
    rates (joint rates, modal rates, motor rates): J = J_body(s) T(q) (the link body's point
    Jacobian through the velocity map of :mod:`flexdyn.flexarm.minimal_form`). Its joint
    columns give the clearance task of the flexible arm.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    q : array_like, shape (nv,)
        Assembly coordinates.
    link : int
        Link index (0-based), e.g. :attr:`Clearance.link`.
    station : float
        s [m] on that link, e.g. :attr:`Clearance.station`.
    """
    q = np.asarray(q, float)
    b = arm.body(link)
    sl = arm.asm.slices[b.name]
    point = float(station) if link in arm.flexible else (float(station) - b.com_x, 0.0)
    Jb = np.zeros((3, arm.nv))
    Jb[:, sl] = b.point_jacobian(q[sl], point)
    return b.point_pose(q[sl], point)[:2], (Jb @ velocity_map(arm, q))[:2]
