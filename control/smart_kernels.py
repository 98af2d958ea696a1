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


@njit
def fused_loop_run(p, q, mu, K, Kn, Gam, lim, Hw, Jw, Hd, Jd, Qs, tip, z0, steps, every,
                   checking, check_every, ZR, OUT, UR, CR):  # noqa: ANN001, ANN202
    """The sampled loop in the real modal coordinates zeta (s,) of its own closed-loop map:
    the law folded in, one block-diagonal map per control period (zeta = (a_0, b_0, ...,
    a_{P-1}, b_{P-1}, c_0, ...): P pairs a' = p a + q b, b' = p b - q a, then real poles
    c' = mu c).

    The linear command is u = K zeta (m,); when it exceeds +/- lim the step adds Gam d
    (d = sat(u) - u) and the books their corrections 2 zeta^T H d + d^T J d (H, J of the
    work ``w`` and the dissipation ``d``; the unsaturated part of every book is the
    caller's endpoint Stein form). While ``checking``, u is formed every step (saturation,
    the peak |u|); every ``check_every`` steps the bound B_i = sum_blocks Kn[i, b] |zeta_b|
    (|zeta_b| the block's norm, never growing since every |mu| < 1) is tested: once every
    B_i < lim_i and max B_i <= the peak so far, no later step can saturate or raise the
    peak, and u is formed only at the recorded steps.

    Records r = 0.. at the steps k = r * every (the last one after the last step when
    ``steps`` is a multiple of ``every``): ZR[r] = zeta, UR[r] = u held from then on (the
    last step's at the end), CR[r] = (work, dissipation) corrections so far, OUT[r] =
    (tip . zeta, zeta^T Q_f zeta for the four stacked forms Qs (s, 4 s)). Returns the
    largest |u| over every step."""
    P = p.shape[0]
    R = mu.shape[0]
    s = 2 * P + R
    m = K.shape[0]
    nf = Qs.shape[1] // s
    a = np.empty(P)
    b = np.empty(P)
    c = np.empty(R)
    for i in range(P):
        a[i] = z0[2 * i]
        b[i] = z0[2 * i + 1]
    for i in range(R):
        c[i] = z0[2 * P + i]
    z = np.empty(s)
    y = np.empty(Qs.shape[1])
    u = np.zeros(m)
    d = np.zeros(m)
    n_rec = ZR.shape[0]
    peak = 0.0
    cw = 0.0
    cd = 0.0
    cnt = 0
    chk = check_every
    r = 0
    for k in range(steps + 1):
        rec = cnt == 0
        if k == steps and not (rec and r < n_rec):
            break
        sat = False
        if (checking or rec or k == steps - 1) and k < steps:
            for i in range(m):
                acc = 0.0
                for j in range(P):
                    acc += K[i, 2 * j] * a[j] + K[i, 2 * j + 1] * b[j]
                for j in range(R):
                    acc += K[i, 2 * P + j] * c[j]
                v = acc
                if v > lim[i]:
                    v = lim[i]
                elif v < -lim[i]:
                    v = -lim[i]
                d[i] = v - acc
                if d[i] != 0.0:
                    sat = True
                u[i] = v
                if abs(v) > peak:
                    peak = abs(v)
        if rec:
            for i in range(P):
                z[2 * i] = a[i]
                z[2 * i + 1] = b[i]
            for i in range(R):
                z[2 * P + i] = c[i]
            for i in range(Qs.shape[1]):
                y[i] = 0.0
            acc = 0.0
            for j in range(s):
                zj = z[j]
                acc += tip[j] * zj
                for i in range(Qs.shape[1]):
                    y[i] += Qs[j, i] * zj
            OUT[r, 0] = acc
            for f in range(nf):
                acc = 0.0
                for i in range(s):
                    acc += y[f * s + i] * z[i]
                OUT[r, 1 + f] = acc
            for i in range(s):
                ZR[r, i] = z[i]
            for i in range(m):
                UR[r, i] = u[i]
            CR[r, 0] = cw
            CR[r, 1] = cd
            r += 1
            cnt = every
            if k == steps:
                break
        cnt -= 1
        if sat:
            for i in range(P):
                z[2 * i] = a[i]
                z[2 * i + 1] = b[i]
            for i in range(R):
                z[2 * P + i] = c[i]
            for i in range(m):
                hw = 0.0
                hd = 0.0
                for j in range(s):
                    hw += Hw[j, i] * z[j]
                    hd += Hd[j, i] * z[j]
                jw = 0.0
                jd = 0.0
                for j in range(m):
                    jw += Jw[i, j] * d[j]
                    jd += Jd[i, j] * d[j]
                cw += d[i] * (2.0 * hw + jw)
                cd += d[i] * (2.0 * hd + jd)
        for i in range(P):
            ai = a[i]
            bi = b[i]
            a[i] = p[i] * ai + q[i] * bi
            b[i] = p[i] * bi - q[i] * ai
        for i in range(R):
            c[i] = mu[i] * c[i]
        if sat:
            for j in range(m):
                dj = d[j]
                for i in range(P):
                    a[i] += Gam[2 * i, j] * dj
                    b[i] += Gam[2 * i + 1, j] * dj
                for i in range(R):
                    c[i] += Gam[2 * P + i, j] * dj
        elif checking:
            chk -= 1
            if chk == 0:
                chk = check_every
                ok = True
                top = 0.0
                for i in range(m):
                    bound = 0.0
                    for j in range(P):
                        bound += Kn[i, j] * np.sqrt(a[j] * a[j] + b[j] * b[j])
                    for j in range(R):
                        bound += Kn[i, P + j] * abs(c[j])
                    if not bound < lim[i]:
                        ok = False
                    if bound > top:
                        top = bound
                if ok and top <= peak:
                    checking = False
    return peak
