"""The S2 plant: the source's platform, orbit and two flexible links, with the choices the
source leaves open (SEEDS.md S2; Karray, Modi & Chan, "Path planning with obstacle avoidance
as applied to a class of space based flexible manipulators", Acta Astronautica 37, 1995).

Numbers read from the ``[s2]`` table of ``flexdyn/scenarios/s2.toml`` (stated there once):

* Platform (:class:`~flexdyn.assembly.platform.Platform2D`): mass 240 120 kg, I_p = 2.67e8
  kg m^2 about the orbit normal, I_t = I_p, I_a = 0.0027 I_p about its long axis (the source's
  ratios), long axis radial (the stable gravity-gradient orientation), circular orbit of period
  6000 s. Its centre of mass translates (Hill's equations) unless ``translation`` is off.
* Arm (``urdf/s2_space_arm.urdf``): two uniform links 7.5 m, 1800 kg (I about the joint
  33 750 kg m^2), hubs and payload chosen by this project, mounted ``base_offset`` = 50 m from
  the platform's centre of mass along its long axis. Joint angles: theta_1 from the platform's
  long axis (the source's "horizontal": the axis the base sits on), theta_2 of link 2 relative
  to link 1, both counter-clockwise about the orbit normal.
* Bending stiffness (:func:`derive_stiffness`): both links share one EI, chosen so that link 1's
  clamped-mass assumed-modes basis (carrying link 2, hub 2 and the payload, stretched straight)
  has its first frequency at ``bending_hz`` = 0.16 Hz (the source's number): EI = 6.53e5 N m^2.
  That reading deflects the links far beyond the small-deflection model under the source's
  manoeuvre (flexible PD: link 1 |w|/L = 0.12, link 2 0.26): :func:`check_deflections` raises
  :class:`~flexdyn.errors.DeflectionRangeError` on it. The study runs the reading EI x
  ``ei_scale`` (8: first frequency 0.45 Hz), the softest round factor that keeps every case
  below the bound ``max_deflection_ratio`` (0.05).
* Elastic, dissipative joints (Spong's model, :class:`~flexdyn.flexarm.model.FlexibleJoint`):
  stiffness ``joint_stiffness`` = 1e7 N m/rad and damping ``joint_damping`` = 1e5 N m s/rad
  (joint 1 locked-motor frequency about 1.2 Hz, damping ratio about 0.1; the source gives
  none); the hubs' 5000 kg m^2 are the link-side motor inertias.
* Orbital terms on the arm (Hill's field over the links' mass points, ``orbital_terms``) are
  off by default: their accelerations, 3 n^2 x ~ 2e-4 m/s^2 at 57 m from the orbit's reference
  point and 2 n |v| ~ 6e-3 m/s^2 at the tip's 3 m/s, are 4e-5 and 1e-3 of the arm's own (about
  5 m/s^2 at the tip during the slew), and they cost ten times the rest of the dynamics in
  Python. The platform always feels the orbit (gravity-gradient pitch torque, Hill's equations
  for its centre of mass); the arm then moves as in the orbiting frame without field, and the
  Jacobi integral (kinetic energy relative to the orbiting frame plus the platform's
  potential) is still conserved.
* 2 assumed modes per link (the source's first two cantilever modes, here clamped-mass), modal
  damping ``modal_damping_ratio`` per case.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.assembly.platform import Platform2D, orbit_rate
from flexdyn.errors import DeflectionRangeError
from flexdyn.flexarm import FlexArm, FlexibleJoint, read_skeleton
from flexdyn.flexarm.skeleton import Skeleton

Array = NDArray[np.float64]

__all__ = ["derive_stiffness", "skeleton", "platform", "patches", "build_arm",
           "check_deflections", "deflection_ratios", "first_frequency_hz",
           "fixed_base_twin"]


def derive_stiffness(sk: Skeleton, bending_hz: float, n_modes: int = 2) -> float:
    """EI [N m^2] that puts the first frequency of link 1's clamped-mass assumed-modes basis
    at ``bending_hz`` (the frequency scales as sqrt(EI) at fixed mass and carried inertia).

    Parameters
    ----------
    sk : Skeleton
        The arm (its link-1 beam data give the reference EI).
    bending_hz : float
        Target first bending frequency [Hz].
    n_modes : int
        Modes of the basis.
    """
    ref = FlexArm(sk, [0], n_modes=n_modes, gravity=None)
    f1 = float(ref.bases[0].frequencies_hz[0])
    return float(sk.links[0].beam.EIz) * (bending_hz / f1) ** 2


def skeleton(cfg: dict[str, Any]) -> Skeleton:
    """The arm's skeleton: the URDF ``cfg["urdf"]`` with the base at ``base_offset`` on the
    platform's long axis and both links' EI = derive_stiffness x ``ei_scale``.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    """
    sk = read_skeleton(cfg["urdf"])
    EI = derive_stiffness(sk, cfg["bending_hz"], cfg["n_modes"]) * cfg["ei_scale"]
    links = tuple(dataclasses.replace(lk, beam=dataclasses.replace(lk.beam, EIz=EI))
                  for lk in sk.links)
    return dataclasses.replace(sk, links=links, base=(float(cfg["base_offset"]), 0.0, 0.0))


def platform(cfg: dict[str, Any], orbit: bool = True, translation: bool = True) -> Platform2D:
    """The platform of the ``[s2]`` table, in orbit or (``orbit=False``) free-floating in an
    inertial frame.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    orbit : bool
        In the circular orbit of period ``orbit_period`` [s]; else inertial.
    translation : bool
        Free translation of its centre of mass.
    """
    Ip = cfg["platform_inertia"]
    n = orbit_rate(cfg["orbit_period"]) if orbit else None
    return Platform2D(cfg["platform_mass"], cfg["platform_axial_ratio"] * Ip, Ip, Ip,
                      orbit_rate=n, translation=translation)


def patches(cfg: dict[str, Any], voltage_limit: float | None) -> dict[int, list]:
    """The collocated PZT-5H pairs of each link (``piezo_pairs`` per link, the source's five;
    geometry chosen, the source gives none): pair k over [x0 + k pitch, x0 + k pitch + length]
    from the link's root, actuator on the +y face, sensor on -y, ``piezo_width`` wide and
    ``piezo_thickness`` thick, bonded ``patch_depth`` from the neutral axis.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    voltage_limit : float or None
        The actuators' saturation |V| <= limit [V]; None: unlimited (the ideal patches).
    """
    from flexdyn.beam.piezo import PZT_5H, collocated_pair

    out: dict[int, list] = {0: [], 1: []}
    for k in range(int(cfg["piezo_pairs"])):
        x1 = cfg["piezo_start"] + k * cfg["piezo_pitch"]
        pair = collocated_pair(PZT_5H, x1, x1 + cfg["piezo_length"], cfg["piezo_thickness"],
                               cfg["piezo_width"], voltage_limit=voltage_limit)
        for i in (0, 1):
            out[i].extend(pair)
    return out


def build_arm(cfg: dict[str, Any], flexible: bool = True, zeta: float = 0.0,
              orbit: bool = True, elastic_joints: bool = True,
              piezo: str | None = None) -> FlexArm:
    """The S2 arm on its platform (module docstring).

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    flexible : bool
        Flexible links (else rigid).
    zeta : float
        Modal damping ratio of the links.
    orbit : bool
        Platform in orbit (with Hill's field on the links too when ``orbital_terms`` of the
        table is on); else free-floating, inertial.
    elastic_joints : bool
        Elastic, dissipative joints (else rigid joints).
    piezo : str, optional
        ``"ideal"`` (the patches of :func:`patches` without a voltage limit) or
        ``"physical"`` (with ``piezo_voltage_limit``); None: no patches.
    """
    sk = skeleton(cfg)
    jt = FlexibleJoint(stiffness=cfg["joint_stiffness"], damping=cfg["joint_damping"])
    kw: dict[str, Any] = {}
    if piezo is not None:
        kw = {"patches": patches(cfg, None if piezo == "ideal" else cfg["piezo_voltage_limit"]),
              "patch_depth": cfg["patch_depth"]}
    return FlexArm(sk, [0, 1] if flexible else [], n_modes=cfg["n_modes"], gravity=None,
                   modal_damping_ratio=zeta, joints=[jt, jt] if elastic_joints else None,
                   platform=platform(cfg, orbit),
                   orbital_terms=bool(orbit and cfg["orbital_terms"]), **kw)


def fixed_base_twin(cfg: dict[str, Any], zeta: float, piezo: str) -> FlexArm:
    """The flexible arm of :func:`build_arm` (same links, joints and patches) on a fixed base:
    the design model of the vibration controller, with the platform held (it is 67 times the
    arm's mass and 1600 times its inertia about joint 1; its pitch stiffness in orbit,
    3 n^2 (I_t - I_a) / I_p ~ 3e-6 1/s^2, and Hill's unstable radial term leave no static
    equilibrium to linearise the free platform about).

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    zeta : float
        Modal damping ratio of the links.
    piezo : str
        ``"ideal"`` or ``"physical"`` (:func:`build_arm`).
    """
    sk = dataclasses.replace(skeleton(cfg), base=(0.0, 0.0, 0.0))
    jt = FlexibleJoint(stiffness=cfg["joint_stiffness"], damping=cfg["joint_damping"])
    return FlexArm(sk, [0, 1], n_modes=cfg["n_modes"], gravity=None, modal_damping_ratio=zeta,
                   joints=[jt, jt], patch_depth=cfg["patch_depth"],
                   patches=patches(cfg, None if piezo == "ideal"
                                   else cfg["piezo_voltage_limit"]))


def deflection_ratios(arm: FlexArm, delta: Array, stations: int = 41) -> Array:
    """max_t max_s |w_i(s, t)| / L_i of each link (nj,) from the modal history delta (nt, nd)
    (0 for rigid links).

    Parameters
    ----------
    arm : FlexArm
        The arm.
    delta : ndarray, shape (nt, nd)
        Modal coordinates over time.
    stations : int
        Stations per link.
    """
    out = np.zeros(arm.nj)
    delta = np.atleast_2d(delta)
    for i in arm.flexible:
        L = float(arm.skeleton.links[i].length)
        s = np.linspace(0.0, L, stations)
        w = delta[:, arm.delta_slices[i]] @ np.asarray(arm.bases[i].shapes(s, "v", 0), float).T
        out[i] = float(np.max(np.abs(w))) / L
    return out


def check_deflections(arm: FlexArm, delta: Array, bound: float, what: str) -> Array:
    """The ratios of :func:`deflection_ratios`; raise
    :class:`~flexdyn.errors.DeflectionRangeError` when one exceeds ``bound``.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    delta : ndarray, shape (nt, nd)
        Modal coordinates over time.
    bound : float
        Largest |w|/L of the small-deflection model.
    what : str
        The reading, named in the message.
    """
    r = deflection_ratios(arm, delta)
    k = int(np.argmax(r))
    if r[k] > bound:
        raise DeflectionRangeError(
            f"{what}: link {k + 1} deflects to |w|/L = {r[k]:.3g}, expected <= {bound:g} (the "
            "small-deflection range of the floating-frame beam); stiffen the reading "
            "(s2.ei_scale) or soften the manoeuvre", name=f"link{k + 1}", expected=bound,
            got=float(r[k]))
    return r


def first_frequency_hz(arm: FlexArm) -> float:
    """First frequency [Hz] of link 1's clamped-mass basis.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    """
    f = getattr(arm.bases[0], "frequencies_hz", None)
    return None if f is None else float(f[0])
