"""Compiled step loop of the sampled closed loop of a smart beam (flexdyn.control.smart_beam).

Compiled with :func:`flexdyn.jit.njit` (cache invalidated by any kernel source edit). Its numpy
reference is the loop of ``simulate_loop(..., backend="numpy")``; tests/test_smart_beam.py
compares the two.
"""

from __future__ import annotations

import numpy as np

from flexdyn.jit import njit

# the fused loop's kernels may contract a * b + c into fused multiply-adds and reorder sums
# (vectorised reductions): round-off changes only; no assumption about inf or nan (the voltage
# limits may be inf)
_FAST = {"contract", "reassoc"}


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



@njit(fastmath=_FAST)
def _blocks_map(p1, q1, p2, q2, a, b, n):  # noqa: ANN001, ANN202
    """n steps of the 2 x 2 blocks a' = p1 a + q1 b, b' = p2 b - q2 a."""
    P = a.shape[0]
    for _ in range(n):
        for i in range(P):
            ai = a[i]
            bi = b[i]
            a[i] = p1[i] * ai + q1[i] * bi
            b[i] = p2[i] * bi - q2[i] * ai


@njit(fastmath=_FAST)
def _command(K, lim, a, b, u, d):  # noqa: ANN001, ANN202
    """u = sat(K zeta) (zeta = (a_0, b_0, a_1, ...)), d = u - K zeta; returns whether any
    input saturated and the largest |u|."""
    P = a.shape[0]
    sat = False
    top = 0.0
    for i in range(K.shape[0]):
        acc = 0.0
        for j in range(P):
            acc += K[i, 2 * j] * a[j] + K[i, 2 * j + 1] * b[j]
        v = acc
        if v > lim[i]:
            v = lim[i]
        elif v < -lim[i]:
            v = -lim[i]
        d[i] = v - acc
        if d[i] != 0.0:
            sat = True
        u[i] = v
        if abs(v) > top:
            top = abs(v)
    return sat, top


@njit(fastmath=_FAST)
def fused_loop_run(p1, q1, p2, q2, K, Kn, Gam, lim, Hw, Jw, Hd, Jd, Fp, tip, z0, steps,
                   every, checking, check_every, ZR, OUT, UR, CR, info):  # noqa: ANN001, ANN202
    """The sampled loop in the real modal coordinates zeta (2 P,) of its own closed-loop map:
    the law folded in, one block-diagonal map per control period, P blocks (a_i, b_i) =
    (zeta_2i, zeta_2i+1) with a' = p1 a + q1 b, b' = p2 b - q2 a (a complex pair p1 = p2,
    q1 = q2; two real poles q1 = q2 = 0).

    The linear command is u = K zeta (m,); when it exceeds +/- lim the step adds Gam d
    (d = sat(u) - u) and the books their corrections 2 zeta^T H d + d^T J d (H, J of the
    work ``w`` and the dissipation ``d``; the unsaturated part of every book is the
    caller's endpoint Stein form). While ``checking``, u is formed every step (saturation,
    the peak |u|); every ``check_every`` steps the bound B_i = sum_blocks Kn[i, b] |zeta_b|
    (|zeta_b| the block's 2-norm, never growing since every |mu| < 1) is tested: once every
    B_i < lim_i and max B_i <= the peak so far, no later step can saturate or raise the
    peak, and the steps between records are the bare block map.

    Records r at the steps k = r * every: ZR[r] = zeta, UR[r] = u held from then on (the
    last step's when k = steps), CR[r] = (work, dissipation) corrections so far, OUT[r] =
    (tip . zeta, the four quadratic forms zeta^T Q_f zeta as Fp (zeta_i zeta_j)_{i <= j},
    Fp (4, L) their upper triangles with the off-diagonal entries doubled, L = P (2 P + 1)).
    info = (steps with the command checked, saturated steps). Returns the largest |u| over
    every step."""
    P = p1.shape[0]
    s = 2 * P
    m = K.shape[0]
    a = np.empty(P)
    b = np.empty(P)
    for i in range(P):
        a[i] = z0[2 * i]
        b[i] = z0[2 * i + 1]
    mono = np.empty(Fp.shape[1])
    z = np.empty(s)
    u = np.zeros(m)
    d = np.zeros(m)
    n_rec = ZR.shape[0]
    peak = 0.0
    cw = 0.0
    cd = 0.0
    chk = check_every
    n_checked = 0
    n_sat = 0
    k = 0
    for r in range(n_rec + 1):
        # advance to the record's step (after the last record: to the end, for the peak)
        stop = min(r * every, steps) if r < n_rec else steps
        while k < stop:
            if not checking:
                if r == n_rec:  # no record left and the peak is final
                    k = stop
                    break
                last = stop == steps and r == n_rec - 1 and stop == (n_rec - 1) * every
                n = stop - k - 1 if last else stop - k
                _blocks_map(p1, q1, p2, q2, a, b, n)
                k += n
                if last:  # the last step's command is the final record's voltage
                    _command(K, lim, a, b, u, d)
                    _blocks_map(p1, q1, p2, q2, a, b, 1)
                    k += 1
                break
            sat, top = _command(K, lim, a, b, u, d)
            n_checked += 1
            if top > peak:
                peak = top
            if sat:
                n_sat += 1
                for i in range(m):
                    hw = 0.0
                    hd = 0.0
                    for j in range(P):
                        hw += Hw[2 * j, i] * a[j] + Hw[2 * j + 1, i] * b[j]
                        hd += Hd[2 * j, i] * a[j] + Hd[2 * j + 1, i] * b[j]
                    jw = 0.0
                    jd = 0.0
                    for j in range(m):
                        jw += Jw[i, j] * d[j]
                        jd += Jd[i, j] * d[j]
                    cw += d[i] * (2.0 * hw + jw)
                    cd += d[i] * (2.0 * hd + jd)
            _blocks_map(p1, q1, p2, q2, a, b, 1)
            k += 1
            if sat:
                for j in range(m):
                    dj = d[j]
                    for i in range(P):
                        a[i] += Gam[2 * i, j] * dj
                        b[i] += Gam[2 * i + 1, j] * dj
            else:
                chk -= 1
                if chk == 0:
                    chk = check_every
                    ok = True
                    top = 0.0
                    for i in range(m):
                        bound = 0.0
                        for j in range(P):
                            bound += Kn[i, j] * np.sqrt(a[j] * a[j] + b[j] * b[j])
                        bound *= 1.0 + 1e-9  # margin for the round-off of later steps
                        if not bound < lim[i]:
                            ok = False
                        if bound > top:
                            top = bound
                    if ok and top <= peak:
                        checking = False
        if r == n_rec:
            break
        if k < steps:  # the command held from this record on
            _, top = _command(K, lim, a, b, u, d)
            if top > peak:
                peak = top
        for j in range(P):
            z[2 * j] = a[j]
            z[2 * j + 1] = b[j]
        acc = 0.0
        for j in range(s):
            acc += tip[j] * z[j]
        OUT[r, 0] = acc
        # the four forms on the monomials z_i z_j (i <= j): Fp (4, L), L = s (s + 1) / 2
        ln = 0
        for i in range(s):
            zi = z[i]
            for j in range(i, s):
                mono[ln] = zi * z[j]
                ln += 1
        for f in range(4):
            acc = 0.0
            for ln in range(mono.shape[0]):
                acc += Fp[f, ln] * mono[ln]
            OUT[r, 1 + f] = acc
        for j in range(P):
            ZR[r, 2 * j] = a[j]
            ZR[r, 2 * j + 1] = b[j]
        for i in range(m):
            UR[r, i] = u[i]
        CR[r, 0] = cw
        CR[r, 1] = cd
    info[0] = n_checked
    info[1] = n_sat
    return peak
