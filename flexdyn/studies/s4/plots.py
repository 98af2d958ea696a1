"""Figures of study S4 (kind ``"s4-study"``), one PNG per figure family of the thesis's list of
figures (SEEDS.md S4: Chapter 2, assumed modes; Chapter 3, FEM and link combinations; Chapter 4,
passive and active damping; Chapter 5, trajectory control and planning), drawn from the
cases' :class:`~flexdyn.sim.result.SimulationResult` channels and metrics only.

Each figure is drawn when the cases it needs were run and skipped silently otherwise, so a run
of one group (``flexdyn run s4 --group NAME``) or one case writes only that group's figures.
Files (``out_dir``):

* ``frequency_map_<variant>.csv``: every ``frequency_map`` case, one row per configuration or
  payload (the time series as a table);
* ``frequency_map.png``: f1..f4 over theta2, assumed modes (lines) and FEM (dots), joints locked
  and free, flexible-rigid (thesis Fig. 3.17); ``frequency_payload.png``: f1, f2 against the
  payload mass (thesis Table 2.4);
* ``amm_vs_fem_joints.png``, ``amm_vs_fem_tips.png``: joint angles and both links' tip
  deflections, assumed modes against FEM (Figs. 3.18-3.21); ``amm_vs_fem_convergence.png``:
  rms tip difference to the finest mesh and run time against the elements per link
  (Figs. 3.22-3.23, and the run times of the issue);
* ``combinations_tips.png``: tip deflections of the link combinations, horizontal and vertical
  plane (Figs. 3.3-3.10); ``combinations_alternate.png``: full against alternate model
  (Figs. 3.12-3.15, when the ``*_alternate`` variants ran); ``positional_accuracy.png``: the tip
  path and the largest tip-position error per combination (Fig. 3.16);
* ``spatial_map.png``: the lowest in-plane, out-of-plane and torsion frequencies of the space
  frame over theta2 (Chapter 3's space-frame model);
* ``frozen_vs_varying.png``: joint angles and tip deflections with frozen and
  configuration-dependent frequencies (Figs. 2.18-2.21);
* ``trajectories_torques.png`` and ``trajectories_fft.png``: joint torques of the point-to-point
  moves (the rigid arm's dashed, channel ``tau_rigid``) and their amplitude spectra, one line
  per move with the most modes run (Figs. 5.23-5.37); ``trajectories_modes.png``: joint 1's
  torque with 1, 2, 3 modes per link (Figs. 2.15-2.17); ``trajectories_tips.png``: the last
  link's tip deflection (Fig. 5.38);
* ``damping_response.png`` (tip responses of the damping variants, Figs. 4.13-4.26) and
  ``damping_ratios.png`` (``zeta_mode1``, ``zeta_mode2`` per variant);
* ``control_tracking.png``: joint errors of computed torque with the four gain sets
  (Figs. 5.5-5.8); ``control_torques.png``: joint torques (Figs. 5.9-5.10, 5.17-5.18);
  ``control_circle.png``: the tip on the circle and its path error (Figs. 5.19-5.21);
  ``control_mismatch.png``: joint errors under the payload error, computed torque, integral
  action, robust law (Figs. 5.12-5.16); ``control_flexible.png``: joint errors and tip
  deflections with the flexible arm as plant (Fig. 5.11).

The figure-by-figure map, with the thesis figures that have no counterpart and why, is the
notebook ``notebooks/s4_two_link_flexible_arm.ipynb``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flexdyn.scenario.plots import save_figure  # noqa: E402
from flexdyn.sim.result import SimulationResult  # noqa: E402

__all__ = ["FIGURES", "amplitude_spectrum", "write_figures", "write_frequency_tables"]

Results = dict[str, SimulationResult]


def _group(results: Results, group: str) -> dict[str, SimulationResult]:
    """The cases of ``group`` as variant -> result, in run order."""
    return {c.split("/", 1)[1]: r for c, r in results.items() if c.split("/", 1)[0] == group}


def _timed(r: SimulationResult) -> bool:
    """True when the result is a time series (more than one sample)."""
    return len(r.t) > 1


def amplitude_spectrum(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of uniformly sampled signals.

    A_k = 2 |Y_k| / N for k >= 1 and A_0 = |Y_0| / N, Y = numpy.fft.rfft(y) along time: a
    sinusoid of amplitude a over a whole number of periods reads a at its frequency.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s], uniform.
    y : ndarray, shape (N,) or (N, k)
        Signals.

    Returns
    -------
    f : ndarray, shape (N // 2 + 1,)
        Frequencies [Hz].
    A : ndarray, shape (N // 2 + 1,) or (N // 2 + 1, k)
        Amplitudes, in the unit of y.
    """
    y = np.asarray(y, float)
    n = len(t)
    dt = (t[-1] - t[0]) / (n - 1)
    A = np.abs(np.fft.rfft(y, axis=0)) / n
    A[1:] *= 2.0
    return np.fft.rfftfreq(n, dt), A


def write_frequency_tables(out_dir: Path, results: Results) -> list[Path]:
    """``frequency_map_<variant>.csv`` for each ``frequency_map`` case: first column theta2
    [rad] (``payload``: the payload mass [kg]), then the frequency channels [Hz], assumed modes
    first."""
    files = []
    for variant, r in _group(results, "frequency_map").items():
        names = sorted(r.channels, key=lambda s: (s.endswith("_fem_hz"), s))
        head = ("payload_kg" if variant == "payload" else "theta2_rad") + "," + ",".join(names)
        tab = np.column_stack([r.t] + [r.channels[k] for k in names])
        path = out_dir / f"frequency_map_{variant}.csv"
        np.savetxt(path, tab, delimiter=",", header=head, comments="")
        files.append(path)
    return files


def _frequency_map(out_dir: Path, results: Results, files: list[Path]) -> None:
    maps = [(v, r) for v, r in _group(results, "frequency_map").items() if v != "payload"]
    if not maps:
        return
    fig, axes = plt.subplots(1, len(maps), figsize=(4.5 * len(maps), 3.6), squeeze=False)
    for ax, (variant, r) in zip(axes[0], maps, strict=True):
        deg = np.degrees(r.t)
        for k in range(1, 5):
            if f"f{k}_hz" in r.channels:
                ax.semilogy(deg, r.channels[f"f{k}_hz"], "-", label=f"f{k} AMM")
                ax.semilogy(deg, r.channels[f"f{k}_fem_hz"], "k.", ms=3)
        ax.set_xlabel("theta2 [deg]")
        ax.set_title(f"frequency_map/{variant}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("frequency [Hz] (dots: FEM)")
    axes[0][0].legend(fontsize=7)
    save_figure(fig, out_dir / "frequency_map.png", files)


def _frequency_payload(out_dir: Path, results: Results, files: list[Path]) -> None:
    r = _group(results, "frequency_map").get("payload")
    if r is None:
        return
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for ax, k in zip(axes, (1, 2), strict=True):
        ax.plot(r.t, r.channels[f"f{k}_hz"], "o-", label="assumed modes")
        ax.plot(r.t, r.channels[f"f{k}_fem_hz"], "kx", label="FEM")
        ax.set_xlabel("payload [kg]")
        ax.set_ylabel(f"f{k} [Hz]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("link 2 clamped at joint 2, frequencies against payload", fontsize=9)
    save_figure(fig, out_dir / "frequency_payload.png", files)


def _fem_cases(runs: dict[str, SimulationResult]) -> list[tuple[int, str]]:
    return sorted((int(v[3:]), v) for v in runs if v.startswith("fem") and v[3:].isdigit())


def _amm_vs_fem(out_dir: Path, results: Results, files: list[Path]) -> None:
    runs = {v: r for v, r in _group(results, "amm_vs_fem").items() if _timed(r)}
    if not runs:
        return
    shown = ([("amm", runs["amm"])] if "amm" in runs else []) + \
        [(v, runs[v]) for _, v in _fem_cases(runs) if v in ("fem4", "fem16", "fem32")]
    if not shown:
        shown = list(runs.items())
    for name, channel, unit, title in (("joints", "theta", "rad", "joint {k} angle"),
                                       ("tips", "tip_deflection", "m",
                                        "link {k} tip deflection")):
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
        for k, ax in enumerate(axes):
            for v, r in shown:
                ax.plot(r.t, r.channels[channel][:, k], "--" if v.startswith("fem") else "-",
                        lw=1.0, label=v)
            ax.set_title(title.format(k=k + 1), fontsize=9)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"[{unit}]")
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7)
        save_figure(fig, out_dir / f"amm_vs_fem_{name}.png", files)
    fem = _fem_cases(runs)
    if len(fem) < 2:
        return
    ne = [n for n, _ in fem]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    diff = [(n, runs[v].metrics.get("tip_diff_rms_m")) for n, v in fem]
    diff = [(n, d) for n, d in diff if d is not None]
    if diff:
        axes[0].loglog(*zip(*diff, strict=True), "o-")
    axes[0].set_xlabel("elements per link")
    axes[0].set_ylabel("rms tip difference to the finest mesh [m]")
    axes[1].plot(ne, [runs[v].metrics.get("wall_time_s", np.nan) for _, v in fem], "o-",
                 label="FEM")
    if "amm" in runs:
        axes[1].axhline(runs["amm"].metrics.get("wall_time_s", np.nan), color="k", ls="--",
                        label="assumed modes")
    axes[1].set_xscale("log", base=2)
    axes[1].set_xlabel("elements per link")
    axes[1].set_ylabel("run time [s] (wall)")
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    save_figure(fig, out_dir / "amm_vs_fem_convergence.png", files)


_COMBINATIONS = ("rigid_flexible", "flexible_flexible", "flexible_rigid")


def _combinations(out_dir: Path, results: Results, files: list[Path]) -> None:
    runs = {v: r for v, r in _group(results, "combinations").items()
            if _timed(r) and "tip_deflection" in r.channels}
    if not runs:
        return
    planes = [p for p in ("", "_gravity") if any(f"{c}{p}" in runs for c in _COMBINATIONS)]
    if planes:
        fig, axes = plt.subplots(len(planes), 2, figsize=(10, 3.2 * len(planes)),
                                 squeeze=False)
        for i, p in enumerate(planes):
            for c in _COMBINATIONS:
                r = runs.get(f"{c}{p}")
                if r is None:
                    continue
                for k in range(2):
                    axes[i, k].plot(r.t, r.channels["tip_deflection"][:, k], lw=1.0, label=c)
            for k in range(2):
                axes[i, k].set_title(f"link {k + 1} tip deflection, "
                                     f"{'vertical' if p else 'horizontal'} plane", fontsize=9)
                axes[i, k].set_ylabel("[m]")
                axes[i, k].grid(True, alpha=0.3)
            axes[i, 0].legend(fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        save_figure(fig, out_dir / "combinations_tips.png", files)
    pairs = [(v.removesuffix("_alternate"), v) for v in runs if v.endswith("_alternate")]
    pairs = [(f, a) for f, a in pairs if f in runs]
    if pairs:
        fig, axes = plt.subplots(len(pairs), 1, figsize=(8, 2.6 * len(pairs)), squeeze=False)
        for ax, (f, a) in zip(axes[:, 0], pairs, strict=True):
            for v, ls in ((f, "-"), (a, "--")):
                ax.plot(runs[v].t, runs[v].channels["tip_deflection"], ls, lw=1.0)
            ce = runs[a].metrics.get("coupling_effect_m")
            ax.set_title(f"{f}: full (solid) and alternate model (dashed), tip deflections"
                         + (f"; coupling_effect_m = {ce:.3g}" if isinstance(ce, float) else ""),
                         fontsize=8)
            ax.set_ylabel("[m]")
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        save_figure(fig, out_dir / "combinations_alternate.png", files)
    acc = [(v, r) for v, r in runs.items() if "tip_position_error_max_m" in r.metrics
           and "tip_x" in r.channels]
    if acc:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        for v, r in acc:
            axes[0].plot(r.channels["tip_x"], r.channels["tip_y"], lw=1.0, label=v)
        axes[0].set_xlabel("tip x [m]")
        axes[0].set_ylabel("tip y [m]")
        axes[0].set_aspect("equal", adjustable="datalim")
        axes[0].legend(fontsize=6)
        axes[1].barh([v for v, _ in acc],
                     [1e3 * r.metrics["tip_position_error_max_m"] for _, r in acc])
        axes[1].set_xlabel("largest tip position error against the rigid chain [mm]")
        axes[1].tick_params(axis="y", labelsize=7)
        for ax in axes:
            ax.grid(True, alpha=0.3)
        save_figure(fig, out_dir / "positional_accuracy.png", files)


def _spatial(out_dir: Path, results: Results, files: list[Path]) -> None:
    r = _group(results, "spatial").get("map")
    if r is None or not _timed(r):
        return
    fig, ax = plt.subplots(figsize=(6, 3.6))
    deg = np.degrees(r.t)
    for kind in ("in_plane", "out_of_plane", "torsion"):
        ax.semilogy(deg, r.channels[f"f_{kind}_hz"], "o-", ms=3, label=kind.replace("_", "-"))
    ax.set_xlabel("theta2 [deg]")
    ax.set_ylabel("lowest frequency of each kind [Hz]")
    ax.set_title("space frame, bare strips, joint 1 clamped, joint 2 locked", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, out_dir / "spatial_map.png", files)


def _frozen_vs_varying(out_dir: Path, results: Results, files: list[Path]) -> None:
    runs = {v: r for v, r in _group(results, "frozen_vs_varying").items() if _timed(r)}
    chans = [c for c in ("theta", "tip_deflection") if any(c in r.channels for r in runs.values())]
    if not runs or not chans:
        return
    fig, axes = plt.subplots(len(chans), 1, figsize=(8, 2.8 * len(chans)), squeeze=False)
    for ax, c in zip(axes[:, 0], chans, strict=True):
        for v, r in runs.items():
            if c in r.channels:
                y = np.asarray(r.channels[c]).reshape(len(r.t), -1)
                for k in range(y.shape[1]):
                    ax.plot(r.t, y[:, k], lw=1.0, label=f"{v} [{k + 1}]")
        ax.set_ylabel(f"{c} [{next(r.units.get(c, '') for r in runs.values())}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("frozen against configuration-dependent frequencies", fontsize=9)
    save_figure(fig, out_dir / "frozen_vs_varying.png", files)


def _mode_family(variant: str) -> tuple[str, int] | None:
    """("cubic_short", 2) for ``cubic_short_m2``; None for a variant without a mode suffix."""
    head, _, tail = variant.rpartition("_m")
    return (head, int(tail)) if head and tail.isdigit() else None


def _trajectories(out_dir: Path, results: Results, files: list[Path]) -> None:
    runs = {v: r for v, r in _group(results, "trajectories").items()
            if _timed(r) and "tau" in r.channels}
    if not runs:
        return
    # one line per move: the most modes run of each family, and the variants without modes
    best: dict[str, tuple[int, str]] = {}
    for v in runs:
        fam = _mode_family(v)
        key, m = fam if fam is not None else (v, 0)
        if key not in best or m > best[key][0]:
            best[key] = (m, v)
    shown = [v for _, v in best.values()]
    nj = max(np.asarray(runs[v].channels["tau"]).reshape(len(runs[v].t), -1).shape[1]
             for v in shown)
    fig_t, ax_t = plt.subplots(1, nj, figsize=(5 * nj, 3.4), squeeze=False)
    fig_f, ax_f = plt.subplots(1, nj, figsize=(5 * nj, 3.4), squeeze=False)
    for v in shown:
        r = runs[v]
        tau = np.asarray(r.channels["tau"]).reshape(len(r.t), -1)
        f, A = amplitude_spectrum(r.t, tau - tau.mean(axis=0))
        for k in range(tau.shape[1]):
            (line,) = ax_t[0, k].plot(r.t, tau[:, k], lw=1.0, label=v)
            ax_f[0, k].semilogy(f[1:], A[1:, k], lw=1.0, label=v)
            if "tau_rigid" in r.channels:
                rig = np.asarray(r.channels["tau_rigid"]).reshape(len(r.t), -1)
                ax_t[0, k].plot(r.t, rig[:, k], "--", lw=0.8, color=line.get_color())
    for k in range(nj):
        ax_t[0, k].set_title(f"joint {k + 1} torque (dashed: rigid arm)", fontsize=9)
        ax_t[0, k].set_xlabel("t [s]")
        ax_t[0, k].set_ylabel("[N m]")
        ax_f[0, k].set_title(f"joint {k + 1} torque spectrum (mean removed)", fontsize=9)
        ax_f[0, k].set_xlabel("f [Hz]")
        ax_f[0, k].set_ylabel("amplitude [N m]")
        for ax in (ax_t[0, k], ax_f[0, k]):
            ax.grid(True, which="both", alpha=0.3)
    ax_t[0, 0].legend(fontsize=6)
    ax_f[0, 0].legend(fontsize=6)
    save_figure(fig_t, out_dir / "trajectories_torques.png", files)
    save_figure(fig_f, out_dir / "trajectories_fft.png", files)
    families: dict[str, list[tuple[int, str]]] = {}
    for v in runs:
        fam = _mode_family(v)
        if fam is not None:
            families.setdefault(fam[0], []).append((fam[1], v))
    families = {k: sorted(v) for k, v in families.items() if len(v) > 1}
    if families:
        fig, axes = plt.subplots(len(families), 1, figsize=(8, 2.4 * len(families)),
                                 squeeze=False)
        for ax, (fam, members) in zip(axes[:, 0], families.items(), strict=True):
            for m, v in members:
                tau = np.asarray(runs[v].channels["tau"]).reshape(len(runs[v].t), -1)
                ax.plot(runs[v].t, tau[:, 0], lw=1.0, label=f"{m} modes per link")
            ax.set_title(f"{fam}: joint 1 torque", fontsize=8)
            ax.set_ylabel("[N m]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=6)
        axes[-1, 0].set_xlabel("t [s]")
        save_figure(fig, out_dir / "trajectories_modes.png", files)
    tips = {v: runs[v] for v in shown if "tip_deflection" in runs[v].channels}
    if tips:
        fig, ax = plt.subplots(figsize=(8, 3.2))
        for v, r in tips.items():
            w = np.asarray(r.channels["tip_deflection"]).reshape(len(r.t), -1)
            ax.plot(r.t, w[:, -1], lw=1.0, label=v)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("last link's tip deflection [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
        save_figure(fig, out_dir / "trajectories_tips.png", files)


#: channels of a damping case's tip response, first found is drawn
_DAMPING_CHANNELS = ("tip", "tip_deflection", "voltage")


def _damping(out_dir: Path, results: Results, files: list[Path]) -> None:
    runs = _group(results, "damping")
    if not runs:
        return
    timed = []
    for v, r in runs.items():
        c = next((c for c in _DAMPING_CHANNELS if c in r.channels), None)
        if _timed(r) and c is not None:
            timed.append((v, r, c))
    if timed:
        fig, ax = plt.subplots(len(timed), 1, figsize=(8, 2.2 * len(timed)), squeeze=False,
                               sharex=True)
        for a, (v, r, c) in zip(ax[:, 0], timed, strict=True):
            y = np.asarray(r.channels[c]).reshape(len(r.t), -1)
            a.plot(r.t, y, lw=1.0)
            a.set_ylabel(f"{c} [{r.units.get(c, '')}]", fontsize=7)
            a.set_title(f"damping/{v}", fontsize=8)
            a.grid(True, alpha=0.3)
        ax[-1, 0].set_xlabel("t [s]")
        save_figure(fig, out_dir / "damping_response.png", files)
    zeta = [(v, r.metrics.get("zeta_mode1"), r.metrics.get("zeta_mode2"))
            for v, r in runs.items()]
    zeta = [z for z in zeta if isinstance(z[1], (int, float)) and z[1] is not None]
    if zeta:
        fig, ax = plt.subplots(figsize=(7, 0.4 * len(zeta) + 1.5))
        y = np.arange(len(zeta))
        ax.barh(y - 0.2, [z[1] for z in zeta], 0.4, label="mode 1")
        ax.barh(y + 0.2, [z[2] if isinstance(z[2], (int, float)) else np.nan for z in zeta],
                0.4, label="mode 2")
        ax.set_yticks(y, [z[0] for z in zeta], fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("damping ratio")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        save_figure(fig, out_dir / "damping_ratios.png", files)


def _tip_path(r: SimulationResult, lengths: tuple[float, float] | None) -> np.ndarray | None:
    """(N, 2) tip positions [m]: the flexible arm's ``tip_x``, ``tip_y``, or the rigid chain at
    the joint angles ``q`` when the link lengths are known."""
    if "tip_x" in r.channels:
        return np.column_stack([r.channels["tip_x"], r.channels["tip_y"]])
    if "q" in r.channels and lengths is not None:
        q = np.asarray(r.channels["q"])
        l1, l2 = lengths
        return np.column_stack([l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1]),
                                l1 * np.sin(q[:, 0]) + l2 * np.sin(q[:, 0] + q[:, 1])])
    return None


def _errors(ax, cases: list[tuple[str, SimulationResult]], title: str) -> None:  # noqa: ANN001
    for v, r in cases:
        e = np.asarray(r.channels["joint_error"])
        for k in range(e.shape[1]):
            ax.plot(r.t, e[:, k], lw=1.0, ls="-" if k == 0 else "--", label=f"{v} e{k + 1}")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("joint error [rad]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, ncol=2)


def _control(out_dir: Path, results: Results, files: list[Path],
             lengths: tuple[float, float] | None) -> None:
    runs = {v: r for v, r in _group(results, "control").items()
            if _timed(r) and "joint_error" in r.channels}
    if not runs:
        return
    ct = [(v, runs[v]) for v in (f"ct_gains{k}" for k in range(1, 5)) if v in runs]
    if ct:
        fig, ax = plt.subplots(figsize=(8, 3.4))
        _errors(ax, ct, "computed torque on the rigid model, four gain sets")
        save_figure(fig, out_dir / "control_tracking.png", files)
    rigid = [(v, r) for v, r in runs.items() if r.metrics.get("plant") == "rigid"
             and "tau" in r.channels]
    if rigid:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
        for v, r in rigid:
            for k in range(2):
                axes[k].plot(r.t, r.channels["tau"][:, k], lw=1.0, label=v)
        for k in range(2):
            axes[k].set_title(f"joint {k + 1} torque, rigid plant", fontsize=9)
            axes[k].set_xlabel("t [s]")
            axes[k].set_ylabel("[N m]")
            axes[k].grid(True, alpha=0.3)
        axes[0].legend(fontsize=6)
        save_figure(fig, out_dir / "control_torques.png", files)
    circ = [(v, r) for v, r in runs.items() if "path_error" in r.channels]
    if circ:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        for v, r in circ:
            xy = _tip_path(r, lengths)
            if xy is not None:
                axes[0].plot(xy[:, 0], xy[:, 1], lw=1.0, label=v)
            axes[1].semilogy(r.t, np.maximum(r.channels["path_error"], 1e-12), lw=1.0, label=v)
        axes[0].set_xlabel("tip x [m]")
        axes[0].set_ylabel("tip y [m]")
        axes[0].set_aspect("equal", adjustable="datalim")
        axes[1].set_xlabel("t [s]")
        axes[1].set_ylabel("distance to the reference point [m]")
        for ax in axes:
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        save_figure(fig, out_dir / "control_circle.png", files)
    mis = [(v, r) for v, r in runs.items() if v.startswith("mismatch_")]
    if mis:
        fig, ax = plt.subplots(figsize=(8, 3.4))
        _errors(ax, mis, "vertical plane, design model's payload off: holding q_goal")
        save_figure(fig, out_dir / "control_mismatch.png", files)
    flex = [(v, r) for v, r in runs.items() if r.metrics.get("plant") == "flexible"]
    if flex:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
        for v, r in flex:
            en = np.linalg.norm(r.channels["joint_error"], axis=1)
            lab = v if r.status == "ok" else f"{v} ({r.status})"
            axes[0].semilogy(r.t, np.maximum(en, 1e-12), lw=1.0, label=lab)
            if "tip_deflection" in r.channels:
                w = np.abs(np.asarray(r.channels["tip_deflection"])).max(axis=1)
                axes[1].semilogy(r.t, np.maximum(w, 1e-12), lw=1.0, label=lab)
        axes[0].set_ylabel("|joint error| [rad]")
        axes[1].set_ylabel("largest |tip deflection| [m]")
        for ax in axes:
            ax.set_xlabel("t [s]")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].legend(fontsize=6)
        fig.suptitle("laws designed on the rigid model, flexible arm as plant", fontsize=9)
        save_figure(fig, out_dir / "control_flexible.png", files)


#: figure writers, each ``writer(out_dir, results, files)``
FIGURES: dict[str, Callable[..., None]] = {
    "frequency_map": _frequency_map, "frequency_payload": _frequency_payload,
    "amm_vs_fem": _amm_vs_fem, "combinations": _combinations, "spatial": _spatial,
    "frozen_vs_varying": _frozen_vs_varying, "trajectories": _trajectories,
    "damping": _damping,
}


def write_figures(out_dir: Path, results: Results,
                  link_lengths: tuple[float, float] | None = None) -> list[Path]:
    """Write every S4 figure whose cases are in ``results`` (module docstring).

    Parameters
    ----------
    out_dir : Path
        Existing output folder.
    results : dict of str to SimulationResult
        Cases ``GROUP/VARIANT`` of :func:`flexdyn.studies.s4.runner.run_s4`.
    link_lengths : tuple of float, optional
        (l1, l2) [m] of the arm, to draw the rigid plant's tip path from its joint angles
        (``control_circle.png``); None: only the flexible plant's tip path is drawn.

    Returns
    -------
    list of Path
        The files written (CSV tables and PNGs), in writing order.
    """
    out_dir = Path(out_dir)
    files = write_frequency_tables(out_dir, results)
    for writer in FIGURES.values():
        writer(out_dir, results, files)
    _control(out_dir, results, files, link_lengths)
    return files
