"""PNG plots of scenario results (matplotlib, Agg backend, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flexdyn.scenario.loader import Scenario  # noqa: E402
from flexdyn.sim.result import SimulationResult  # noqa: E402


def save_figure(fig, path: Path | str, files: list[Path]) -> Path:  # noqa: ANN001 - Figure
    """Lay out, write ``path`` (PNG, 90 dpi), close ``fig`` and append the path to ``files``
    (the one way every runner writes its plots); a case named ``GROUP/VARIANT`` writes into
    the folder ``GROUP``, created here."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    files.append(path)
    return path


def _series(ax, t, y, label, unit):  # noqa: ANN001, ANN202
    y = np.asarray(y)
    y = y.reshape(len(t), -1)
    for k in range(y.shape[1]):
        ax.plot(t, y[:, k], label=f"{label}[{k}]" if y.shape[1] > 1 else label)
    ax.set_ylabel(f"{label} [{unit}]")
    ax.grid(True, alpha=0.3)
    if y.shape[1] > 1:
        ax.legend(fontsize=7, ncol=min(y.shape[1], 4))


def plot_results(out_dir: Path, scenario: Scenario,
                 results: dict[str, SimulationResult]) -> list[Path]:
    """One figure per case with the joint channels and one with the energy balance; returns the
    files written."""
    files = []
    for case, r in results.items():
        stem = case.replace("/", "_")  # named cases GROUP/VARIANT: one folder for every file
        names = [c for c in ("q", "v", "tau") if c in r.channels]
        if names:
            fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(8, 2.4 * len(names)))
            axes = np.atleast_1d(axes)
            for ax, c in zip(axes, names, strict=True):
                _series(ax, r.t, r[c], c, r.units.get(c, ""))
            axes[-1].set_xlabel("t [s]")
            fig.suptitle(f"{scenario.name} / {case}")
            save_figure(fig, out_dir / f"{stem}_joints.png", files)
        if all(c in r.channels for c in ("kinetic_energy", "potential_energy", "work_in")):
            E = r["kinetic_energy"] + r["potential_energy"]
            bal = E - E[0] - r["work_in"] + r.channels.get("work_diss", 0.0 * E)
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
            axes[0].plot(r.t, r["kinetic_energy"], label="kinetic")
            axes[0].plot(r.t, r["potential_energy"] - r["potential_energy"][0],
                         label="potential - V(0)")
            axes[0].plot(r.t, r["work_in"], label="W_in")
            if "work_diss" in r.channels:
                axes[0].plot(r.t, r["work_diss"], label="W_diss")
            axes[0].set_ylabel("energy [J]")
            axes[0].legend(fontsize=8)
            axes[1].plot(r.t, bal)
            axes[1].set_ylabel("E - E0 - W_in + W_diss [J]")
            axes[1].set_xlabel("t [s]")
            for ax in axes:
                ax.grid(True, alpha=0.3)
            fig.suptitle(f"{scenario.name} / {case}: energy balance")
            save_figure(fig, out_dir / f"{stem}_energy.png", files)
    return files
