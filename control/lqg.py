"""Model-based vibration control of patched beams: an LQR designed to a target modal damping
ratio on the controllable modes of a reduced modal model, plus a Kalman observer from the
sensor charges (LQG), checked for spillover on the full model.

Design model: the first ``n_design`` modes of a :class:`~flexdyn.beam.electromechanical.
PiezoBeamModel` (state (z, z'), inputs the actuator voltages, outputs the sensor charges).

Regulator: u = -K x_hat, K = R^-1 B^T P, P from the continuous algebraic Riccati equation
A^T P + P A - P B R^-1 B^T P + Q = 0 (scipy.linalg.solve_continuous_are), with the modal
energy weight Q = diag(q_k omega_k^2, q_k) on mode k and R = I. The weights q_k of the
controllable modes (|b_k| above ``controllable_tol`` of the largest) are tuned by a
multiplicative fixed-point iteration until every controllable mode's closed-loop damping
ratio (eigenvalues of A - B K matched to the modes by MAC) equals ``target_zeta``;
uncontrollable modes get q_k = 0 and keep their structural damping.

Observer: x_hat' = A x_hat + B u + L (y - C x_hat), L = S C^T V^-1 from the dual Riccati
equation A S + S A^T - S C^T V^-1 C S + W = 0 with modal force noise W = diag(0, w_k) on the
velocity rows and charge noise V = I, the w_k tuned like the q_k so that every observable mode
of A - L C has the damping ratio ``observer_zeta`` (the Kalman-Bucy filter; Anderson & Moore,
*Optimal Control: Linear Quadratic Methods*, 1990, ch. 8; Preumont, *Vibration Control of
Active Structures*, 2011, ch. 13). By the separation principle the closed loop on the design
model has the eigenvalues of A - B K and of A - L C.

As a controller ``(t, charge) -> voltages`` the compensator (A - B K - L C, L, -K) is advanced
by zero-order hold between calls (see :mod:`flexdyn.control.vibration_feedback`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.electromechanical import (
    PiezoBeamModel,
    closed_loop_matrix,
    match_modes,
)
from flexdyn.control.vibration_feedback import Realisation, VibrationLaw
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError

Array = NDArray[np.float64]


def care_residual(A: Array, B: Array, Q: Array, R: Array, P: Array) -> float:
    """||A^T P + P A - P B R^-1 B^T P + Q||_F / max(||A^T P||_F, ||Q||_F, ||P B R^-1 B^T P||_F)."""
    PB = P @ B
    G = PB @ np.linalg.solve(R, PB.T)
    Res = A.T @ P + P @ A - G + Q
    scale = max(np.linalg.norm(A.T @ P), np.linalg.norm(Q), np.linalg.norm(G))
    return float(np.linalg.norm(Res) / scale)


class _Reduced:
    """The first n modes of a PiezoBeamModel as (A, B, C) on (z, z')."""

    def __init__(self, model: PiezoBeamModel, n: int) -> None:
        if not (1 <= n <= model.n):
            raise ShapeError(f"n_design: expected 1..{model.n}, got {n}", name="n_design",
                             expected=f"1..{model.n}", got=n)
        self.n = n
        self.omega = model.omega[:n]
        self.Dm = model.Dm[:n, :n]
        self.zeta = None if model.zeta is None else model.zeta[:n]
        idx = np.concatenate([np.arange(n), model.n + np.arange(n)])
        self.idx = idx
        self.A = model.A[np.ix_(idx, idx)]
        self.B = model.B[idx]
        C, _ = model.output("charge")
        self.C = C[:, idx]


def _tune(A: Array, B: Array, R: Array, red: _Reduced, active: NDArray[np.bool_],
          target: float, weight: Callable[[Array], Array], bnorm: Array, max_iter: int,
          tol: float, dual: bool = False) -> tuple[Array, Array, Array, Array]:
    """Per-mode weights q (n,) such that every ``active`` mode of A - B K (K = R^-1 B^T P,
    P the CARE solution with Q = weight(q)) has the damping ratio ``target``: multiplicative
    fixed point q_k <- q_k (target / zeta_k)^2 from the small-gain estimate
    q_k = (2 target omega_k / |b_k|)^2. ``dual``: A, B are the transposed observer pair.
    Returns (q, P, K, zeta)."""
    # B scaled to unit size (R = bs^2 I in physical units) keeps the CARE well conditioned
    # whatever the units of the ports (charges are ~1e-9 C)
    bs = float(np.max(np.abs(B)))
    Bs = B / bs
    Rs = R / bs**2
    q = np.where(active, (2.0 * target * red.omega / np.maximum(bnorm, 1e-300)) ** 2, 0.0)
    zeta = np.zeros(red.n)
    for _ in range(int(max_iter)):
        try:
            P = scipy.linalg.solve_continuous_are(A, Bs, weight(q), Rs)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise SingularConfigurationError(
                f"Riccati tuning: the weights needed for zeta = {target} make the Riccati "
                f"equation ill-conditioned ({exc}); expected a lower target, got {target}",
                expected="a reachable damping ratio", got=target) from exc
        K = np.linalg.solve(Rs, Bs.T @ P) / bs
        Acl = A - B @ K
        _, zeta, _ = match_modes(red, Acl.T if dual else Acl)  # type: ignore[arg-type]
        if np.all(np.abs(zeta[active] / target - 1.0) < tol):
            return q, P, K, zeta
        q = np.where(active, q * (target / np.maximum(zeta, 1e-12)) ** 2, 0.0)
    raise SingularConfigurationError(
        f"Riccati tuning: expected every {'observable' if dual else 'controllable'} mode at "
        f"zeta = {target} within {tol}, got {zeta.tolist()} after {max_iter} iterations",
        expected=target, got=zeta.tolist())


class ModalLQG(VibrationLaw):
    """LQG vibration controller designed on ``n_design`` modes of ``model`` (module doc).

    Parameters
    ----------
    model: the plant model (its charge outputs are measured, its voltage inputs driven).
    n_design: number of modes in the design model.
    target_zeta: target closed-loop damping ratio of the controllable design modes (0, 1).
    observer_zeta: damping ratio the observer's error dynamics get on the observable modes
        (default min(2 target_zeta, 0.5)); the modal force noise intensities w_k are tuned to
        it as the regulator's weights are (charge noise V = I).
    controllable_tol: |b_k| / max |b| (|c_k| / max |c|) below which a mode counts as
        uncontrollable (unobservable).
    voltage_limit: saturation of the commands [V].
    damped_modes: ``"error"`` (default): a controllable design mode whose structural damping
        already reaches ``target_zeta`` is an error; ``"skip"``: such modes are left out of
        the regulator's tuning (q_k = 0) and modes already damped to ``observer_zeta`` out
        of the observer's (w_k = 0), e.g. the joint-servo modes of an arm under a joint PD
        law (:mod:`flexdyn.control.arm_lqg`).

    Attributes: ``K`` (m, 2 n_d), ``L`` (2 n_d, m_s), ``P``, ``S`` (Riccati solutions),
    ``Q``, ``R``, ``W``, ``V`` (weights), ``q``, ``w`` (n_d,) the tuned weights,
    ``controllable``, ``observable`` (n_d,) bool, ``design`` (A, B, C),
    ``riccati_residuals`` (regulator, observer; relative, :func:`care_residual`),
    ``design_zeta``, ``observer_design_zeta`` (n_d,).
    """

    measured = "charge"

    def __init__(self, model: PiezoBeamModel, n_design: int, target_zeta: float, *,
                 observer_zeta: float | None = None, controllable_tol: float = 1e-3,
                 max_iter: int = 200, tol: float = 1e-4,
                 voltage_limit: float | ArrayLike | None = None,
                 damped_modes: str = "error") -> None:
        if not (0.0 < target_zeta < 1.0):
            raise NonPhysicalError(f"target_zeta: expected a ratio in (0, 1), got "
                                   f"{target_zeta!r}", name="target_zeta", expected="(0, 1)",
                                   got=target_zeta)
        red = _Reduced(model, int(n_design))
        self.design = (red.A, red.B, red.C)
        self._red = red
        n = red.n
        self.m = red.B.shape[1]
        if red.C.shape[0] != self.m:
            raise ShapeError(f"model: expected as many sensors as actuators, got "
                             f"{red.C.shape[0]} and {self.m}", name="sensors",
                             expected=self.m, got=red.C.shape[0])
        if damped_modes not in ("error", "skip"):
            raise NonPhysicalError(f"damped_modes: expected 'error' or 'skip', got "
                                   f"{damped_modes!r}", name="damped_modes",
                                   expected=("error", "skip"), got=damped_modes)
        bnorm = np.linalg.norm(red.B[n:], axis=1)
        self.controllable = bnorm > controllable_tol * bnorm.max()
        zeta_s = (np.diag(red.Dm) / (2.0 * red.omega) if red.zeta is None else red.zeta)
        if damped_modes == "skip":
            self.controllable &= zeta_s < target_zeta
        if red.zeta is not None and np.any(red.zeta[self.controllable] >= target_zeta):
            raise NonPhysicalError("target_zeta: expected above the structural damping of "
                                   f"the controllable modes {red.zeta[self.controllable]}, "
                                   f"got {target_zeta}", name="target_zeta",
                                   expected="> structural", got=target_zeta)
        self.target_zeta = float(target_zeta)
        self.observer_zeta = float(min(2.0 * target_zeta, 0.5) if observer_zeta is None
                                   else observer_zeta)
        if not (0.0 < self.observer_zeta < 1.0):
            raise NonPhysicalError(f"observer_zeta: expected a ratio in (0, 1), got "
                                   f"{observer_zeta!r}", name="observer_zeta",
                                   expected="(0, 1)", got=observer_zeta)
        A, B, C = self.design
        cnorm = np.linalg.norm(C[:, :n], axis=0)
        self.observable = cnorm > controllable_tol * cnorm.max()
        if damped_modes == "skip":
            self.observable &= zeta_s < self.observer_zeta
        # regulator: Q = diag(q omega^2, q), R = I
        self.R = np.eye(self.m)
        self.q, self.P, self.K, self.design_zeta = _tune(
            A, B, self.R, red, self.controllable, self.target_zeta,
            lambda q: np.diag(np.concatenate([q * red.omega**2, q])), bnorm, max_iter, tol)
        self.Q = np.diag(np.concatenate([self.q * red.omega**2, self.q]))
        # observer (dual): modal force noise W = diag(w) on the velocity rows, V = I
        self.V = np.eye(C.shape[0])
        self.w, S, Lt, self.observer_design_zeta = _tune(
            A.T, C.T, self.V, red, self.observable, self.observer_zeta,
            lambda w: np.diag(np.concatenate([np.zeros(n), w])), cnorm, max_iter, tol,
            dual=True)
        self.S, self.L = S, Lt.T
        self.W = np.diag(np.concatenate([np.zeros(n), self.w]))
        self.riccati_residuals = (care_residual(A, B, self.Q, self.R, self.P),
                                  care_residual(A.T, C.T, self.W, self.V, self.S))
        self._init_runtime(voltage_limit)

    def realisation(self) -> Realisation:
        A, B, C = self.design
        return A - B @ self.K - self.L @ C, self.L, -self.K, np.zeros((self.m, self.m))

    def regulator_poles(self) -> NDArray[np.complex128]:
        A, B, _ = self.design
        return np.linalg.eigvals(A - B @ self.K)

    def observer_poles(self) -> NDArray[np.complex128]:
        A, _, C = self.design
        return np.linalg.eigvals(A - self.L @ C)

    def design_closed_loop(self) -> Array:
        """Closed loop of the design model under the compensator (state (x, x_hat))."""
        A, B, C = self.design
        return closed_loop_matrix(A, B, C, np.zeros((C.shape[0], self.m)), self.realisation())

    def spillover(self, model: PiezoBeamModel) -> dict[str, object]:
        """The compensator on ``model`` (e.g. all FEM modes): max Re(eig) [1/s], whether the
        loop is stable, and the matched damping ratios of the model's modes."""
        A_cl = self.closed_loop(model)
        lam, zeta, mac = match_modes(model, A_cl)
        growth = float(np.max(np.linalg.eigvals(A_cl).real))
        return {"max_real": growth, "stable": growth < 0.0, "zeta": zeta, "mac": mac}
