"""Exact references computed independently of flexdyn: the frequency equation of a clamped-free
Euler-Bernoulli beam with a rigid tip body, the tip body a link carries (summed from the URDF
skeleton's parts), and the exact dynamic stiffness of straight members (bending in two planes,
axial, torsion) assembled into a two-member space frame."""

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


# ---- exact dynamic stiffness of straight members (Euler-Bernoulli, axial, torsion) -------------
def _bending(EI: float, rhoA: float, le: float, w: float) -> np.ndarray:
    """(4, 4) exact dynamic stiffness on (v_a, v'_a, v_b, v'_b): the general solution
    C1 cos bx + C2 sin bx + C3 cosh bx + C4 sinh bx, b^4 = rhoA w^2 / EI; end forces EI v''',
    -EI v'' at a and -EI v''', EI v'' at b (the signs of the Hermite element's K)."""
    b = (rhoA * w * w / EI) ** 0.25

    def d(x: float, k: int) -> np.ndarray:  # k-th derivative of the four basis functions
        c, s, ch, sh = math.cos(b * x), math.sin(b * x), math.cosh(b * x), math.sinh(b * x)
        trig = [(c, s), (-s, c), (-c, -s), (s, -c)][k]
        hyp = [(ch, sh), (sh, ch)][k % 2]
        return b ** k * np.array([trig[0], trig[1], hyp[0], hyp[1]])

    A = np.array([d(0, 0), d(0, 1), d(le, 0), d(le, 1)])
    B = EI * np.array([d(0, 3), -d(0, 2), -d(le, 3), d(le, 2)])
    return B @ np.linalg.inv(A)


def _bar(EA: float, rhoA: float, le: float, w: float) -> np.ndarray:
    """(2, 2) exact dynamic stiffness of an axial (or torsion) bar: u = C1 cos kx + C2 sin kx,
    k^2 = rhoA w^2 / EA; end forces -EA u'(0), EA u'(l)."""
    k = w * math.sqrt(rhoA / EA)
    A = np.array([[1.0, 0.0], [math.cos(k * le), math.sin(k * le)]])
    B = EA * k * np.array([[0.0, -1.0], [-math.sin(k * le), math.cos(k * le)]])
    return B @ np.linalg.inv(A)


def _member(p, a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """(12, 12) exact member dynamic stiffness in global axes (x along the member, z = global
    Z, y = z x x; theta_y = -w' in the x-z plane)."""
    le = float(np.linalg.norm(b - a))
    x = (b - a) / le
    z = np.array([0.0, 0.0, 1.0])
    R = np.vstack([x, np.cross(z, x), z])
    D = np.zeros((12, 12))
    D[np.ix_([0, 6], [0, 6])] = _bar(p.EA, p.rhoA, le, w)
    D[np.ix_([3, 9], [3, 9])] = _bar(p.GJ, p.rhoIp, le, w)
    D[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = _bending(p.EIz, p.rhoA, le, w)
    S = np.diag([1.0, -1.0, 1.0, -1.0])
    D[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = S @ _bending(p.EIy, p.rhoA, le, w) @ S
    T = np.kron(np.eye(4), R)
    return T.T @ D @ T


def exact_frame_frequency(nodes: np.ndarray, p, f_guess: float, tol: float) -> float:  # noqa: ANN001
    """A root of det D(omega) of the two-member frame nodes[0]-nodes[1]-nodes[2] (uniform
    section ``p``, clamped at node 0) within relative ``tol`` of ``f_guess``; the smallest
    singular value there confirms a root (not a pole)."""
    def D(f: float) -> np.ndarray:
        w = 2 * math.pi * f
        G = np.zeros((18, 18))
        for i, j in ((0, 1), (1, 2)):
            idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
            G[np.ix_(idx, idx)] += _member(p, nodes[i], nodes[j], w)
        return G[6:, 6:]

    def det(f: float) -> float:
        s = np.linalg.svd(D(f), compute_uv=False)
        sign = np.sign(np.linalg.det(D(f)))
        return sign * float(np.exp(np.mean(np.log(s))))  # scaled determinant, same roots

    lo, hi = f_guess * (1 - tol), f_guess * (1 + tol)
    f0 = brentq(det, lo, hi, xtol=1e-12 * f_guess)
    s = np.linalg.svd(D(f0), compute_uv=False)
    assert s[-1] < 1e-8 * s[0]  # a root of the dynamic stiffness, not a pole
    return f0
