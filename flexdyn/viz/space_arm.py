"""The meshcat scene of the S2 study (``flexdyn run s2 --html FILE``): the orbiting platform,
the flexible arm of one case, the obstacles, the target and the spheres of influence.

Lives in the visualisation layer (which may import the studies; a study may not import it).
The case drawn is ``s2.html_case`` (SEEDS.md S2; Karray, Modi and Chan 1995, "Path planning
with obstacle avoidance as applied to a class of space based flexible manipulators").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexdyn.scenario.loader import Scenario
from flexdyn.sim.result import SimulationResult

__all__ = ["export_scene"]


def export_scene(path: Path, scenario: Scenario, case: str, result: SimulationResult
                 ) -> Path:
    """The meshcat scene of one S2 arm case as a standalone HTML animation at ``path``:
    the platform (a box of its length), the arm's links, the obstacles and the target (spheres
    fixed on the platform, placed at the start) and the spheres of influence (translucent).

    Parameters
    ----------
    path : Path
        The HTML file to write.
    scenario : Scenario
        The S2 scenario.
    case : str
        The case (``SCENE/CASE``, an arm case).
    result : SimulationResult
        Its result.
    """
    from flexdyn.studies.s2 import model
    from flexdyn.studies.s2.runner import scene_obstacles
    from flexdyn.viz.export import export_html
    from flexdyn.viz.scene import AssemblyScene
    from flexdyn.viz.scene import Obstacle as Primitive

    cfg = scenario.data["s2"]
    scene_name, name = case.split("/")
    arm = model.build_arm(cfg, flexible=name != "rigid_pd")
    q0 = result.channels["q"][0]
    scene = AssemblyScene.from_assembly(arm.asm, q0)
    pl = arm.platform
    qb = q0[arm.base_idx]
    c = pl.point_pose(qb, (0.0, 0.0))
    T = np.eye(4)
    T[:2, 3] = c[:2]
    ang = c[2]
    T[:2, :2] = [[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]]
    scene.add_obstacle(Primitive("platform", "box", (cfg["platform_length"], 1.0, 1.0), T,
                                 (0.7, 0.7, 0.75, 1.0)))
    obs, target = scene_obstacles(cfg, scene_name)
    base = cfg["base_offset"]
    for k, ob in enumerate(obs + [target]):
        p = pl.point_pose(qb, (base + ob.centre[0], ob.centre[1]))
        P = np.eye(4)
        P[:2, 3] = p[:2]
        col = (0.2, 0.7, 0.2, 0.9) if ob is target else (0.5, 0.5, 0.5, 0.9)
        scene.add_obstacle(Primitive(ob.name, "sphere", (ob.radius,), P, col))
        d = result.metrics.get(f"influence_o{k + 1}_m") if ob is not target else None
        if d:
            scene.add_obstacle(Primitive(f"{ob.name}_influence", "sphere", (ob.radius + d,), P,
                                         (1.0, 0.6, 0.1, 0.25)))
    export_html((scene, result), path)
    return path
