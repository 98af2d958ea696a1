"""Compiled step loop of the layered beams' exact time stepping (flexdyn.beam.layers).

Compiled with :func:`flexdyn.jit.njit` (cache invalidated by any kernel source edit). Its
numpy reference is the loop in
``ViscoelasticSystem.simulate(backend="numpy")``; tests/test_layers.py compares the two.
"""

from __future__ import annotations

import numpy as np

from flexdyn.jit import njit


@njit
def lti_books_run(Phi, Gw, Gd, x, F, forced, every, X):  # noqa: ANN001, ANN202 - numba kernel
    """Compiled loop of :meth:`flexdyn.beam.layers.ViscoelasticSystem.simulate` (the numpy
    loop is its reference): y = (x_mech, f_k); W_in += y^T Gw y; W_diss += y^T Gd y; x_mech = Phi y.
    Records x into X[r] every ``every`` steps and after the last; ``forced`` False skips
    W_in (F all zero)."""
    N, Ny = Phi.shape
    steps = F.shape[0]
    y = np.zeros(Ny)
    X[0, :] = x
    r = 0
    for k in range(steps):
        for i in range(N):
            y[i] = x[i]
        for i in range(Ny - N):
            y[N + i] = F[k, i]
        w_in = 0.0
        w_d = 0.0
        for i in range(Ny):
            sd = 0.0
            for j in range(Ny):
                sd += Gd[i, j] * y[j]
            w_d += y[i] * sd
        if forced:
            for i in range(Ny):
                si = 0.0
                for j in range(Ny):
                    si += Gw[i, j] * y[j]
                w_in += y[i] * si
        x[N] += w_in
        x[N + 1] += w_d
        for i in range(N):
            s = 0.0
            for j in range(Ny):
                s += Phi[i, j] * y[j]
            x[i] = s
        if (k + 1) % every == 0 or k + 1 == steps:
            r += 1
            X[r, :] = x
    return X
