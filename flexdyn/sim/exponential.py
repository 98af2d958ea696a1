"""Exponential time differencing: a fixed-step integrator for stiff oscillatory structures.

Method ``"etd2"`` of :func:`flexdyn.sim.integrators.integrate` (Cox & Matthews, "Exponential time
differencing for stiff systems", J. Comput. Phys. 176, 2002, scheme ETD2RK; Hochbruck &
Ostermann, "Exponential integrators", Acta Numerica 19, 2010, sec. 2.3, where it is shown to
have stiff order 2). The vector field is split as

    f(t, x) = L x + N(t, x),   N = f - L x,

with L (n, n) a linear operator the system supplies (``linear_part(t, x)``, e.g. the elastic
stiffness and damping of a structure through its constrained inverse mass, plus linear
velocity feedback), and one step of length h is

    a       = e^{hL} x_n + h phi_1(hL) N(t_n, x_n),
    x_{n+1} = a + h phi_2(hL) (N(t_n + h, a) - N(t_n, x_n)),

phi_1(z) = (e^z - 1) / z, phi_2(z) = (e^z - 1 - z) / z^2: two evaluations of f per step. The
linear part is integrated exactly, whatever h |lambda(L)|: undamped modes keep their frequency
and amplitude, damped ones decay at their true rate, and the quasi-static response to a
constant or linearly varying load is exact. What the step resolves is the REMAINDER N: its
time variation and its Jacobian df/dx - L (mild when L captures the stiff part). Any L gives a
consistent second-order method; a poor L only costs accuracy and stability.

L is re-evaluated every ``linearize_every`` steps (the remainder absorbs the drift in between)
and the matrix functions are taken from ONE exponential of the augmented matrix (Higham,
*Functions of Matrices*, SIAM 2008, sec. 10.7.4; Al-Mohy & Higham, SIAM J. Sci. Comput. 33,
2011, Thm. 2.1)

    expm([[hL, I, 0], [0, 0, I], [0, 0, 0]])
        = [[e^{hL}, phi_1(hL), phi_2(hL)], [0, I, I], [0, 0, I]]

(scipy.linalg.expm, after a diagonal balancing of hL), over the coordinates where L has a
nonzero row or column only (elsewhere e^{hL} = I, phi_1 = I, phi_2 = I/2 exactly: those
components are integrated by the explicit trapezoidal rule on N, e.g. energy-bookkeeping
states).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg

from flexdyn.errors import check_shape


class ExponentialStepper:
    """ETD2RK steps (module docstring) for a system with ``linear_part(t, x) -> (n, n)``.
    A system may also offer ``etd2_step(t, x, h, L, E, P1, P2, idx) -> x1 | None``: the same
    step in one compiled call (E = e^{hL}, P1 = phi_1(hL), P2 = phi_2(hL) over the
    coordinates idx); None makes the stepper fall back to ``rhs``.

    Counters (``stats()``): steps, rhs_calls, linearizations (calls of ``linear_part``),
    exponentials (augmented ``expm`` evaluations: one per linearisation, plus one when the
    step length changes, e.g. a shorter last step)."""

    def __init__(self, system: Any, linearize_every: int) -> None:
        self.linear_part = system.linear_part
        self.fused = getattr(system, "etd2_step", None)
        self.every = int(linearize_every)
        self.age = self.every
        self.L: np.ndarray | None = None
        self.h: float | None = None
        self.idx: np.ndarray | None = None
        self.E: np.ndarray | None = None
        self.P1: np.ndarray | None = None
        self.P2: np.ndarray | None = None
        self.n_steps = 0
        self.n_lin = 0
        self.n_exp = 0
        self.n_fused = 0

    def stats(self, rhs_calls: int) -> dict[str, float]:
        steps = max(self.n_steps, 1)
        return {"steps": self.n_steps, "rhs_calls": rhs_calls + 2 * self.n_fused,
                "rhs_calls_per_step": (rhs_calls + 2 * self.n_fused) / steps,
                "linearizations": self.n_lin, "exponentials": self.n_exp,
                "fused_steps": self.n_fused}

    def linearize(self, t: float, x: np.ndarray) -> None:
        """L = system.linear_part(t, x) and the coordinates it acts on (idx)."""
        n = x.size
        L = np.array(self.linear_part(t, x), dtype=float)
        check_shape("linear_part(t, x)", L, (n, n))
        self.L = L
        self.idx = np.flatnonzero(np.any(L != 0.0, axis=0) | np.any(L != 0.0, axis=1))
        self.age = 0
        self.h = None
        self.n_lin += 1

    def functions(self, h: float) -> None:
        """E = e^{hL}, P1 = phi_1(hL), P2 = phi_2(hL) over idx (module docstring)."""
        assert self.L is not None and self.idx is not None
        idx = self.idx
        m = idx.size
        # diagonal similarity B = D^-1 (hL) D (scipy.linalg.matrix_balance, powers of 2: exact)
        # shrinks the norm of a mechanical state-space matrix by orders of magnitude (fewer
        # squarings, less rounding); phi_k(hL) = D phi_k(B) D^-1
        B, (d, _) = scipy.linalg.matrix_balance(h * self.L[np.ix_(idx, idx)], permute=False,
                                               separate=True)
        Z = np.zeros((3 * m, 3 * m))
        Z[:m, :m] = B
        Z[:m, m:2 * m] = np.eye(m)
        Z[m:2 * m, 2 * m:] = np.eye(m)
        F = scipy.linalg.expm(Z)
        s = d[:, None] / d[None, :]
        self.E, self.P1, self.P2 = (F[:m, :m] * s, F[:m, m:2 * m] * s, F[:m, 2 * m:] * s)
        self.h = h
        self.n_exp += 1

    def __call__(self, f: Callable, t: float, x: np.ndarray, h: float,
                 retract: Callable | None = None) -> np.ndarray:
        if self.age >= self.every:
            self.linearize(t, x)
        if self.h != h:
            self.functions(h)
        L, idx = self.L, self.idx
        assert L is not None and idx is not None
        self.age += 1
        self.n_steps += 1
        if self.fused is not None:
            x1 = self.fused(t, x, h, L, self.E, self.P1, self.P2, idx)
            if x1 is not None:
                self.n_fused += 1
                return x1
        N1 = f(t, x) - L @ x
        a = x + h * N1  # components outside idx: e^{hL} = phi_1 = I
        a[idx] = self.E @ x[idx] + h * (self.P1 @ N1[idx])
        N2 = f(t + h, a) - L @ a
        dN = N2 - N1
        x1 = a + (0.5 * h) * dN  # phi_2 = I / 2 outside idx
        x1[idx] = a[idx] + h * (self.P2 @ dN[idx])
        return x1
