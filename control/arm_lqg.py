"""LQG vibration control of flexible-arm links through bonded piezoelectric patches, designed
about a configuration, and its re-linearising variant for arms whose modes change with pose.

Design model (:class:`ArmPatchModel`): the linear model of the arm about the static
equilibrium at the joint angles theta (:func:`flexdyn.flexarm.inversion.linear_model`,
B x'' + D x' + K x = B_v V, gravity in K), on the free coordinates with the joints held
(``locked=True``: the joint servo is taken as rigid; the locked-joint modes) or on every
coordinate with a joint PD law tau = -k_p theta - k_d theta' folded into K and D (``joint_pd``:
the modes of the servoed arm). Its normal modes Phi (K Phi = B Phi Omega^2, Phi^T B Phi = I)
give the modal model of :mod:`flexdyn.beam.electromechanical`,

    z'' + D_m z' + Omega^2 z = Phi^T B_v V,     y = C_q Phi z   (charges about the equilibrium),

with D_m = Phi^T D Phi, so :class:`~flexdyn.control.lqg.ModalLQG` designs the regulator (LQR
to a target damping ratio on the controllable modes of the first ``n_design``) and the Kalman
observer from the sensor charges on it unchanged (Preumont, *Vibration Control of Active
Structures*, 2011, ch. 13; Anderson & Moore, *Optimal Control*, 1990, ch. 8). By the
separation principle the design loop has the eigenvalues of A - B K and A - L C.

Controller (:class:`ArmLQG`, ``voltage(t, x)`` of :class:`~flexdyn.flexarm.FlexArmSystem`):
sampled every ``period`` T (its ``latch`` is called at every step start; the command is held
in between, :class:`~flexdyn.control.sampled.ZeroOrderHold`). At sample k the compensator
(A - B K - L C, L, -K) has been advanced exactly over T with the previous charge held; the
voltages u_k = -K x_hat_k are saturated at the patches' limits. The measured charges are the
patch charges of the state minus those of the design equilibrium.

Re-linearisation (:class:`ReLinearisingLQG`): every ``every`` = N control periods the design
is redone about the current joint angles (read from the state, as encoders would): a new
linear model, modal model, regulator and observer, each of which satisfies the separation
principle at its own design point (the test checks it at each); the observer's estimate is
carried over by the mass-weighted projection of the estimated coordinates nu0 + Phi z onto the
new modes, z' = Phi'^T B' (nu0 + Phi z - nu0'), and likewise for the rates. Between redesigns
the law is the fixed LQG of the last design point (gain scheduling on a grid of one point at
a time). Cost per redesign: one central-difference linear model (2 n_nu evaluations of the
minimal-form terms) plus the two tuned Riccati designs (bench/results/arm_lqg.json reports
the CPU time); N is chosen so that the pose moves little over N T (S2: N T = 0.1 s against
a 2 s manoeuvre).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.electromechanical import OUTPUTS, zoh
from flexdyn.control.lqg import ModalLQG
from flexdyn.control.sampled import ZeroOrderHold
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.inversion import free_coordinates, linear_model
from flexdyn.flexarm.model import FlexArm

Array = NDArray[np.float64]

__all__ = ["ArmPatchModel", "ArmLQG", "ReLinearisingLQG", "PatchVoltageLaw"]


def _indices(name: str, idx: Sequence[int], n: int) -> tuple[int, ...]:
    out = tuple(int(k) for k in idx)
    if not out or any(not 0 <= k < n for k in out) or len(set(out)) != len(out):
        raise ShapeError(f"{name}: expected distinct patch indices in [0, {n - 1}], got "
                         f"{tuple(idx)}", name=name, expected=f"[0, {n - 1}]", got=tuple(idx))
    return out


class ArmPatchModel:
    """Modal voltage -> charge model of a patched flexible arm about a configuration (module
    docstring); the interface of :class:`~flexdyn.beam.electromechanical.PiezoBeamModel`
    (``n``, ``omega``, ``Phi``, ``Bm``, ``Cm``, ``Dm``, ``zeta``, ``A``, ``B``, ``output``), so
    the laws of :mod:`flexdyn.control.vibration_feedback` and :mod:`flexdyn.control.lqg`
    close their loops on it.

    Parameters
    ----------
    arm : FlexArm
        An arm with patches (``FlexArm(patches=...)``).
    theta : array_like, shape (nj,)
        Joint angles [rad] of the design equilibrium.
    actuators, sensors : sequence of int
        Indices of the patches (``arm`` numbering) driven by voltages / read as charges.
    locked : bool
        Joints held (the free coordinates only); False: every coordinate, with ``joint_pd``.
    joint_pd : (array_like, array_like), optional
        (k_p (nj,) [N m/rad], k_d (nj,) [N m s/rad]) of a joint PD law about theta, folded
        into K and D on the actuated coordinates (only with ``locked=False``).

    Attributes
    ----------
    nu0 : ndarray, shape (n_nu,)
        Design equilibrium; ``coords`` the nu indices of the modal model; ``charge0``
        (n_sensors,) the sensor charges at nu0 [C]; ``Kr``, ``Mr`` (nc, nc) the reduced
        stiffness and mass.
    """

    def __init__(self, arm: FlexArm, theta: ArrayLike, actuators: Sequence[int] = (0,),
                 sensors: Sequence[int] = (1,), *, locked: bool = True,
                 joint_pd: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        if not arm.n_patches:
            raise NonPhysicalError("arm: expected an arm with piezoelectric patches, got none",
                                   name="patches", expected="FlexArm(patches=...)", got=None)
        self.arm = arm
        self.actuators = _indices("actuators", actuators, arm.n_patches)
        self.sensors = _indices("sensors", sensors, arm.n_patches)
        self.theta = np.asarray(theta, float).copy()
        lm = linear_model(arm, self.theta)
        self.linear = lm
        K, D = lm.K.copy(), lm.D.copy()
        if locked:
            if joint_pd is not None:
                raise NonPhysicalError("joint_pd: the joints are locked; expected locked=False "
                                       "with a joint PD law", name="joint_pd",
                                       expected="locked=False", got="locked=True")
            c = free_coordinates(arm)
        else:
            if joint_pd is None:
                raise NonPhysicalError("joint_pd: expected (k_p, k_d) with locked=False (the "
                                       "free arm has rigid-body modes), got None",
                                       name="joint_pd", expected="(k_p, k_d)", got=None)
            kp = np.broadcast_to(np.asarray(joint_pd[0], float), (arm.nj,))
            kd = np.broadcast_to(np.asarray(joint_pd[1], float), (arm.nj,))
            K += lm.E @ np.diag(kp) @ lm.E.T
            D += lm.E @ np.diag(kd) @ lm.E.T
            c = np.arange(arm.n_nu)
        self.locked = bool(locked)
        self.coords = c
        self.Kr, self.Mr, Dr = K[np.ix_(c, c)], lm.B[np.ix_(c, c)], D[np.ix_(c, c)]
        lam, Phi = scipy.linalg.eigh(self.Kr, self.Mr)
        if lam[0] <= 0.0:
            raise NonPhysicalError(f"model: expected positive stiffness about theta = "
                                   f"{self.theta.tolist()}, got omega^2 = {lam[0]:.3g}",
                                   name="stiffness", expected="> 0", got=float(lam[0]))
        n = lam.size
        self.n = n
        self.omega = np.sqrt(lam)
        self.Phi = Phi
        self.Bm = Phi.T @ lm.B_v[np.ix_(c, list(self.actuators))]
        self.Cm = lm.C_q[np.ix_(list(self.sensors), c)] @ Phi
        self.Dm = Phi.T @ Dr @ Phi
        self.zeta = np.diag(self.Dm) / (2.0 * self.omega)
        self.nu0 = lm.nu0.copy()
        q0, _ = arm.configure(self.nu0)
        self.charge0 = arm.patch_charges(q0)[list(self.sensors)]
        self.capacitance = arm.patch_capacitances[list(self.sensors)]
        self.feedthrough = np.zeros((len(self.sensors), len(self.actuators)))
        self.A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(lam), -self.Dm]])
        self.B = np.vstack([np.zeros((n, len(self.actuators))), self.Bm])

    def output(self, name: str) -> tuple[Array, Array]:
        """(C, D) of output ``name`` on the modal state (z, z'): 'charge' [C], 'current' [A]
        or 'voltage' [V] of the sensors (about the equilibrium).

        Parameters
        ----------
        name : str
            Output name.
        """
        Z = np.zeros_like(self.Cm)
        if name == "charge":
            return np.hstack([self.Cm, Z]), self.feedthrough.copy()
        if name == "current":
            return np.hstack([Z, self.Cm]), self.feedthrough.copy()
        if name == "voltage":
            c = 1.0 / self.capacitance[:, None]
            return c * np.hstack([self.Cm, Z]), self.feedthrough.copy()
        raise NonPhysicalError(f"output: expected 'charge', 'current' or 'voltage', got "
                               f"{name!r}", name="output", expected=OUTPUTS[:3], got=name)

    def residues(self, actuator: int = 0, sensor: int = 0) -> Array:
        """Modal residues r_k (n,) of the charge / voltage transfer function sensor <- actuator
        (indices into ``sensors`` / ``actuators``) [C / (V s^2)].

        Parameters
        ----------
        actuator, sensor : int
            Positions in ``actuators`` and ``sensors``.
        """
        return self.Cm[sensor] * self.Bm[:, actuator]

    def dc_gain(self, actuator: int = 0, sensor: int = 0) -> float:
        """Static charge per volt G(0) = sum r_k / omega_k^2 [C/V] of the channel.

        Parameters
        ----------
        actuator, sensor : int
            Positions in ``actuators`` and ``sensors``.
        """
        return float(np.sum(self.residues(actuator, sensor) / self.omega ** 2))

    def modal_state(self, q: ArrayLike, v: ArrayLike) -> Array:
        """(z, z') (2 n,) of an assembly state: the mass-weighted projection of nu - nu0 and
        nudot on the modes, z = Phi^T M_r (nu - nu0)[coords].

        Parameters
        ----------
        q, v : array_like, shape (nv,)
            Assembly coordinates and velocities.
        """
        arm = self.arm
        d = (arm.nu_of(q) - self.nu0)[self.coords]
        dd = (arm.S @ np.asarray(v, float))[self.coords]
        P = self.Phi.T @ self.Mr
        return np.concatenate([P @ d, P @ dd])


class ArmLQG:
    """Sampled LQG voltage law of a patched flexible arm, designed about one configuration
    (module docstring): ``voltage(t, x) -> (n_patches,)`` for
    :class:`~flexdyn.flexarm.FlexArmSystem`.

    Parameters
    ----------
    arm : FlexArm
        The arm (with patches).
    theta : array_like, shape (nj,)
        Joint angles [rad] of the design point.
    n_design : int
        Modes of the design model.
    target_zeta : float
        Target damping ratio of the controllable design modes, in (0, 1).
    period : float
        Control period T [s].
    actuators, sensors : sequence of int
        Patch indices (as many sensors as actuators).
    locked, joint_pd :
        The design model's joints (:class:`ArmPatchModel`).
    **design : Any
        ``voltage_limit`` [V] (a saturation of the law's own, beside the patches' limits);
        the rest passed to :class:`~flexdyn.control.lqg.ModalLQG` (``observer_zeta``,
        ``controllable_tol``, ``max_iter``, ``tol``, ``damped_modes``).

    Attributes
    ----------
    model : ArmPatchModel
        The current design model; ``lqg`` its :class:`~flexdyn.control.lqg.ModalLQG`;
        ``designs`` the number of designs made; ``x_hat`` (2 n_design,) the estimate;
        ``separation_errors`` (one per design) :meth:`separation_error` at each design point.
    """

    def __init__(self, arm: FlexArm, theta: ArrayLike, n_design: int, target_zeta: float,
                 period: float, actuators: Sequence[int] = (0,), sensors: Sequence[int] = (1,),
                 *, locked: bool = True, joint_pd: tuple[ArrayLike, ArrayLike] | None = None,
                 **design: Any) -> None:
        self.arm = arm
        self.n_design = int(n_design)
        self.target_zeta = float(target_zeta)
        self._opts = {"actuators": tuple(actuators), "sensors": tuple(sensors),
                      "locked": locked, "joint_pd": joint_pd}
        lim = design.pop("voltage_limit", None)
        self.voltage_limit = (np.inf if lim is None else float(lim))
        if not self.voltage_limit > 0:
            raise NonPhysicalError(f"voltage_limit: expected a value > 0 V, got {lim!r}",
                                   name="voltage_limit", expected="> 0", got=lim)
        self._design_kw = dict(design)
        self._hold = ZeroOrderHold(self._sample, period, initial=np.zeros(arm.n_patches))
        self.period = self._hold.period
        self.designs = 0
        self.separation_errors: list[float] = []
        self._design(np.asarray(theta, float))
        self.x_hat = np.zeros(2 * self.n_design)
        self._y_prev: Array | None = None

    def _design(self, theta: Array) -> None:
        self.model = ArmPatchModel(self.arm, theta, **self._opts)
        self.lqg = ModalLQG(self.model, self.n_design, self.target_zeta, **self._design_kw)
        Ak, Bk, Ck, _ = self.lqg.realisation()
        self._Phi_k, self._Gam_k = zoh(Ak, Bk, self.period)
        self._Ck = Ck
        self.designs += 1
        self.separation_errors.append(self.separation_error())

    def separation_error(self) -> float:
        """Largest relative distance between the eigenvalues of the current design loop
        (plant design model + compensator) and those of A - B K and A - L C, matched one to
        one (scipy's linear_sum_assignment): the separation principle holds to round-off.

        Returns
        -------
        float
            max |lambda_cl - lambda_ref| / |lambda_ref| over the matched pairs.
        """
        lam = np.linalg.eigvals(self.lqg.design_closed_loop())
        ref = np.concatenate([self.lqg.regulator_poles(), self.lqg.observer_poles()])
        cost = np.abs(lam[:, None] - ref[None, :]) / np.abs(ref)[None, :]
        i, j = scipy.optimize.linear_sum_assignment(cost)
        return float(cost[i, j].max())

    def sampled_loop_matrix(self, model: ArmPatchModel | None = None) -> Array:
        """Transition matrix over one period T of ``model`` (default the design model) under
        this sampled law: plant x_{k+1} = Phi x_k + Gamma u_k (zero-order hold), estimate
        x_hat_{k+1} = Phi_k x_hat_k + Gamma_k y_k, u_k = -K x_hat_k (no saturation); state
        (x, x_hat). Its eigenvalues z give the sampled loop's poles log(z) / T.

        Parameters
        ----------
        model : ArmPatchModel, optional
            The plant model (another pose's, or one with more modes).

        Returns
        -------
        ndarray, shape (2 n + 2 n_design, 2 n + 2 n_design)
            The transition matrix.
        """
        m = self.model if model is None else model
        Phi, Gam = zoh(m.A, m.B, self.period)
        C, _ = m.output("charge")
        return np.block([[Phi, Gam @ self._Ck], [self._Gam_k @ C, self._Phi_k]])

    def reset(self) -> None:
        """Forget the estimate and the held command (a new run)."""
        self.x_hat[:] = 0.0
        self._y_prev = None
        self._hold.reset()

    def set_estimate(self, x: ArrayLike) -> None:
        """Start the estimate at the design-mode coordinates of the state x (instead of 0):
        the estimation error is then zero and, by separation, only the regulator's poles are
        excited (a hold run that confirms the regulator's damping from an envelope).

        Parameters
        ----------
        x : array_like
            The system state (q, v, ...).
        """
        x = np.asarray(x, float)
        n, nd = self.arm.nv, self.n_design
        z = self.model.modal_state(x[:n], x[n:2 * n])
        self.x_hat = np.concatenate([z[:nd], z[self.model.n:self.model.n + nd]])

    def measurement(self, x: ArrayLike) -> Array:
        """Sensor charges about the design equilibrium (n_sensors,) [C] at the state x."""
        q = np.asarray(x, float)[:self.arm.nv]
        return self.arm.patch_charges(q)[list(self.model.sensors)] - self.model.charge0

    def _before_sample(self, t: float, x: Array) -> None:
        """Hook run at each sample before the command (the re-linearising variant)."""

    def _sample(self, t: float, x: Array) -> Array:
        self._before_sample(t, x)
        if self._y_prev is not None:
            self.x_hat = self._Phi_k @ self.x_hat + self._Gam_k @ self._y_prev
        self._y_prev = self.measurement(x)
        u = np.clip(self._Ck @ self.x_hat, -self.voltage_limit, self.voltage_limit)
        V = np.zeros(self.arm.n_patches)
        V[list(self.model.actuators)] = u
        return self.arm.saturate_voltages(V)

    def latch(self, t: float, x: ArrayLike) -> None:
        """Sample the law if a sample is due at t [s] (called by ``FlexArmSystem.begin_step``).

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The system state.
        """
        self._hold.latch(t, np.asarray(x, float))

    def __call__(self, t: float, x: ArrayLike) -> Array:
        """The held voltages (n_patches,) [V].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The system state (unused: the command changes in :meth:`latch`).
        """
        return self._hold(t)


class ReLinearisingLQG(ArmLQG):
    """:class:`ArmLQG` re-designed about the current joint angles every ``every`` control
    periods (module docstring).

    Parameters
    ----------
    *args, **kwargs :
        As :class:`ArmLQG`.
    every : int
        N >= 1: periods between redesigns.

    Attributes
    ----------
    design_points : list of ndarray
        The joint angles of every design, in order; ``design_times`` their times [s].
    """

    def __init__(self, *args: Any, every: int = 100, **kwargs: Any) -> None:
        if int(every) != every or every < 1:
            raise NonPhysicalError(f"every: expected an integer >= 1 (control periods), got "
                                   f"{every!r}", name="every", expected=">= 1", got=every)
        self.every = int(every)
        self._k = 0
        super().__init__(*args, **kwargs)
        self.design_points = [self.model.theta.copy()]
        self.design_times: list[float] = [0.0]

    def reset(self) -> None:
        super().reset()
        self._k = 0

    def _before_sample(self, t: float, x: Array) -> None:
        k = self._k
        self._k += 1
        if k == 0 or k % self.every:
            return
        arm = self.arm
        q = x[:arm.nv]
        old = self.model
        nd = self.n_design
        # estimate of the absolute coordinates from the old design, projected on the new one
        nu_hat = old.nu0.copy()
        nu_hat[old.coords] += old.Phi[:, :nd] @ self.x_hat[:nd]
        rate = np.zeros(arm.n_nu)
        rate[old.coords] = old.Phi[:, :nd] @ self.x_hat[nd:]
        self._design(arm.nu_of(q)[:arm.nj])
        new = self.model
        P = new.Phi[:, :nd].T @ new.Mr
        self.x_hat = np.concatenate([P @ (nu_hat - new.nu0)[new.coords], P @ rate[new.coords]])
        if self._y_prev is not None:  # the held charge, re-centred on the new equilibrium
            self._y_prev = self._y_prev + old.charge0 - new.charge0
        self.design_points.append(new.theta.copy())
        self.design_times.append(float(t))


class PatchVoltageLaw:
    """Any active-damping law of :mod:`flexdyn.control.vibration_feedback` (DVF, PPF, PD on the
    sensor voltage, or a :class:`~flexdyn.control.lqg.ModalLQG`) as the ``voltage(t, x)`` of
    a :class:`~flexdyn.flexarm.FlexArmSystem`, sampled every ``period`` (``latch`` at every
    step start, the command held in between).

    At each sample the law receives a :class:`~flexdyn.control.vibration_feedback.
    PatchMeasurement` of the sensor patches: the charges C_p q minus ``charge0`` (those of
    the design equilibrium) and the currents C_p v; its voltages go to the ``actuators``
    (saturated at the patches' limits).

    Parameters
    ----------
    arm : FlexArm
        The arm (with patches).
    law : callable
        ``law(t, PatchMeasurement) -> (m,)`` voltages [V].
    actuators, sensors : sequence of int
        Patch indices (``arm`` numbering), m of each.
    period : float
        Sampling period T [s].
    charge0 : array_like, optional
        (m,) charges of the equilibrium [C] (default 0).
    """

    def __init__(self, arm: FlexArm, law: Any, actuators: Sequence[int], sensors: Sequence[int],
                 period: float, charge0: ArrayLike | None = None) -> None:
        from flexdyn.control.vibration_feedback import PatchMeasurement

        self.arm = arm
        self.law = law
        self.actuators = list(_indices("actuators", actuators, arm.n_patches))
        self.sensors = list(_indices("sensors", sensors, arm.n_patches))
        self.charge0 = (np.zeros(len(self.sensors)) if charge0 is None
                        else np.asarray(charge0, float).reshape(-1))
        self._C = arm.patch_output_matrix()[self.sensors]
        self._meas = PatchMeasurement
        self._hold = ZeroOrderHold(self._sample, period, initial=np.zeros(arm.n_patches))
        self.period = self._hold.period

    def _sample(self, t: float, x: Array) -> Array:
        n = self.arm.nv
        m = self._meas(self._C @ x[:n] - self.charge0, self._C @ x[n:2 * n])
        V = np.zeros(self.arm.n_patches)
        V[self.actuators] = np.asarray(self.law(t, m), float).reshape(-1)
        return self.arm.saturate_voltages(V)

    def reset(self) -> None:
        """Forget the held command and the law's state."""
        self._hold.reset()
        reset = getattr(self.law, "reset", None)
        if reset is not None:
            reset()

    def latch(self, t: float, x: ArrayLike) -> None:
        """Sample the law if a sample is due at t [s].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The system state.
        """
        self._hold.latch(t, np.asarray(x, float))

    def __call__(self, t: float, x: ArrayLike) -> Array:
        """The held voltages (n_patches,) [V].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like
            The system state (unused).
        """
        return self._hold(t)
