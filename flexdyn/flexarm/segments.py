"""Segmented flexible links: the bodies of a minimal-coordinate chain for large deflections.

Model (substructuring of a geometrically nonlinear beam into small-deflection floating-frame
substructures; Shabana, "Dynamics of Multibody Systems", 4th ed., 2020, ch. 5-6 on
floating-frame bodies; Wu & Haug, "Geometric non-linear substructuring for dynamics of
flexible mechanical systems", IJNME 26, 1988): flexible link i of length L_i is split into
k_i equal segments of length l_i = L_i / k_i. Segment j is a floating-frame beam in its own
ROOT frame (clamped-free assumed modes or FEM modes, the same model as a whole link:
quadratic foreshortening, section rotation = slope, linear curvature). Its root is clamped
rigidly to the tip section of segment j - 1 (position and angle, the end slope included):

    alpha_(j) = alpha_(j-1) + phi_(j-1)'(l) eta_(j-1),     o_(j) = o_(j-1) + R(alpha_(j-1)) r(l),

so a clamp is a joint without a coordinate and the chain stays in minimal coordinates
nu = (theta, delta_segments, q_m). Large rotations of the sections are carried by the segment
frames; each segment only needs to stay in its small-deflection range (|w|/l, |w'| of the
segment in its own frame). This is the Lagrangian of the segments welded in the planar
assembly with the weld constraints eliminated (a weld fixes the relative pose: no coordinate,
no constraint force to resolve), which is why it is built here as bodies of the compiled
closed-form chain (:mod:`flexdyn.flexarm.closed_form`) rather than as an assembly with
welds: the same equations without the KKT solve and the drift projection.

Per segment: hub mass / inertia of the link on the first segment's root, the link's own tip
body on the last segment's tip; the clamped-mass boundary condition of each segment's basis
is what it carries (the outboard segments of its link, the link's tip body and everything
outboard of the link, stretched straight: ``FlexArm.carried``); FEM segments get the link's
element count each. Damping: the modal damping ratio zeta of a segment's own modes would damp
the link's motion far more than zeta (a short segment's modes are stiff) and differently for
every segment count, and stiffness-proportional damping makes the high segment modes
overdamped, stiff for explicit steps. A segmented link instead gets modal damping of the link
as a whole (:class:`~flexdyn.flexarm.closed_form.ClosedFormArm`): the ratio zeta on every mode
of the link's segment coordinates clamped at the root with the outboard arm locked straight
(the mass block of the straight chain), the clamped-mass problem whose modes the unsegmented
link is damped in.
A link with one segment is exactly the arm's own body (same basis, points and matrices).

Units SI (m, kg, kg m^2, N m^2).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.basis import ModalBasis, gauss_points
from flexdyn.beam.fem_basis import fem_basis
from flexdyn.beam.floating import FloatingBeam, foreshortening_matrices
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.model import FlexArm, HubBeamBody, carried_parts

Array = NDArray[np.float64]

__all__ = ["ChainBody", "segment_counts", "carried_parts", "chain_bodies"]


@dataclass(frozen=True)
class ChainBody:
    """One body of the closed-form chain: a rigid link, a whole flexible link or a segment.

    Attributes
    ----------
    link: 0-based link index; segment: 0-based segment index within the link.
    joint: nu column of the joint angle that turns this body's root frame (the link's joint
        for its first body), -1 for a rigid clamp to the previous body's tip.
    length: l [m] (the rigid link's length for a rigid link).
    s: stations [m] (P,): the hub point s = 0, the Gauss points, the tip point s = l for a
        flexible body; the centre of mass for a rigid link.
    m: point masses [kg] (P,) (hub mass, rhoA w_g, tip body mass; the total for a rigid link).
    phi: transverse mode shapes at s (P, n); S: foreshortening matrices at s (P, n, n).
    slope: phi'(l) (n,).
    frame_inertia: rotary inertia on the root frame angle [kg m^2] (hub; rigid link's izz).
    tip_inertia: rotary inertia of the tip body on the tip section angle [kg m^2].
    basis: the segment's :class:`ModalBasis` (None for a rigid link).
    K, D: modal stiffness (n, n) [N m^2 / modal^2] and damping (n, n) or None.
    """

    link: int
    segment: int
    joint: int
    length: float
    s: Array
    m: Array
    phi: Array
    S: Array
    slope: Array
    frame_inertia: float
    tip_inertia: float
    basis: ModalBasis | None
    K: Array
    D: Array | None

    @property
    def n(self) -> int:
        """Number of modal coordinates of the body."""
        return int(self.phi.shape[1])


def segment_counts(arm: FlexArm, segments: int | Sequence[int]) -> tuple[int, ...]:
    """Segments per link (nj,): ``segments`` (>= 1) for every flexible link, or one value per
    link; rigid links always 1 (a value other than 1 for a rigid link is an error)."""
    nj = arm.nj
    if isinstance(segments, (list, tuple, np.ndarray)):
        vals = [int(k) for k in segments]
        if len(vals) != nj:
            raise ShapeError(f"segments: expected one value per link ({nj}), got {len(vals)}",
                             name="segments", expected=nj, got=len(vals))
        for i, k in enumerate(vals):
            if i not in arm.flexible and k != 1:
                raise NonPhysicalError(f"segments: link {arm.skeleton.links[i].name} is rigid, "
                                       f"expected 1 segment, got {k}", name="segments",
                                       expected=1, got=k)
    else:
        vals = [int(segments) if i in arm.flexible else 1 for i in range(nj)]
    for k in vals:
        if not 1 <= k <= 64:
            raise NonPhysicalError(f"segments: expected an integer in 1..64, got {k}",
                                   name="segments", expected="1..64", got=k)
    return tuple(vals)


def _segment_boundary(arm: FlexArm, i: int, j: int, k: int, ls: float) -> tuple[float, float]:
    """(mass [kg], inertia about segment j's tip [kg m^2]) carried by segment j of k of link i:
    the outboard segments (a uniform rod of r l), the link's tip body, the outboard arm."""
    lk = arm.skeleton.links[i]
    rhoA = lk.m / lk.length
    r = (k - j - 1) * ls
    parts = [(rhoA * r, rhoA * r ** 3 / 12.0, 0.5 * r)] if r > 0 else []
    if lk.tip:
        parts.append((lk.tip.m, lk.tip.izz, r))
    parts += [(m, Ic, d + r) for m, Ic, d in carried_parts(arm, i)]
    m_tot = sum(p[0] for p in parts)
    J_tot = sum(p[1] + p[0] * p[2] ** 2 for p in parts)
    if arm.carried == "none":
        return 0.0, 0.0
    if arm.carried == "mass":
        return m_tot, 0.0
    return m_tot, J_tot


def _tables(fb: FloatingBeam, hub_mass: float) -> tuple[Array, Array, Array, Array, Array]:
    basis = fb.basis
    L, n = float(fb.length), int(fb.n)
    xg, wg = gauss_points(np.asarray(basis.breakpoints, float), fb.quad_order)
    s = np.concatenate(([0.0], xg, [L]))
    m = np.concatenate(([hub_mass], fb.m[:-1], [fb.tip_mass]))  # the body's own point masses
    ph = np.asarray(basis.shapes(s, "v", 0), float)
    Sm = (foreshortening_matrices(basis, s, 0.0, ("v",), fb.quad_order)
          if fb.foreshortening else np.zeros((s.size, n, n)))
    slope = np.asarray(basis.shapes(np.array([L]), "v", 1), float)[0]
    return s, m, ph, Sm, slope


def chain_bodies(arm: FlexArm, segments: int | Sequence[int] = 1) -> list[ChainBody]:
    """The bodies of the closed-form chain of ``arm`` with ``segments`` per flexible link
    (:func:`segment_counts`), root to tip (module docstring)."""
    counts = segment_counts(arm, segments)
    out: list[ChainBody] = []
    for i in range(arm.nj):
        b = arm.body(i)
        if not isinstance(b, HubBeamBody):  # a rigid link: COM on the axis, tip at L
            L = float(arm.skeleton.links[i].length)
            out.append(ChainBody(i, 0, i, L, np.array([float(b.com_x)]), np.array([float(b.m)]),
                                 np.zeros((1, 0)), np.zeros((1, 0, 0)), np.zeros(0),
                                 float(b.inertia), 0.0, None, np.zeros((0, 0)), None))
            continue
        fb = b.body
        if int(fb.n) > 8:
            raise NonPhysicalError(f"chain_bodies: expected <= 8 modes per link, got {fb.n}",
                                   name="n_modes", expected="<= 8", got=int(fb.n))
        k = counts[i]
        if k == 1:
            s, m, ph, Sm, slope = _tables(fb, b.hub_mass)
            out.append(ChainBody(i, 0, i, float(fb.length), s, m, ph, Sm, slope,
                                 float(b.hub_inertia), float(fb.tip_inertia), fb.basis,
                                 np.asarray(fb.K, float), None if fb.D is None
                                 else np.asarray(fb.D, float)))
            continue
        if i in getattr(arm, "patched", {}):
            raise NonPhysicalError(f"segments: link {i} carries piezoelectric patches, which "
                                   f"belong to the whole link; expected 1 segment, got {k}",
                                   name="segments", expected=1, got=k)
        L = float(fb.length)
        ls = L / k
        props = dataclasses.replace(fb.props, length=ls)
        n = int(fb.n)
        for j in range(k):
            bm, bJ = _segment_boundary(arm, i, j, k, ls)
            if arm.method == "amm":
                basis = AnalyticBasis(props, "clamped-free", n, tip_mass=bm, tip_inertia=bJ)
            else:
                basis = fem_basis(props, "clamped-free", arm.n_elements, n, tip_mass=bm,
                                  tip_inertia=bJ)
            last = j == k - 1
            D = None  # the link's modal damping is set on the chain (module docstring)
            seg = FloatingBeam(basis, s_ref=0.0, s_origin=0.0,
                               tip_mass=fb.tip_mass if last else 0.0,
                               tip_inertia=fb.tip_inertia if last else 0.0, damping=D,
                               gravity=arm.gravity, foreshortening=fb.foreshortening)
            s, m, ph, Sm, slope = _tables(seg, b.hub_mass if j == 0 else 0.0)
            out.append(ChainBody(i, j, i if j == 0 else -1, ls, s, m, ph, Sm, slope,
                                 float(b.hub_inertia) if j == 0 else 0.0,
                                 float(seg.tip_inertia), basis, np.asarray(seg.K, float),
                                 None if seg.D is None else np.asarray(seg.D, float)))
    return out
