"""Exact references for beams carrying rigid bodies, computed independently of flexdyn: the
frequency equation of a clamped-free Euler-Bernoulli beam with a rigid tip body, and the tip
body a link carries, summed from the URDF skeleton's parts."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def carried_tip_body(sk) -> tuple[float, float, float]:  # noqa: ANN001 - a flexarm Skeleton
    """Mass m [kg], centre-of-mass distance c [m] from the joint and inertia J [kg m^2] about
    the joint of everything the second link of ``sk`` carries (the link, its hub at the
    joint, its tip body at length L)."""
    l2 = sk.links[1]
    parts = [(l2.m, l2.izz, l2.com_x), (l2.hub.m, l2.hub.izz, 0.0),
             (l2.tip.m, l2.tip.izz, l2.length)]
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[2] for p in parts) / m
    J = sum(p[1] + p[0] * p[2] ** 2 for p in parts)
    return m, c, J


def tip_body_frequencies(EI: float, rhoA: float, L: float, m: float, S: float, J: float,
                         nf: int) -> np.ndarray:
    """First nf roots of the clamped-free Euler-Bernoulli beam with a rigid tip body of mass m,
    static moment S (about the beam end, along the beam axis) and inertia J about the end:
    W = A (cosh - cos) + B (sinh - sin), EI W''' = -w^2 (m W + S W'), EI W'' = w^2 (S W +
    J W') at x = L, w^2 = EI beta^4 / rhoA (Meirovitch, Fundamentals of Vibrations, ch. 8)."""
    def det(b: float) -> float:
        bl = b * L
        ch, c, sh, s = math.cosh(bl), math.cos(bl), math.sinh(bl), math.sin(bl)
        W, W1 = np.array([ch - c, sh - s]), b * np.array([sh + s, ch - c])
        W2, W3 = b ** 2 * np.array([ch + c, sh + s]), b ** 3 * np.array([sh - s, ch + c])
        w2 = EI * b ** 4 / rhoA
        r1 = EI * W3 + w2 * (m * W + S * W1)
        r2 = EI * W2 - w2 * (S * W + J * W1)
        return (r1[0] * r2[1] - r1[1] * r2[0]) / ch ** 2

    grid = np.linspace(1e-3, 14.0 / L, 4000)
    vals = [det(b) for b in grid]
    roots = [brentq(det, a, b, xtol=1e-14) for a, b, fa, fb in
             zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True) if fa * fb < 0][:nf]
    return np.array([r * r * math.sqrt(EI / rhoA) / (2 * math.pi) for r in roots])
