"""Linear electromechanical models: patch voltages to sensor charges, currents, voltages and
tip motion of a beam with bonded patches (:mod:`flexdyn.beam.piezo`).

On any :class:`~flexdyn.beam.basis.ModalBasis` with generalised stiffness K and mass M (n, n),
the beam's normal modes Phi (K Phi = M Phi Omega^2, Phi^T M Phi = I) give the modal model
(Preumont, *Vibration Control of Active Structures*, 3rd ed., 2011, ch. 4 and 13)

    z'' + D_m z' + Omega^2 z = Phi^T B V,        Q = C Phi z,   i = C Phi z',   V_s = Q / C_p,

B = g [Psi'(x2) - Psi'(x1)] the actuator columns, C = B^T of the sensors (reciprocal
patches), D_m = diag(2 zeta_k omega_k) for modal damping ratios zeta_k or Phi^T D Phi for a
damping matrix D of the basis. State x = (z, z') (2 n,). For an actuator a and sensor s the
charge transfer function is

    G_sa(s) = sum_k r_k / (s^2 + 2 zeta_k omega_k s + omega_k^2),   r_k = (C Phi)_sk (Phi^T B)_ka,

r_k the modal residues [C / V s^-2]. The tip row reads the displacement of the shapes'
component at x = L. The electromechanical back-coupling is neglected (module
:mod:`flexdyn.beam.piezo`). Models export as python-control ``StateSpace``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

import control
from flexdyn.beam.basis import ModalBasis
from flexdyn.beam.fem import FEMBeam
from flexdyn.beam.piezo import PatchedBeam, _basis_of
from flexdyn.errors import NonPhysicalError, ShapeError

FloatArray = NDArray[np.float64]
OUTPUTS = ("charge", "current", "voltage", "tip", "tip_velocity")


class PiezoBeamModel:
    """Modal state-space model of a patched beam (module docstring).

    Parameters
    ----------
    basis: any ModalBasis (or a floating-frame body: its basis; clamped-frame modes).
    patched: the :class:`PatchedBeam` (its gains and patches; lengths must agree).
    actuators, sensors: patch indices used as voltage inputs and charge sensors.
    damping: modal damping ratio(s) zeta (scalar or (n,)), >= 0.
    damping_matrix: alternatively a (n, n) damping matrix in the basis coordinates [N s/m].
    tip_component: component of the tip output ('v', 'w' or 'phi').
    feedthrough: optional (n_sensors, n_actuators) static correction of the charge output
        [C/V] (e.g. :func:`static_correction`): the truncated modes' static contribution.

    Attributes: ``omega`` (n,) [rad/s], ``Phi`` (n, n), ``Bm`` (n, m_a), ``Cm`` (m_s, n),
    ``Dm`` (n, n), ``A`` (2n, 2n), ``B`` (2n, m_a), ``capacitance`` (m_s,) [F].
    """

    def __init__(self, basis: ModalBasis | Any, patched: PatchedBeam, *,
                 actuators: Sequence[int] = (0,), sensors: Sequence[int] = (1,),
                 damping: float | ArrayLike = 0.0, damping_matrix: ArrayLike | None = None,
                 tip_component: str = "v", feedthrough: ArrayLike | None = None) -> None:
        self.basis = _basis_of(basis)
        self.patched = patched
        self.actuators = tuple(int(k) for k in actuators)
        self.sensors = tuple(int(k) for k in sensors)
        npch = len(patched.patches)
        for name, idx in (("actuators", self.actuators), ("sensors", self.sensors)):
            if not idx or any(not (0 <= k < npch) for k in idx):
                raise ShapeError(f"{name}: expected patch indices in [0, {npch - 1}], got "
                                 f"{idx}", name=name, expected=f"[0, {npch - 1}]", got=idx)
        K = np.asarray(self.basis.stiffness, dtype=float)
        M = np.asarray(self.basis.mass, dtype=float)
        lam, Phi = scipy.linalg.eigh(K, M)
        if lam[0] <= 0.0:
            raise NonPhysicalError("basis: expected a supported beam (positive definite "
                                   f"stiffness), got omega^2 = {lam[0]:.3g}", name="basis",
                                   expected="omega^2 > 0", got=float(lam[0]))
        n = len(lam)
        self.n = n
        self.omega = np.sqrt(lam)
        self.Phi = Phi
        self.Bm = Phi.T @ patched.input_matrix(self.basis, self.actuators)
        self.Cm = patched.output_matrix(self.basis, self.sensors) @ Phi
        if damping_matrix is not None:
            Dd = np.asarray(damping_matrix, dtype=float)
            if Dd.shape != (n, n):
                raise ShapeError(f"damping_matrix: expected shape ({n}, {n}), got {Dd.shape}",
                                 name="damping_matrix", expected=(n, n), got=Dd.shape)
            self.zeta = None
            self.Dm = Phi.T @ Dd @ Phi
        else:
            z = np.broadcast_to(np.asarray(damping, dtype=float), (n,)).copy()
            if np.any(z < 0) or not np.all(np.isfinite(z)):
                raise NonPhysicalError(f"damping: expected ratios >= 0, got {damping!r}",
                                       name="damping", expected=">= 0", got=damping)
            self.zeta = z
            self.Dm = np.diag(2.0 * z * self.omega)
        self.tip_component = tip_component
        self.tip_row = self.basis.shapes([self.basis.length], tip_component, 0)[0] @ Phi
        self.capacitance = patched.capacitances[list(self.sensors)]
        ma, ms = len(self.actuators), len(self.sensors)
        self.feedthrough = (np.zeros((ms, ma)) if feedthrough is None
                            else np.asarray(feedthrough, dtype=float).reshape(ms, ma))
        I = np.eye(n)
        self.A = np.block([[np.zeros((n, n)), I], [-np.diag(lam), -self.Dm]])
        self.B = np.vstack([np.zeros((n, ma)), self.Bm])

    # --- outputs ----------------------------------------------------------------------------
    def output(self, name: str) -> tuple[FloatArray, FloatArray]:
        """(C, D) of output ``name`` on the state x = (z, z'): 'charge' [C], 'current' [A],
        'voltage' [V] (sensors), 'tip' [m], 'tip_velocity' [m/s]."""
        n, ma = self.n, len(self.actuators)
        Z = np.zeros_like(self.Cm)
        if name == "charge":
            return np.hstack([self.Cm, Z]), self.feedthrough.copy()
        if name == "current":
            return np.hstack([Z, self.Cm]), np.zeros_like(self.feedthrough)
        if name == "voltage":
            c = 1.0 / self.capacitance[:, None]
            return c * np.hstack([self.Cm, Z]), c * self.feedthrough
        if name == "tip":
            return np.concatenate([self.tip_row, np.zeros(n)])[None, :], np.zeros((1, ma))
        if name == "tip_velocity":
            return np.concatenate([np.zeros(n), self.tip_row])[None, :], np.zeros((1, ma))
        raise NonPhysicalError(f"output: expected one of {OUTPUTS}, got {name!r}",
                               name="output", expected=OUTPUTS, got=name)

    def state_space(self, outputs: Sequence[str] = ("charge",)) -> control.StateSpace:
        """python-control StateSpace from the actuator voltages to the stacked ``outputs``."""
        Cs, Ds, names = [], [], []
        for name in outputs:
            C, D = self.output(name)
            Cs.append(C)
            Ds.append(D)
            names += [f"{name}[{k}]" for k in range(C.shape[0])]
        return control.ss(self.A, self.B, np.vstack(Cs), np.vstack(Ds),
                          inputs=[f"V[{k}]" for k in self.actuators], outputs=names)

    def poles(self) -> NDArray[np.complex128]:
        """Open-loop eigenvalues of A [1/s] (sorted by |imag|)."""
        lam = np.linalg.eigvals(self.A)
        return lam[np.argsort(np.abs(lam.imag), kind="stable")]

    def residues(self, actuator: int = 0, sensor: int = 0) -> FloatArray:
        """Modal residues r_k (n,) of the charge transfer function sensor <- actuator (indices
        into ``sensors`` / ``actuators``) [C / (V s^2)]."""
        return self.Cm[sensor] * self.Bm[:, actuator]

    def zeros(self, actuator: int = 0, sensor: int = 0, output: str = "charge"
              ) -> NDArray[np.complex128]:
        """Transmission zeros [1/s] of the SISO channel sensor <- actuator of ``output``."""
        C, D = self.output(output)
        sys = control.ss(self.A, self.B[:, [actuator]], C[[sensor]], D[[sensor]][:, [actuator]])
        return np.asarray(control.zeros(sys))

    def frequency_response(self, omega: ArrayLike, actuator: int = 0, sensor: int = 0,
                           output: str = "charge") -> NDArray[np.complex128]:
        """G(j omega) of the channel sensor <- actuator of ``output``; omega [rad/s]."""
        C, D = self.output(output)
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        sys = control.ss(self.A, self.B[:, [actuator]], C[[sensor]], D[[sensor]][:, [actuator]])
        return np.asarray(sys(1j * w)).reshape(-1)

    def dc_gain(self, actuator: int = 0, sensor: int = 0, output: str = "charge") -> float:
        """G(0) of the channel (undamped static gain sum r_k / omega_k^2 + feedthrough)."""
        C, D = self.output(output)
        x = np.linalg.solve(self.A, -self.B[:, actuator])
        return float(C[sensor] @ x + D[sensor, actuator])


def static_correction(patched: PatchedBeam, beam: FEMBeam, model: PiezoBeamModel
                      ) -> FloatArray:
    """Static correction (m_s, m_a) [C/V] of ``model``'s charge output: the full FEM static
    charge per volt, C K^-1 f_a on ``beam`` (supports as set), minus the retained modes'
    sum r_k / omega_k^2 (the truncated modes' quasi-static contribution)."""
    out = np.zeros((len(model.sensors), len(model.actuators)))
    for j, a in enumerate(model.actuators):
        u = beam.static(patched.fem_load(beam, a))
        for i, s in enumerate(model.sensors):
            q_full = patched.fem_load(beam, s) @ u  # g_s [theta(x2) - theta(x1)]
            r = model.Cm[i] * model.Bm[:, j]
            out[i, j] = q_full - float(np.sum(r / model.omega**2))
    return out


# --------------------------------------------------------------------------------------------
# closed loops and modal damping by mode identity
# --------------------------------------------------------------------------------------------
def closed_loop_matrix(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike,
                       controller: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]
                       ) -> FloatArray:
    """Closed-loop matrix of the plant (A, B, C, D) under u = Ck xk + Dk y,
    xk' = Ak xk + Bk y; state (x, xk). Algebraic loop resolved with (I - Dk D)^-1."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(m, dtype=float)) for m in controller)
    nk = Ak.shape[0] if Ak.size else 0
    m = B.shape[1]
    E = np.linalg.inv(np.eye(m) - Dk @ D)  # u = E (Ck xk + Dk C x)
    top = np.hstack([A + B @ E @ Dk @ C, B @ E @ Ck]) if nk else A + B @ E @ Dk @ C
    if not nk:
        return top
    y_x = C + D @ E @ Dk @ C
    y_k = D @ E @ Ck
    bottom = np.hstack([Bk @ y_x, Ak + Bk @ y_k])
    return np.vstack([top, bottom])


def match_modes(model: PiezoBeamModel, A_cl: ArrayLike
                ) -> tuple[NDArray[np.complex128], FloatArray, FloatArray]:
    """Closed-loop eigenvalues matched to the open-loop modes by MAC.

    The open-loop mode k has the state-space eigenvector (e_k, lambda_k e_k) on the plant
    states (zero on controller states); each closed-loop eigenvector v (upper half plane,
    and real ones) is compared through MAC = |phi^H v|^2 / (|phi|^2 |v|^2), and the
    assignment maximising the total MAC (scipy's linear_sum_assignment) picks one eigenvalue
    per mode. Returns (lambda (n,), zeta (n,) = -Re / |lambda|, mac (n,)).
    """
    A_cl = np.asarray(A_cl, dtype=float)
    lam_cl, V = np.linalg.eig(A_cl)
    keep = lam_cl.imag >= -1e-12 * np.abs(lam_cl)
    lam_cl, V = lam_cl[keep], V[:, keep]
    n = model.n
    lam_ol = np.array([-(model.Dm[k, k]) / 2 + 1j * np.sqrt(max(model.omega[k] ** 2
                                                                 - model.Dm[k, k] ** 2 / 4,
                                                                 0.0)) for k in range(n)])
    P = np.zeros((A_cl.shape[0], n), dtype=complex)
    P[np.arange(n), np.arange(n)] = 1.0
    P[n + np.arange(n), np.arange(n)] = lam_ol
    num = np.abs(P.conj().T @ V) ** 2
    den = np.outer(np.sum(np.abs(P) ** 2, axis=0), np.sum(np.abs(V) ** 2, axis=0))
    mac = num / den
    rows, cols = scipy.optimize.linear_sum_assignment(-mac)
    order = np.argsort(rows)
    lam = lam_cl[cols[order]]
    return lam, -lam.real / np.abs(lam), mac[rows[order], cols[order]]


def max_real_part(A_cl: ArrayLike) -> float:
    """Largest real part of the eigenvalues of A_cl [1/s] (< 0: asymptotically stable)."""
    return float(np.max(np.linalg.eigvals(np.asarray(A_cl, dtype=float)).real))


def zoh(A: ArrayLike, B: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation (Phi, Gamma) of x' = A x + B u over dt [s], from one
    matrix exponential of the augmented matrix [[A, B], [0, 0]] dt (scipy.linalg.expm)."""
    A = np.asarray(A, dtype=float)
    B = np.atleast_2d(np.asarray(B, dtype=float))
    if B.shape[0] != A.shape[0]:
        B = B.T
    n, m = A.shape[0], B.shape[1]
    Maug = np.zeros((n + m, n + m))
    Maug[:n, :n] = A * dt
    Maug[:n, n:] = B * dt
    E = scipy.linalg.expm(Maug)
    return E[:n, :n], E[:n, n:]

