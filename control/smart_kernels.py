"""Compiled step loop of the sampled closed loop of a smart beam (flexdyn.control.smart_beam).

Compiled with :func:`flexdyn.jit.njit` (cache invalidated by any kernel source edit). Its numpy
reference is the loop of ``simulate_loop(..., backend="numpy")``; tests/test_smart_beam.py
compares the two.
"""

from __future__ import annotations

import numpy as np

from flexdyn.jit import njit


@njit
def sampled_loop_run(F, Gw, Gd, Cy, Z, lim, x, xk, every, X, W, U):  # noqa: ANN001, ANN202
    """Steps of the sampled loop: y = Cy x; (xk', u) = Z (xk, y); u clipped to +/- lim;
    z = (x, u); W_in += z^T Gw z (its state-state block is zero: only the blocks with u are
    read), W_diss += z^T Gd z; x = F z. U (steps, m) receives every
    command, X[r] / W[r] the state and the books every ``every`` steps (r = 0 the start).
    Returns the largest |u|."""
    N = x.shape[0]
    m = U.shape[1]
    steps = U.shape[0]
    ny = Cy.shape[0]
    nk = xk.shape[0]
    Nz = N + m
    z = np.zeros(Nz)
    s = np.zeros(nk + ny)
    w_in = 0.0
    w_d = 0.0
    peak = 0.0
    X[0, :] = x
    W[0, 0] = 0.0
    W[0, 1] = 0.0
    r = 0
    for k in range(steps):
        for i in range(N):
            z[i] = x[i]
        for i in range(nk):
            s[i] = xk[i]
        for i in range(ny):
            acc = 0.0
            for j in range(N):
                acc += Cy[i, j] * x[j]
            s[nk + i] = acc
        for i in range(nk):
            acc = 0.0
            for j in range(nk + ny):
                acc += Z[i, j] * s[j]
            xk[i] = acc
        for i in range(m):
            acc = 0.0
            for j in range(nk + ny):
                acc += Z[nk + i, j] * s[j]
            if acc > lim[i]:
                acc = lim[i]
            elif acc < -lim[i]:
                acc = -lim[i]
            z[N + i] = acc
            U[k, i] = acc
            if abs(acc) > peak:
                peak = abs(acc)
        for i in range(Nz):
            b = 0.0
            for j in range(Nz):
                b += Gd[i, j] * z[j]
            w_d += z[i] * b
        for i in range(Nz):  # Gw has no state-state block (the work is q' . f, f held)
            a = 0.0
            for j in range(N, Nz):
                a += Gw[i, j] * z[j]
            w_in += (2.0 if i < N else 1.0) * z[i] * a
        for i in range(N):
            acc = 0.0
            for j in range(Nz):
                acc += F[i, j] * z[j]
            x[i] = acc
        if (k + 1) % every == 0:
            r += 1
            X[r, :] = x
            W[r, 0] = w_in
            W[r, 1] = w_d
    return peak


@njit
def modal_loop_run(pd, po, partner, Gam, Gw, Gd, S, xx_books, Cy, Z, lim, x, xk, every, X, W,
                   U):  # noqa: ANN001, ANN202
    """The loop of :func:`sampled_loop_run` on real modal coordinates: the state map is
    x_i' = pd_i x_i + po_i x_{partner_i} + (Gam u)_i (e^{Lam h} block-diagonal: 2 x 2 blocks
    of complex pairs, 1 x 1 of real poles). Books: W_in += z^T Gw z (no state-state block);
    W_diss += z^T Gd z, its state-state block read per step only when ``xx_books`` (its upper
    triangle); otherwise that block is carried by S (the caller folded the per-step part into
    Gd's other blocks) and added at the recorded steps as x_0^T S x_0 - x_r^T S x_r.
    Returns the largest |u|."""
    N = x.shape[0]
    m = U.shape[1]
    steps = U.shape[0]
    ny = Cy.shape[0]
    nk = xk.shape[0]
    Nz = N + m
    z = np.zeros(Nz)
    s = np.zeros(nk + ny)
    w_in = 0.0
    w_d = 0.0
    peak = 0.0
    s0 = 0.0
    for i in range(N):
        acc = 0.0
        for j in range(N):
            acc += S[i, j] * x[j]
        s0 += x[i] * acc
    X[0, :] = x
    W[0, 0] = 0.0
    W[0, 1] = 0.0
    r = 0
    for k in range(steps):
        for i in range(N):
            z[i] = x[i]
        for i in range(nk):
            s[i] = xk[i]
        for i in range(ny):
            acc = 0.0
            for j in range(N):
                acc += Cy[i, j] * x[j]
            s[nk + i] = acc
        for i in range(nk):
            acc = 0.0
            for j in range(nk + ny):
                acc += Z[i, j] * s[j]
            xk[i] = acc
        for i in range(m):
            acc = 0.0
            for j in range(nk + ny):
                acc += Z[nk + i, j] * s[j]
            if acc > lim[i]:
                acc = lim[i]
            elif acc < -lim[i]:
                acc = -lim[i]
            z[N + i] = acc
            U[k, i] = acc
            if abs(acc) > peak:
                peak = abs(acc)
        if xx_books:
            for i in range(N):  # Gd symmetric: its upper triangle, off-diagonal terms twice
                b = 0.0
                for j in range(i + 1, N):
                    b += Gd[i, j] * z[j]
                w_d += z[i] * (Gd[i, i] * z[i] + 2.0 * b)
        for i in range(Nz):  # the blocks with u: (x, u) twice, (u, u) once
            a = 0.0
            d = 0.0
            for j in range(N, Nz):
                a += Gw[i, j] * z[j]
                d += Gd[i, j] * z[j]
            f = 2.0 if i < N else 1.0
            w_in += f * z[i] * a
            w_d += f * z[i] * d
        for i in range(N):
            acc = pd[i] * z[i] + po[i] * z[partner[i]]
            for j in range(m):
                acc += Gam[i, j] * z[N + j]
            x[i] = acc
        if (k + 1) % every == 0:
            r += 1
            X[r, :] = x
            W[r, 0] = w_in
            sr = 0.0
            for i in range(N):
                acc = 0.0
                for j in range(N):
                    acc += S[i, j] * x[j]
                sr += x[i] * acc
            W[r, 1] = w_d + s0 - sr
    return peak
