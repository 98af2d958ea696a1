"""Plots of the S2 study (mirroring the source's figures 3-8)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexdyn.scenario.loader import Scenario
from flexdyn.sim.result import SimulationResult

__all__ = ["plot_all"]


def plot_all(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]) -> None:
    """Write the study's plots into ``out_dir`` (see :func:`flexdyn.studies.s2.runner.plot_s2`).

    Parameters
    ----------
    out_dir : Path
        Output folder.
    scenario : Scenario
        The S2 scenario.
    results : dict
        Case results.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.flexarm.collision import centre_line
    from flexdyn.studies.s2 import model
    from flexdyn.studies.s2.runner import SCENES, base_frame_points, scene_obstacles

    cfg = scenario.data["s2"]
    arms: dict[str, object] = {}
    for scene in SCENES:
        cases = {c.split("/")[1]: r for c, r in results.items()
                 if c.startswith(scene + "/") and r.status == "ok" and "q" in r.channels}
        if not cases:
            continue
        obs, target = scene_obstacles(cfg, scene)
        fig, axes = plt.subplots(1, len(cases), figsize=(4.2 * len(cases), 4.2), squeeze=False)
        for ax, (name, r) in zip(axes[0], cases.items(), strict=True):
            flexible = name != "rigid_pd"
            key = f"{flexible}"
            if key not in arms:
                arms[key] = model.build_arm(cfg, flexible=flexible)
            arm = arms[key]
            for ob in obs + [target]:
                ax.add_patch(plt.Circle(ob.centre, ob.radius, color="0.6" if ob is not target
                                        else "tab:green", alpha=0.7))
                ax.annotate(ob.name, ob.centre, ha="center", va="center", fontsize=7)
            for k, ob in enumerate(obs):
                d = r.metrics.get(f"influence_o{k + 1}_m")
                if d:
                    ax.add_patch(plt.Circle(ob.centre, ob.radius + d, fill=False, ls="--",
                                            color="tab:orange", lw=0.8))
            if "tip_base" in r.channels:
                ax.plot(*r.channels["tip_base"].T, "k-", lw=1)
            for tk in (0.0, 2.0 / 3.0, 4.0 / 3.0, 2.0, r.t[-1]):
                k = int(np.argmin(np.abs(r.t - tk)))
                q = r.channels["q"][k]
                for pts in centre_line(arm, q, 16):
                    p = base_frame_points(arm, q, pts)
                    ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.5, alpha=0.8)
            ax.set_aspect("equal")
            ax.set_title(f"{name}: clear {r.metrics.get('min_clearance_m', 0):.2f} m", fontsize=8)
            ax.set_xlabel("along platform axis [m]")
        axes[0][0].set_ylabel("across [m]")
        fig.tight_layout()
        fig.savefig(out_dir / f"s2_paths_{scene}.png", dpi=100)
        plt.close(fig)
    arm_cases = {c: r for c, r in results.items() if "joint_error" in r.channels}
    for chan, fname, ylabel in (("joint_error", "s2_joint_errors.png", "joint error [rad]"),
                                ("delta", "s2_modes.png", "modal coordinates"),
                                ("pitch", "s2_pitch.png", "pitch [rad]")):
        sel = {c: r for c, r in (results.items() if chan == "pitch" else arm_cases.items())
               if chan in r.channels and np.size(r.channels[chan])}
        if not sel:
            continue
        fig, ax = plt.subplots(figsize=(7, 4))
        for c, r in sel.items():
            y = np.asarray(r.channels[chan])
            y = y.reshape(len(r.t), -1)
            for j in range(y.shape[1]):
                ax.plot(r.t, y[:, j], lw=0.8, label=f"{c}[{j}]" if y.shape[1] > 1 else c)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        if len(sel) * 4 <= 24:
            ax.legend(fontsize=5, ncol=2)
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=100)
        plt.close(fig)
