"""Scenario kind ``"hub-spinup"``: a flexible beam clamped to a hub whose angle is prescribed,
bending in the plane of rotation, spun up by a cycloidal ramp to a constant rate.

Model
-----
The beam is a planar :class:`~flexdyn.beam.floating.FloatingBeam` with a clamped-free
:class:`~flexdyn.beam.analytic.AnalyticBasis` (optionally with a tip mass), root frame F
(``s_ref = s_origin = 0``). The hub turns about the world z axis (the spin axis; gravity acts
along it and does not enter the in-plane motion, so the body's gravity is zero). The root
section sits at the hub radius R, so the frame coordinates are prescribed::

    q_P = (R cos theta, R sin theta, theta),   v_P = dq_P/dt,   a_P = d2q_P/dt2,
    theta(t) = cycloidal ramp to the rate Omega over T (flexdyn.control.trajectories.CycloidalRamp),

and only the modal coordinates eta (n,) are free. Partitioning the floating body's equations
M(q) a + b(q, v) = Q (free rows e, prescribed rows P, no generalised force on e)::

    M_ee eta'' = -(b_e + M_eP a_P),        Q_P = M_Pe eta'' + M_PP a_P + b_P,

Q_P is the generalised force the hub exerts through the clamp; the hub torque about the spin axis
is tau = Q_theta + x Q_y - y Q_x [N m] (its power tau thetadot = Q_P . v_P). State
x = (eta, etadot, W_in, W_diss) (2n + 2,), W_in' = Q_P . v_P, W_diss' = etadot^T D etadot (modal
damping D = diag(2 zeta omega_i), zero by default), so the energy balance
T + V - T(0) - V(0) - W_in + W_diss = 0 is an independent check (T = v^T M v / 2,
V = eta^T K eta / 2). Kane's prescribed-motion partition: Kane, Ryan & Banerjee, "Dynamics of a
cantilever beam attached to a moving base", J. Guidance 10(2), 1987 (KRB), whose spin-up example
(L = 10 m, EI = 14000 N m^2, rhoA = 1.2 kg/m, Omega = 6 rad/s reached in T = 15 s) is the
shipped scenario.

Why the stiffening matters
--------------------------
About the steady spin (constant Omega, eta = 0) the eta equations linearise to
eta'' + (K + Omega^2 K_G - Omega^2 M_t) eta = 0 (mass-normalised modes, M_t = M_ee = I the
transverse mass: rotating-frame softening; K_G from the foreshortening: centrifugal stiffening).
With K_G the first in-plane frequency is omega_1^2 + (S_1 - 1) Omega^2 > 0 (Southwell, S_1 - 1 =
0.193 for a uniform cantilever): bounded for every Omega. The floating body with
``foreshortening=False`` (``stiffening = false`` here) drops K_G but keeps the softening: then
the eta equations are exactly linear, eta'' + (K - Omega^2 I) eta = -M_e,theta theta'', and for
Omega > omega_1 the first mode grows as exp(sigma t), sigma = sqrt(Omega^2 - omega_1^2) (the
divergence KRB found in the "conventional" linear theory). :func:`linearise` gives the state
matrix of either model by central differences of :meth:`HubSpinupSystem.eta_acceleration`.

Tip deflection in the rotating frame: v(L, t) = Phi_v(L) eta (the foreshortening moves the tip
along the beam, not across it). Units SI (m, rad, s, N m, J).

Tables
------
``[hub_beam]``: ``length`` (m), either ``EI`` (N m^2, in-plane) and ``rhoA`` (kg/m) or ``E``
(Pa), ``rho`` (kg/m^3) and ``section = [B, H]`` (m; H in the plane of rotation, EI = E B H^3/12),
``tip_mass`` (kg), ``modes``, ``damping_ratio``. ``[hub_spinup]``: ``rate`` (rad/s) or
``rate_ratio`` (Omega / omega_1, exactly one of them), ``ramp_time`` (s), ``hub_radius`` (m),
``stiffening`` (true: full model; false: the no-stiffening demonstration model). A hub-spinup
file has no robots: write ``robots = []`` at the top.

Metrics (case ``full`` or ``no_stiffening``): ``max_tip_deflection_m`` (max |v(L)|),
``max_tip_deflection_after_ramp_m``, ``omega1_rad_s`` (first non-rotating bending frequency,
with the tip mass), ``final_rate_rad_s``, ``rate_ratio``, ``stiffening``,
``rotating_omega1_rad_s`` (first frequency of the linearised model at Omega; None if unstable),
``growth_rate_1_s`` (largest real part of its eigenvalues: sigma > 0 when unstable),
``max_hub_torque_nm``, and from :func:`~flexdyn.scenario.runner.simulate_system`
``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.control.trajectories import CycloidalRamp
from flexdyn.errors import FlexdynError, NonPhysicalError, ScenarioError, check_nonnegative
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import register_runner, settings_from, simulate_system
from flexdyn.scenario.schema import Field, nonnegative, positive, register_table
from flexdyn.sim.integrators import case_label
from flexdyn.sim.result import SimulationResult

__all__ = ["HubSpinupSystem", "build_hub_spinup", "linearise", "rotating_frequencies",
           "run_hub_spinup", "plot_hub_spinup"]

H_LIN = 1e-7  # central-difference step on (eta, etadot) [mass-normalised units] in linearise


def _two_positive(v: Any) -> str | None:
    return None if len(v) == 2 and all(x > 0 for x in v) else "[B, H] with B, H > 0 (m)"


def _modes(v: Any) -> str | None:
    return None if 1 <= v <= 20 else "an integer in 1..20"


HUB_BEAM = {
    "length": Field("float", required=True, check=positive, doc="L, m"),
    "EI": Field("float", check=positive, doc="in-plane bending stiffness, N m^2"),
    "rhoA": Field("float", check=positive, doc="mass per length, kg/m"),
    "E": Field("float", check=positive, doc="Young's modulus, Pa (with rho, section)"),
    "rho": Field("float", check=positive, doc="density, kg/m^3"),
    "section": Field("vector", length=2, check=_two_positive,
                     doc="[B, H] rectangle, m; H in the plane of rotation"),
    "tip_mass": Field("float", default=0.0, check=nonnegative, doc="kg at s = L"),
    "modes": Field("int", default=5, check=_modes, doc="clamped-free modes kept"),
    "damping_ratio": Field("float", default=0.0, check=nonnegative,
                           doc="modal damping ratio zeta of every mode"),
}
HUB_SPINUP = {
    "rate": Field("float", check=positive, doc="final rate Omega, rad/s"),
    "rate_ratio": Field("float", check=positive, doc="final rate as Omega / omega_1"),
    "ramp_time": Field("float", required=True, check=positive, doc="cycloidal ramp T, s"),
    "hub_radius": Field("float", default=0.0, check=nonnegative, doc="R, m"),
    "stiffening": Field("bool", default=True,
                        doc="false: drop the foreshortening (no centrifugal stiffening)"),
}
register_table("hub_beam", Field("table", table=HUB_BEAM))
register_table("hub_spinup", Field("table", table=HUB_SPINUP))


class HubSpinupSystem:
    """Beam on a hub with prescribed angle (module docstring), for
    :func:`flexdyn.sim.integrators.integrate`. State x = (eta, etadot, W_in, W_diss) (2n + 2,).

    Parameters: ``props`` (:class:`BeamProperties`, in-plane EIz), ``ramp``
    (:class:`CycloidalRamp`, theta in rad), ``modes`` n, ``tip_mass`` [kg], ``hub_radius`` R [m],
    ``stiffening`` (False: ``FloatingBeam(..., foreshortening=False)``), ``damping_ratio`` zeta.
    """

    def __init__(self, props: BeamProperties, ramp: CycloidalRamp, *, modes: int = 5,
                 tip_mass: float = 0.0, hub_radius: float = 0.0, stiffening: bool = True,
                 damping_ratio: float = 0.0) -> None:
        self.props = props
        self.ramp = ramp
        self.hub_radius = check_nonnegative("hub_radius", hub_radius)
        self.stiffening = bool(stiffening)
        zeta = check_nonnegative("damping_ratio", damping_ratio)
        self.basis = AnalyticBasis(props, "clamped-free", modes, plane="v", tip_mass=tip_mass)
        n = self.n = self.basis.n
        D = np.diag(2.0 * zeta * self.basis.omega) if zeta > 0 else None
        L = props.length
        self.body = FloatingBeam(self.basis, tip_mass=tip_mass, damping=D,
                                 gravity=[0.0, 0.0], foreshortening=self.stiffening)
        self.data = self.body.create_data()
        self.omega1 = float(self.basis.omega[0])
        self.phi_tip = np.ascontiguousarray(self.basis.shapes(np.array([L]), "v", 0)[0])
        self.units = {"theta": "rad", "thetadot": "rad/s", "eta": "1", "etadot": "1/s",
                      "tip_deflection": "m", "hub_torque": "N m", "kinetic_energy": "J",
                      "potential_energy": "J", "work_in": "J", "work_diss": "J"}
        self._q = np.zeros(3 + n)
        self._v = np.zeros(3 + n)
        self._aP = np.zeros(3)
        self._dx = np.zeros(2 * n + 2)

    # -- kinematics of the hub ---------------------------------------------------------------
    def initial_state(self, eta0: Any = None, etadot0: Any = None) -> np.ndarray:
        """x0 = (eta0, etadot0, 0, 0); zeros by default (beam at rest, undeformed)."""
        n = self.n
        e0 = np.zeros(n) if eta0 is None else np.asarray(eta0, dtype=float)
        ed0 = np.zeros(n) if etadot0 is None else np.asarray(etadot0, dtype=float)
        for name, vec in (("eta0", e0), ("etadot0", ed0)):
            if vec.shape != (n,) or not np.isfinite(vec).all():
                raise NonPhysicalError(f"{name}: expected {n} finite values, got {vec.tolist()}",
                                       name=name, expected=n, got=vec.tolist())
        return np.concatenate([e0, ed0, [0.0, 0.0]])

    def _frame(self, th: float, thd: float, thdd: float, eta: np.ndarray,
               etad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full q, v (work arrays) and the prescribed acceleration a_P (3,)."""
        R, c, s = self.hub_radius, math.cos(th), math.sin(th)
        q, v, aP = self._q, self._v, self._aP
        q[0], q[1], q[2] = R * c, R * s, th
        v[0], v[1], v[2] = -R * s * thd, R * c * thd, thd
        aP[0] = -R * (c * thd * thd + s * thdd)
        aP[1] = R * (-s * thd * thd + c * thdd)
        aP[2] = thdd
        q[3:] = eta
        v[3:] = etad
        return q, v, aP

    def _solve(self, th: float, thd: float, thdd: float, eta: np.ndarray,
               etad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          np.ndarray]:
        """(q, v, eta'', Q_P, M): the partitioned equations of the module docstring."""
        q, v, aP = self._frame(th, thd, thdd, eta, etad)
        M = self.body.mass_matrix(self.data, q)  # data.M: not touched by bias()
        b = self.body.bias(self.data, q, v)
        Mee, MeP = M[3:, 3:], M[3:, :3]
        etadd = np.linalg.solve(Mee, -(b[3:] + MeP @ aP))
        QP = MeP.T @ etadd + M[:3, :3] @ aP + b[:3]
        return q, v, etadd, QP, M

    def eta_acceleration(self, eta: np.ndarray, etad: np.ndarray, theta: float,
                         thetadot: float, thetaddot: float) -> np.ndarray:
        """eta'' (n,) for a given hub motion (theta [rad], rate [rad/s], acceleration
        [rad/s^2]) and modal state: M_ee^-1 (-(b_e + M_eP a_P))."""
        return self._solve(theta, thetadot, thetaddot, np.asarray(eta, float),
                           np.asarray(etad, float))[2].copy()

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        n = self.n
        th, thd, thdd = self.ramp(t)
        eta, etad = x[:n], x[n:2 * n]
        _, v, etadd, QP, _ = self._solve(th, thd, thdd, eta, etad)
        dx = self._dx
        dx[:n] = etad
        dx[n:2 * n] = etadd
        dx[2 * n] = QP @ v[:3]
        dx[2 * n + 1] = 0.0 if self.body.D is None else etad @ self.body.D @ etad
        return dx.copy()

    def outputs(self, t: float, x: np.ndarray) -> dict[str, Any]:
        n = self.n
        th, thd, thdd = self.ramp(t)
        eta, etad = x[:n], x[n:2 * n]
        q, v, _, QP, M = self._solve(th, thd, thdd, eta, etad)
        torque = QP[2] + q[0] * QP[1] - q[1] * QP[0]
        return {"theta": th, "thetadot": thd, "eta": eta.copy(), "etadot": etad.copy(),
                "tip_deflection": float(self.phi_tip @ eta), "hub_torque": float(torque),
                "kinetic_energy": 0.5 * float(v @ M @ v),
                "potential_energy": 0.5 * float(eta @ self.body.K @ eta),
                "work_in": x[2 * n], "work_diss": x[2 * n + 1]}

    def metrics(self, chans: dict[str, np.ndarray]) -> dict[str, Any]:
        Omega = self.ramp.rate
        lam = np.linalg.eigvals(linearise(self, Omega))
        growth = float(lam.real.max())
        freqs = rotating_frequencies(self, Omega)
        out: dict[str, Any] = {"omega1_rad_s": self.omega1, "final_rate_rad_s": Omega,
                               "rate_ratio": Omega / self.omega1, "stiffening": self.stiffening,
                               "growth_rate_1_s": growth,
                               "rotating_omega1_rad_s": (float(2 * math.pi * freqs[0])
                                                         if growth < 1e-6 * Omega and freqs.size
                                                         else None)}
        v = np.abs(np.asarray(chans.get("tip_deflection", np.zeros(1)), dtype=float))
        out["max_tip_deflection_m"] = float(v.max()) if v.size else None
        thd = np.asarray(chans.get("thetadot", np.zeros(0)), dtype=float)
        after = v[thd >= Omega] if thd.shape == v.shape else v[:0]  # ramp over: rate == Omega
        out["max_tip_deflection_after_ramp_m"] = float(after.max()) if after.size else None
        tau = np.asarray(chans.get("hub_torque", np.zeros(1)), dtype=float)
        out["max_hub_torque_nm"] = float(np.abs(tau).max()) if tau.size else None
        return out


def linearise(system: HubSpinupSystem, Omega: float, h: float = H_LIN) -> np.ndarray:
    """State matrix A (2n, 2n) of z = (eta, etadot) about eta = 0 with the hub turning at the
    constant rate Omega [rad/s] (theta'' = 0), by central differences of
    :meth:`HubSpinupSystem.eta_acceleration` (exact for the linear no-stiffening model up to
    round-off; O(h^2) otherwise). theta = 0 without loss of generality (rotation invariance)."""
    n = system.n

    def f(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[n:], system.eta_acceleration(z[:n], z[n:], 0.0, Omega, 0.0)])

    z0 = np.zeros(2 * n)
    return np.column_stack([(f(z0 + h * e) - f(z0 - h * e)) / (2.0 * h)
                            for e in np.eye(2 * n)])


def rotating_frequencies(system: HubSpinupSystem, Omega: float) -> np.ndarray:
    """Frequencies [Hz] of the oscillatory eigenvalues (Im > 0) of :func:`linearise`, sorted."""
    lam = np.linalg.eigvals(linearise(system, Omega))
    return np.sort(lam.imag[lam.imag > 1e-9 * max(1.0, abs(Omega))]) / (2.0 * math.pi)


def _props(beam: dict[str, Any], file: str) -> BeamProperties:
    L = beam["length"]
    direct = [k for k in ("EI", "rhoA") if k in beam]
    material = [k for k in ("E", "rho", "section") if k in beam]
    if len(direct) == 2 and not material:
        return BeamProperties.planar(L, beam["EI"], beam["rhoA"])
    if len(material) == 3 and not direct:
        B, H = beam["section"]
        return BeamProperties.from_material(L, Material(E=beam["E"], rho=beam["rho"],
                                                        G=beam["E"] / 2.6),
                                            Section.rect(B, H))
    raise ScenarioError(f"{file}: hub_beam: expected either EI and rhoA, or E, rho and section, "
                        f"got {', '.join(direct + material) or 'none of them'}", file=file,
                        key="hub_beam", expected="EI + rhoA | E + rho + section",
                        got=direct + material)


def build_hub_spinup(scenario: Scenario) -> tuple[HubSpinupSystem, np.ndarray]:
    """The :class:`HubSpinupSystem` and initial state (rest) of a ``hub-spinup`` scenario."""
    d = scenario.data
    file = str(scenario.path)
    for key in ("hub_beam", "hub_spinup"):
        if key not in d:
            raise ScenarioError(f"{file}: {key}: expected a [{key}] table for kind "
                                f"'hub-spinup', got nothing", file=file, key=key,
                                expected=f"[{key}]", got=None)
    if d.get("robots"):
        raise ScenarioError(f"{file}: robots: expected none for kind 'hub-spinup' (write "
                            f"robots = []), got {len(d['robots'])}", file=file, key="robots",
                            expected=0, got=len(d["robots"]))
    beam, hub = d["hub_beam"], d["hub_spinup"]
    props = _props(beam, file)
    given = [k for k in ("rate", "rate_ratio") if k in hub]
    if len(given) != 1:
        raise ScenarioError(f"{file}: hub_spinup: expected exactly one of rate, rate_ratio, got "
                            f"{given or 'neither'}", file=file, key="hub_spinup.rate",
                            expected="rate | rate_ratio", got=given)
    try:
        probe = AnalyticBasis(props, "clamped-free", 1, plane="v", tip_mass=beam["tip_mass"])
        omega1 = float(probe.omega[0])
        rate = hub["rate"] if "rate" in hub else hub["rate_ratio"] * omega1
        system = HubSpinupSystem(props, CycloidalRamp(rate, hub["ramp_time"]),
                                 modes=beam["modes"], tip_mass=beam["tip_mass"],
                                 hub_radius=hub["hub_radius"], stiffening=hub["stiffening"],
                                 damping_ratio=beam["damping_ratio"])
    except FlexdynError as exc:
        raise ScenarioError(f"{file}: hub_beam: {exc}", file=file, key="hub_beam",
                            expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    return system, system.initial_state()


def run_hub_spinup(scenario: Scenario, progress: bool | None = None
                   ) -> dict[str, SimulationResult]:
    """One case, ``full`` or ``no_stiffening``; on divergence the SimulationDivergedError
    carries the partial result (``result``, and ``results`` by case)."""
    system, x0 = build_hub_spinup(scenario)
    case = "full" if system.stiffening else "no_stiffening"
    settings = settings_from(scenario.data["simulation"], scenario)
    try:
        with case_label(case):
            res = simulate_system(system, x0, settings, progress)
    except FlexdynError as exc:
        if getattr(exc, "result", None) is not None:
            exc.results = {case: exc.result}  # type: ignore[attr-defined]
        raise
    return {case: res}


def plot_hub_spinup(out_dir: Path, scenario: Scenario,
                    results: dict[str, SimulationResult]) -> list[Path]:
    """``CASE_hub_spinup.png``: hub rate, tip deflection in the rotating frame and hub torque
    versus time. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    files = []
    for case, r in results.items():
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.5, 6.5))
        axes[0].plot(r.t, r["thetadot"])
        w1 = r.metrics.get("omega1_rad_s")
        if w1:
            axes[0].axhline(w1, color="C3", ls="--", lw=1.0, label="omega_1 (non-rotating)")
            axes[0].legend(fontsize=8)
        axes[0].set_ylabel("hub rate [rad/s]")
        axes[1].plot(r.t, r["tip_deflection"])
        axes[1].set_ylabel("tip deflection v(L) [m]")
        axes[2].plot(r.t, r["hub_torque"])
        axes[2].set_ylabel("hub torque [N m]")
        axes[-1].set_xlabel("t [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{scenario.name} / {case} ({r.status})", fontsize=10)
        save_figure(fig, Path(out_dir) / f"{case}_hub_spinup.png", files)
    return files


register_runner("hub-spinup", run_hub_spinup, plotter=plot_hub_spinup)
