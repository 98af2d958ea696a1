"""meshcat scenes of assemblies: robots from their URDF visuals, beams drawn deformed from their
modal coordinates, frames, traces and obstacles; playback of a result as a meshcat animation.

Beam drawing (the floating-frame kinematics of :mod:`flexdyn.beam.floating`, evaluated here
vectorised over the drawing stations s_k = k L / N, k = 0..N): with the frame pose (p, R) and
the modal coordinates scaled by the exaggeration factor c (eta_d = c eta),

    r(s_k) = (s_k - s_origin - 1/2 eta_d^T S(s_k) eta_d,  Phi_v(s_k) eta_d,  Phi_w(s_k) eta_d),
    p(s_k) = p + R r(s_k)                                         [m, world axes],

S the foreshortening matrices (:func:`flexdyn.beam.floating.foreshortening_matrices`). With
c = 1 these are the model's material points (``FloatingBeam.point_pose``; tested). Segment k is a
box (rectangular sections) or a cylinder (round ones) of length L / N whose centre is the mid
point of p(s_k), p(s_k+1) and whose x axis runs along that chord; in 3-D its y axis is the
section's y axis at mid-segment (rotation R R_local(phi, -w', v'), ``FloatingBeam3D``) made
orthogonal to the chord. Sources: Shabana, *Dynamics of Multibody Systems*, 4th ed. 2013,
ch. 5 (floating frame of reference); S0 (SEEDS.md) for the planar chord frame.

Display coordinates: everything is drawn under the node ``flexdyn`` whose transform maps world
coordinates to meshcat's display (z up). Planar assemblies move in the world x-y plane with
gravity along -y: the root rotates them by Rx(pi/2) so that world y is up on the screen. The
root also translates the scene centre (initial configuration) to the display origin, which is
where meshcat's camera looks; meshcat's grid (which would sit at that centre) is hidden.
Scene data (:meth:`AssemblyScene.beam_points`, :meth:`AssemblyScene.transforms`) is in WORLD
coordinates.

Traces: the actual end-effector path of every robot and the path of every beam's mid point, and
any result channel named ``NAME_desired`` of shape (N, >= 2) (planar: (x, y[, theta]), spatial:
(x, y, z, ...)) as a desired path; drawn as static lines.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from meshcat.path import Path as MeshcatPath

from flexdyn.beam.floating import foreshortening_matrices
from flexdyn.beam.section import Section
from flexdyn.errors import NonPhysicalError, ScenarioError, ShapeError, UnknownFrameError
from flexdyn.rigid.robots import load_arm
from flexdyn.scenario.loader import Scenario, load_scenario
from flexdyn.sim.result import SimulationResult, read_timeseries

__all__ = ["SceneStyle", "BeamDrawing", "AssemblyScene", "Obstacle", "load_run", "rgb_hex"]

ROOT = "flexdyn"


def rgb_hex(color: Sequence[float]) -> int:
    """(r, g, b[, a]) in [0, 1] -> 0xRRGGBB."""
    r, g, b = (min(max(float(c), 0.0), 1.0) for c in color[:3])
    return (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255)


@dataclass(frozen=True)
class SceneStyle:
    """Drawing options.

    Attributes
    ----------
    beam_color : tuple of float
        RGB in [0, 1] of every beam (default magenta, a hue no shipped robot uses).
    robot_color : tuple of float, optional
        RGBA overriding the URDF materials of all robots, or None (URDF colours).
    segments : int
        Segments per beam (>= 2).
    exaggeration : float
        Factor c on the modal coordinates (>= 0).
    frame_scale : float
        Length [m] of the drawn frame axes (0: no frames).
    trace_color, desired_color : tuple of float
        RGB of the actual and desired traces.
    background : tuple of float
        RGB of the background.
    """

    beam_color: tuple[float, float, float] = (0.80, 0.15, 0.80)
    robot_color: tuple[float, float, float, float] | None = None
    segments: int = 24
    exaggeration: float = 1.0
    frame_scale: float = 0.06
    trace_color: tuple[float, float, float] = (0.10, 0.10, 0.10)
    desired_color: tuple[float, float, float] = (0.0, 0.75, 0.75)
    background: tuple[float, float, float] = (0.96, 0.96, 0.96)

    def __post_init__(self) -> None:
        if int(self.segments) != self.segments or self.segments < 2:
            raise NonPhysicalError(f"segments: expected an integer >= 2, got {self.segments!r}",
                                   name="segments", expected=">= 2", got=self.segments)
        if not (math.isfinite(self.exaggeration) and self.exaggeration >= 0.0):
            raise NonPhysicalError(f"exaggeration: expected a finite factor >= 0, got "
                                   f"{self.exaggeration!r}", name="exaggeration",
                                   expected=">= 0", got=self.exaggeration)


@dataclass(frozen=True)
class Obstacle:
    """A static primitive: ``shape`` "box" (size = (lx, ly, lz)), "sphere" (size = (radius,))
    or "cylinder" (size = (length, radius), axis along local z).

    Attributes
    ----------
    name : str
        Label (the meshcat node name).
    shape : str
        ``"box"``, ``"sphere"`` or ``"cylinder"``.
    size : tuple of float
        (lx, ly, lz), (radius,) or (length, radius) [m].
    pose : ndarray, shape (4, 4), or pinocchio.SE3
        Placement in world coordinates [m].
    color : tuple of float
        RGB(A) in [0, 1].
    """

    name: str
    shape: str
    size: tuple[float, ...]
    pose: Any = field(default_factory=lambda: np.eye(4))
    color: tuple[float, ...] = (0.55, 0.55, 0.55, 0.6)

    def geometry(self) -> mg.Geometry:
        """The meshcat geometry of the primitive; a named error when ``shape`` or ``size``
        is invalid."""
        sizes = {"box": 3, "sphere": 1, "cylinder": 2}
        if self.shape not in sizes:
            raise NonPhysicalError(f"obstacle {self.name}: expected shape box, sphere or "
                                   f"cylinder, got {self.shape!r}", name="shape",
                                   expected=list(sizes), got=self.shape)
        if len(self.size) != sizes[self.shape] or min(self.size) <= 0:
            raise ShapeError(f"obstacle {self.name}: expected {sizes[self.shape]} positive "
                             f"sizes for a {self.shape}, got {self.size!r}", name="size",
                             expected=sizes[self.shape], got=self.size)
        if self.shape == "box":
            return mg.Box(list(self.size))
        if self.shape == "sphere":
            return mg.Sphere(self.size[0])
        return mg.Cylinder(self.size[0], self.size[1])

    def matrix(self) -> np.ndarray:
        """The 4x4 world transform of the primitive (cylinders turned so that their axis is
        local z)."""
        T = self.pose.homogeneous if isinstance(self.pose, pin.SE3) else np.asarray(self.pose)
        if T.shape != (4, 4):
            raise ShapeError(f"obstacle {self.name}: pose: expected a 4x4 transform or SE3, got "
                             f"shape {T.shape}", name="pose", expected=(4, 4), got=T.shape)
        if self.shape == "cylinder":  # meshcat cylinders run along local y
            T = T @ mtf.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0])
        return T


class BeamDrawing:
    """Drawing stations of one floating-frame beam (planar ``FloatingBeam`` or spatial
    ``FloatingBeam3D``), precomputed once; :meth:`points` and :meth:`segment_transforms` are
    vectorised over the stations (module docstring).

    ``section``: the scenario's section string ("rect:BxH", "circle:D", "tube:DOxDI") or None
    (a 20 mm x 10 mm box); it sets the drawn cross-section (B along local z, H along local y).

    Parameters
    ----------
    body : FloatingBeam or FloatingBeam3D
        The beam to draw.
    segments : int
        Number of drawn segments (>= 2).
    exaggeration : float
        Factor on the modal coordinates (>= 0; 1: true scale).
    section : str, optional
        Section string (see above).
    """

    def __init__(self, body: Any, segments: int = 24, exaggeration: float = 1.0,
                 section: str | None = None) -> None:
        self.body = body
        self.spatial = body.nq != body.nv
        self.n = body.n
        self.length = L = float(body.length)
        self.segments = int(segments)
        self.exaggeration = float(exaggeration)
        self.s = np.linspace(0.0, L, self.segments + 1)
        self.s_mid = 0.5 * (self.s[1:] + self.s[:-1])
        basis = body.basis
        comps = ("v", "w") if self.spatial else ("v",)
        self.S = foreshortening_matrices(basis, self.s, body.s_ref, comps)  # (K, n, n)
        self.phi_v = basis.shapes(self.s, "v")
        self.phi_w = (basis.shapes(self.s, "w") if self.spatial and "w" in basis.components
                      else np.zeros_like(self.phi_v))
        self.a = self.s - body.s_origin
        if self.spatial:  # section rotation at mid-segment: rpy(phi, -w', v')
            n = self.n
            z = np.zeros((self.s_mid.size, n))

            def shp(c: str, d: int) -> np.ndarray:
                return basis.shapes(self.s_mid, c, d) if c in basis.components else z

            self.Psi_mid = np.stack([shp("phi", 0), -shp("w", 1), shp("v", 1)], axis=1)
        self.round, self.dims = self._section_dims(section)
        self.seg_length = L / self.segments

    @staticmethod
    def _section_dims(section: str | None) -> tuple[bool, tuple[float, float]]:
        if section is None:
            return False, (0.02, 0.01)
        sec = Section.parse(section)
        kind, _, dims = sec.kind.partition(":")
        vals = [float(x) for x in dims.split("x")]
        if kind == "rect":
            return False, (vals[0], vals[1])  # (B along z, H along y)
        return True, (vals[0], vals[0])  # outer diameter

    def _split(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.body.nq,):
            raise ShapeError(f"beam coordinates: expected shape ({self.body.nq},), got "
                             f"{q.shape}", name="q", expected=(self.body.nq,), got=q.shape)
        if self.spatial:
            p, R, eta = q[:3], self.body.rotation(q), q[7:]
        else:
            c, s = math.cos(q[2]), math.sin(q[2])
            p = np.array([q[0], q[1], 0.0])
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            eta = q[3:]
        return p, R, self.exaggeration * eta

    def points(self, q: np.ndarray) -> np.ndarray:
        """World positions (N + 1, 3) [m] of the stations s_k at beam coordinates q.

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Coordinates of the beam body (frame pose, then modal coordinates).
        """
        p, R, eta = self._split(q)
        r = np.empty((self.s.size, 3))
        r[:, 0] = self.a - 0.5 * np.einsum("kij,i,j->k", self.S, eta, eta)
        r[:, 1] = self.phi_v @ eta
        r[:, 2] = self.phi_w @ eta
        return p + r @ R.T

    def segment_transforms(self, q: np.ndarray) -> np.ndarray:
        """(N, 4, 4) homogeneous transforms of the segments (world), box/cylinder centred.

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Coordinates of the beam body (frame pose, then modal coordinates).
        """
        P = self.points(q)
        d = P[1:] - P[:-1]
        ex = d / np.linalg.norm(d, axis=1, keepdims=True)
        _, R, eta = self._split(q)
        if self.spatial:
            th = self.Psi_mid @ eta  # (N, 3) rpy
            ey = np.array([(R @ pin.rpy.rpyToMatrix(t))[:, 1] for t in th])
        else:
            ey = np.broadcast_to(R[:, 1], ex.shape).copy()
        ey -= np.sum(ey * ex, axis=1, keepdims=True) * ex
        ey /= np.linalg.norm(ey, axis=1, keepdims=True)
        ez = np.cross(ex, ey)
        T = np.zeros((self.segments, 4, 4))
        T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = ex, ey, ez
        T[:, :3, 3] = 0.5 * (P[1:] + P[:-1])
        T[:, 3, 3] = 1.0
        if self.round:  # meshcat cylinders run along their local y: map y -> chord x
            T = T @ mtf.rotation_matrix(-math.pi / 2, [0.0, 0.0, 1.0])
        return T

    def geometry(self) -> mg.Geometry:
        """The meshcat geometry of one segment (a box, or a cylinder for round sections), 2
        % longer than a segment so that joints show no gaps."""
        if self.round:
            return mg.Cylinder(self.seg_length * 1.02, self.dims[0] / 2)
        return mg.Box([self.seg_length * 1.02, self.dims[1], self.dims[0]])


def load_run(out_dir: str | Path, case: str = "main") -> tuple[Scenario, SimulationResult]:
    """(resolved scenario, result of ``case``) of a saved ``flexdyn run`` directory.

    Parameters
    ----------
    out_dir : str or Path
        A ``flexdyn run`` output directory (``scenario.toml`` and ``timeseries.npz``).
    case : str
        Case whose result is returned.
    """
    out = Path(out_dir)
    for f in ("scenario.toml", "timeseries.npz"):
        if not (out / f).is_file():
            raise ScenarioError(f"{out}: expected a flexdyn run directory with {f}, got none",
                                file=str(out / f), key=None, expected=f, got=None)
    results = read_timeseries(out / "timeseries.npz")
    if case not in results:
        raise UnknownFrameError(f"{out}: case: expected one of {sorted(results)}, got {case!r}",
                                frame=case, valid=sorted(results))
    return load_scenario(out / "scenario.toml"), results[case]


class _Robot:
    def __init__(self, name: str, arm: Any, qs: slice) -> None:
        self.name, self.arm, self.qs = name, arm, qs
        self.model = arm.model
        self.data = arm.model.createData()
        self.gmodel = arm.visual_model
        self.gdata = pin.GeometryData(self.gmodel) if self.gmodel is not None else None
        self.ee = arm.ee_frame_id
        self.scales = ([np.asarray(g.meshScale, float) for g in self.gmodel.geometryObjects]
                       if self.gmodel is not None else [])


# scenario kinds that carry the assembly tables (robots, beams, attachments, initial); the S0
# study's coupled cases record the assembly coordinates
SCENE_KINDS = ("assembly", "s0-study")
COUPLED_CASES = ("main", "coupled_composite", "coupled_ctc")


class AssemblyScene:
    """The drawing of an assembly scenario (``kind = "assembly"``, planar or spatial).

    Construction builds the assembly (``build_assembly`` / ``build_assembly3d``: ``q0`` is the
    closed initial configuration) and reloads each robot with its visuals (same URDF and base).
    Paths of the moving nodes, relative to the visualizer root, are the keys of
    :meth:`transforms`.

    Parameters
    ----------
    scenario : Scenario
        A scenario of kind ``assembly`` (planar or spatial).
    style : SceneStyle, optional
        Drawing options; default ``SceneStyle()``.
    """

    def __init__(self, scenario: Scenario, style: SceneStyle | None = None) -> None:
        from flexdyn.runners.assembly import build_assembly, build_assembly3d

        d = scenario.data
        kind = d["scenario"]["kind"]
        if kind not in SCENE_KINDS:
            raise ScenarioError(f"{scenario.path}: scenario.kind: expected one of "
                                f"{', '.join(SCENE_KINDS)} for a scene, got {kind!r}",
                                file=str(scenario.path), key="scenario.kind",
                                expected=SCENE_KINDS, got=kind)
        self.scenario: Scenario | None = scenario
        spatial = d["analysis"]["space"] == "spatial"
        build = build_assembly3d if spatial else build_assembly
        asm, q0, info = build(scenario)
        qsl = asm.qslices if spatial else asm.slices
        arms = []
        for r in d["robots"]:
            base = pin.SE3(pin.rpy.rpyToMatrix(np.array(r["base"]["rpy"])),
                           np.array(r["base"]["xyz"]))
            arms.append(load_arm(r["urdf"], base=base, name=r["name"], ee_frame=r.get("ee_frame"),
                                 gravity=tuple(d["world"]["gravity"]), with_visuals=True))
        sections = {b["name"]: b.get("section") for b in d["beams"]}
        self._setup(asm, q0, arms, info["beams"], sections,
                    {rb["name"]: qsl[rb["name"]] for rb in d.get("rigid_bodies", [])}, style)

    @classmethod
    def from_assembly(cls, asm: Any, q0: np.ndarray, style: SceneStyle | None = None,
                      sections: dict[str, str] | None = None) -> AssemblyScene:
        """The drawing of an assembly built in Python (no scenario file).

        Parameters
        ----------
        asm : Assembly3D or Assembly
            Spatial (:class:`flexdyn.assembly.spatial.Assembly3D`) or planar
            (:class:`flexdyn.assembly.planar.Assembly`) assembly; its arm bodies are drawn
            from their URDF visuals (load the arms with ``load_arm(..., with_visuals=True)``;
            an arm without visuals is not drawn), its flexible bodies as chains of segments.
        q0 : numpy.ndarray
            Initial coordinates, shape (nq,) (spatial) or (nv,) (planar): the pose the
            camera frames and the scene centre.
        style : SceneStyle, optional
            Colours, segments per beam, exaggeration of the modal coordinates.
        sections : dict of str to str, optional
            Beam name -> section string (``"tube:DOxDI"``, ...) for the drawn cross-section.

        Returns
        -------
        AssemblyScene
            ``scenario`` is None; drawing and animation as for a scenario's scene.
        """
        self = cls.__new__(cls)
        self.scenario = None
        spatial = hasattr(asm, "welds")
        qsl = asm.qslices if spatial else asm.slices
        arms = [b.arm for b in asm.bodies if hasattr(b, "arm")]
        beams = {b.name: b.body for b in asm.bodies if hasattr(b, "body")
                 and hasattr(b.body, "basis")}
        # planar rigid bodies are (x, y, theta); other bodies (a rotor set, a pitch-only
        # platform) have no pose of their own to draw
        rigid = {b.name: qsl[b.name] for b in asm.bodies
                 if not hasattr(b, "arm") and b.name not in beams
                 and (spatial or qsl[b.name].stop - qsl[b.name].start == 3)}
        self._setup(asm, np.asarray(q0, dtype=float), arms, beams, sections or {}, rigid, style)
        return self

    def _setup(self, asm: Any, q0: np.ndarray, arms: list, beams: dict[str, Any],
               sections: dict[str, str | None], rigid: dict[str, slice],
               style: SceneStyle | None) -> None:
        self.style = style or SceneStyle()
        self.spatial = hasattr(asm, "welds")
        self.asm, self.q0 = asm, q0
        qsl = self.asm.qslices if self.spatial else self.asm.slices
        self.nq = self.asm.nq if self.spatial else self.asm.nv
        self.robots: list[_Robot] = [_Robot(arm.name, arm, qsl[arm.name]) for arm in arms]
        self.beams = {name: BeamDrawing(fb, self.style.segments, self.style.exaggeration,
                                        sections.get(name))
                      for name, fb in beams.items()}
        self._beam_q = {name: qsl[name] for name in self.beams}
        self.rigid = rigid
        self.obstacles: dict[str, Obstacle] = {}
        self.root = np.eye(4)
        if not self.spatial:
            self.root = mtf.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0])
        self.center = self._center(self.q0)
        self.root[:3, 3] = -self.root[:3, :3] @ self.center

    # -- data ------------------------------------------------------------------------------
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ShapeError(f"assembly coordinates: expected shape ({self.nq},), got {q.shape}",
                             name="q", expected=(self.nq,), got=q.shape)
        return q

    def beam_points(self, name: str, q: np.ndarray) -> np.ndarray:
        """Drawn station positions (N + 1, 3) of beam ``name`` at assembly coordinates q.

        Parameters
        ----------
        name : str
            Name of the beam body.
        q : ndarray, shape (nq,)
            Assembly coordinates.
        """
        if name not in self.beams:
            raise UnknownFrameError(f"beam: expected one of {sorted(self.beams)}, got {name!r}",
                                    frame=name, valid=sorted(self.beams))
        return self.beams[name].points(self._check_q(q)[self._beam_q[name]])

    def _center(self, q: np.ndarray) -> np.ndarray:
        pts = [rb.arm.base.translation for rb in self.robots]
        pts += [self.beam_points(n, q)[[0, -1]] for n in self.beams]
        return np.mean(np.vstack(pts), axis=0) if pts else np.zeros(3)

    def ee_positions(self, Q: np.ndarray) -> dict[str, np.ndarray]:
        """End-effector paths {robot: (N, 3)} [m, world] for configurations Q (N, nq).

        Parameters
        ----------
        Q : ndarray, shape (N, nq)
            Assembly coordinates, one row per sample.
        """
        out = {}
        for rb in self.robots:
            P = np.empty((len(Q), 3))
            for k, q in enumerate(Q):
                pin.framesForwardKinematics(rb.model, rb.data, q[rb.qs])
                P[k] = rb.data.oMf[rb.ee].translation
            out[rb.name] = P
        return out

    def transforms(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """{node path: 4x4 world transform} of every moving node at coordinates q.

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Assembly coordinates.
        """
        q = self._check_q(q)
        out: dict[str, np.ndarray] = {}
        for rb in self.robots:
            qa = q[rb.qs]
            pin.framesForwardKinematics(rb.model, rb.data, qa)
            if rb.gmodel is not None:
                pin.updateGeometryPlacements(rb.model, rb.data, rb.gmodel, rb.gdata)
                for g, M in zip(rb.gmodel.geometryObjects, rb.gdata.oMg, strict=True):
                    out[f"robots/{rb.name}/visuals/{g.name}"] = M.homogeneous
            if self.style.frame_scale > 0:
                out[f"frames/{rb.name}_ee"] = rb.data.oMf[rb.ee].homogeneous
        for name, bd in self.beams.items():
            qb = q[self._beam_q[name]]
            for k, T in enumerate(bd.segment_transforms(qb)):
                out[f"beams/{name}/seg{k:03d}"] = T
            if self.style.frame_scale > 0:
                F = np.eye(4)
                if bd.spatial:
                    F[:3, :3], F[:3, 3] = bd.body.rotation(qb), qb[:3]
                else:
                    F = mtf.rotation_matrix(qb[2], [0.0, 0.0, 1.0])
                    F[:2, 3] = qb[:2]
                out[f"frames/{name}_chord"] = F
        for name, sl in self.rigid.items():
            x = q[sl]
            T = mtf.rotation_matrix(x[2], [0.0, 0.0, 1.0])
            T[:2, 3] = x[:2]
            out[f"rigid/{name}"] = T
        return out

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Register a static obstacle (drawn by :meth:`draw`; call before it, or draw again).

        Parameters
        ----------
        obstacle : Obstacle
            The obstacle (validated here).
        """
        obstacle.geometry()  # validates
        obstacle.matrix()
        self.obstacles[obstacle.name] = obstacle

    # -- drawing ---------------------------------------------------------------------------
    def draw(self, vis: meshcat.Visualizer, result: SimulationResult | None = None) -> None:
        """Create every object under ``vis["flexdyn"]`` (robots, beams, frames, obstacles,
        traces of ``result`` when given), place it at ``q0`` (or the result's first sample)
        and set the camera.

        Parameters
        ----------
        vis : meshcat.Visualizer
            The viewer; objects live under ``vis["flexdyn"]``.
        result : SimulationResult, optional
            A run whose traces are drawn and whose first sample places the scene.
        """
        from pinocchio.visualize import MeshcatVisualizer

        st = self.style
        root = vis[ROOT]
        root.delete()
        root.set_transform(self.root)
        vis["/Grid"].set_property("visible", False)  # the display origin is the scene centre
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", list(st.background))
        vis["/Background"].set_property("bottom_color", list(st.background))
        for rb in self.robots:
            if rb.gmodel is None:
                continue
            viz = MeshcatVisualizer(rb.model, None, rb.gmodel)
            viz.initViewer(viewer=vis)
            viz.loadViewerModel(rootNodeName=f"{ROOT}/robots/{rb.name}",
                                visual_color=None if st.robot_color is None
                                else list(st.robot_color))
        beam_mat = mg.MeshLambertMaterial(color=rgb_hex(st.beam_color))
        for name, bd in self.beams.items():
            geom = bd.geometry()
            for k in range(bd.segments):
                root[f"beams/{name}/seg{k:03d}"].set_object(geom, beam_mat)
        for name in self.rigid:
            root[f"rigid/{name}"].set_object(mg.Box([0.06, 0.04, 0.02]),
                                             mg.MeshLambertMaterial(color=0x777777))
        if st.frame_scale > 0:
            for key in self.transforms(self.q0):
                if key.startswith("frames/"):
                    root[key].set_object(mg.triad(st.frame_scale))
        for ob in self.obstacles.values():
            mat = mg.MeshLambertMaterial(color=rgb_hex(ob.color), transparent=len(ob.color) > 3
                                         and ob.color[3] < 1.0,
                                         opacity=ob.color[3] if len(ob.color) > 3 else 1.0)
            root[f"obstacles/{ob.name}"].set_object(ob.geometry(), mat)
            root[f"obstacles/{ob.name}"].set_transform(ob.matrix())
        q = self.q0 if result is None else np.asarray(result["q"][0], float)
        if result is not None:
            self.draw_traces(vis, result)
        self.display(vis, q)
        self.set_camera(vis)

    def draw_traces(self, vis: meshcat.Visualizer, result: SimulationResult) -> None:
        """Static lines: actual end-effector and beam mid-point paths, ``*_desired`` channels.

        Parameters
        ----------
        vis : meshcat.Visualizer
            The viewer; objects live under ``vis["flexdyn"]``.
        result : SimulationResult
            A run of the scenario (channel ``q`` (N, nq)).
        """
        st = self.style
        Q = np.asarray(result["q"], float)
        paths = {f"{k}_ee": P for k, P in self.ee_positions(Q).items()}
        for name, bd in self.beams.items():
            mid = bd.segments // 2
            paths[f"{name}_mid"] = np.array([bd.points(q[self._beam_q[name]])[mid] for q in Q])
        for name, arr in result.channels.items():
            if name.endswith("_desired") and arr.ndim == 2 and arr.shape[1] >= 2:
                P = np.zeros((len(arr), 3))
                m = 3 if self.spatial and arr.shape[1] >= 3 else 2
                P[:, :m] = arr[:, :m]
                paths[name] = P
        for name, P in paths.items():
            color = st.desired_color if name.endswith("_desired") else st.trace_color
            vis[ROOT][f"traces/{name}"].set_object(mg.Line(
                mg.PointsGeometry(np.ascontiguousarray(P.T, dtype=np.float32)),
                mg.LineBasicMaterial(color=rgb_hex(color))))

    def display(self, vis: meshcat.Visualizer, q: np.ndarray) -> None:
        """Place every moving node at coordinates q (live viewer).

        Parameters
        ----------
        vis : meshcat.Visualizer
            The viewer; objects live under ``vis["flexdyn"]``.
        q : ndarray, shape (nq,)
            Assembly coordinates.
        """
        root = vis[ROOT]
        for path, T in self._scaled(self.transforms(q)).items():
            root[path].set_transform(T)

    def _scaled(self, T: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Mesh scales folded into the live transforms (animations carry them as tracks)."""
        for rb in self.robots:
            if rb.gmodel is None:
                continue
            for g, s in zip(rb.gmodel.geometryObjects, rb.scales, strict=True):
                if np.any(s != 1.0):
                    key = f"robots/{rb.name}/visuals/{g.name}"
                    T[key] = T[key] @ np.diag([*s, 1.0])
        return T

    def set_camera(self, vis: meshcat.Visualizer) -> None:
        """Camera at a distance that frames the initial configuration (display origin at the
        scene centre): planar scenes face-on, spatial ones from the front, above.

        Parameters
        ----------
        vis : meshcat.Visualizer
            The viewer; objects live under ``vis["flexdyn"]``.
        """
        pts = [self.beam_points(n, self.q0) for n in self.beams]
        pts += [rb.arm.base.translation[None, :] for rb in self.robots]
        ext = float(np.max(np.ptp(np.vstack(pts), axis=0))) if pts else 1.0
        dist = max(0.5, 0.95 * ext + 0.15)
        # camera position in meshcat's rotated camera frame (three.js: y up = display z)
        pos = [0.0, 0.05 * dist, dist] if not self.spatial else [0.25 * dist, 0.55 * dist, dist]
        vis["/Cameras/default/rotated/<object>"].set_property("position", pos)

    # -- animation -------------------------------------------------------------------------
    def frame_indices(self, t: np.ndarray, fps: float, time_scale: float = 1.0,
                      max_frames: int = 300) -> np.ndarray:
        """Indices of the samples shown at ``fps`` frames per second of playback, the result
        time running ``time_scale`` times slower than real time (at most ``max_frames``).

        Parameters
        ----------
        t : ndarray, shape (N,)
            Sample times [s], ascending.
        fps : float
            Playback frames per second (> 0).
        time_scale : float
            Slow-motion factor: result time runs this many times slower (> 0).
        max_frames : int
            Largest number of frames (>= 1).
        """
        t = np.asarray(t, float)
        if not (fps > 0 and time_scale > 0 and max_frames >= 1):
            raise NonPhysicalError(f"fps, time_scale, max_frames: expected positive values, got "
                                   f"{fps}, {time_scale}, {max_frames}", name="fps",
                                   expected="> 0", got=(fps, time_scale, max_frames))
        n = int(math.floor((t[-1] - t[0]) * fps * time_scale + 1e-9)) + 1
        n = max(1, min(n, max_frames))
        targets = np.linspace(t[0], t[0] + (n - 1) / (fps * time_scale), n)
        if n == max_frames:
            targets = np.linspace(t[0], t[-1], n)
        idx = np.searchsorted(t, targets - 1e-12)
        return np.unique(np.clip(idx, 0, len(t) - 1))

    def animation(self, result: SimulationResult, fps: float = 30.0, time_scale: float = 1.0,
                  max_frames: int = 300) -> tuple[Animation, np.ndarray]:
        """(meshcat Animation of ``result``, indices of the samples used as frames).

        Parameters
        ----------
        result : SimulationResult
            A run of the scenario (channel ``q`` (N, nq)).
        fps : float
            Playback frames per second (> 0).
        time_scale : float
            Slow-motion factor: result time runs this many times slower (> 0).
        max_frames : int
            Largest number of frames (>= 1).
        """
        idx = self.frame_indices(result.t, fps, time_scale, max_frames)
        anim = Animation(default_framerate=fps)
        Q = np.asarray(result["q"], float)
        scaled = {}
        for rb in self.robots:
            if rb.gmodel is not None:
                for g, s in zip(rb.gmodel.geometryObjects, rb.scales, strict=True):
                    if np.any(s != 1.0):
                        scaled[f"robots/{rb.name}/visuals/{g.name}"] = list(s)
        holder = SimpleNamespace(path=MeshcatPath(("meshcat", ROOT)))  # at_frame reads .path
        for frame, i in enumerate(idx):
            with anim.at_frame(holder, frame) as fr:
                for path, T in self.transforms(Q[i]).items():
                    fr[path].set_transform(T)
                    if path in scaled:
                        fr[path].set_property("scale", "vector3", scaled[path])
        return anim, idx
