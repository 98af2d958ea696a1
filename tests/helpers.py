"""Helpers shared by tests (import as ``from helpers import ...``; pytest puts tests/ on the
path, and the repository root deliberately is not: tests run against the installed package)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_cli(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``flexdyn ARGS`` in a subprocess from ``cwd`` (never the repo root, whose folders
    would shadow the installed packages)."""
    return subprocess.run([sys.executable, "-P", "-m", "flexdyn.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def s0_flexible(model=None, n_modes: int = 2):  # noqa: ANN001, ANN201 - test fixture builder
    """Two S0 arms (``model``: an S0 object-space model, default ``s0_model()``) welded to the
    ends of a Craig-Bampton S0 beam (56 x 10 mm aluminium, 16 elements, ``n_modes``
    fixed-interface modes, undamped), horizontal and undeformed at X = (0, 0.1, 0).
    Returns (assembly, q (nv,), beam properties)."""
    import numpy as np

    from flexdyn.assembly import object_space as osm
    from flexdyn.assembly.planar import ArmBody, Assembly, Attachment, FlexBody
    from flexdyn.beam.fem_basis import CraigBamptonBasis
    from flexdyn.beam.floating import FloatingBeam
    from flexdyn.beam.section import BeamProperties, Material, Section
    from flexdyn.studies.s0.model import s0_model

    L = 0.45
    model = s0_model() if model is None else model
    props = BeamProperties.from_material(L, Material(E=71e9, rho=2700.0),
                                         Section.rect(0.056, 0.01))
    cb = CraigBamptonBasis(props, 16, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L, "theta")], n_modes=n_modes)
    fb = FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, gravity=(0.0, -9.81),
                      points={"left": 0.0, "right": L})
    a1, a2 = model.arms
    asm = Assembly([ArmBody(a1), ArmBody(a2), FlexBody("beam", fb)],
                   [Attachment("left", "weld", a1.name, "ee", "beam", "left"),
                    Attachment("right", "weld", a2.name, "ee", "beam", "right", np.pi)])
    X = np.array([0.0, 0.1, 0.0])
    q = osm.joint_configuration(model, model.create_data(), X)
    return asm, np.concatenate([q, X, np.zeros(cb.n)]), props


def renamed_model(model, prefix: str):  # noqa: ANN001, ANN201 - test helper on pin.Model
    """A copy of a Pinocchio model with ``prefix`` on every joint and frame name (so that two
    copies of one arm can be joined by ``pin.appendModel``)."""
    m = model.copy()
    for j in range(1, m.njoints):
        m.names[j] = prefix + m.names[j]
    for k in range(1, m.nframes):
        f = m.frames[k]
        f.name = prefix + f.name
        m.frames[k] = f
    return m


def two_joint_torques(a: str | float, b: str | float, profile: str = "bang-bang",
                      shape: str = "width = 0.3") -> str:
    """The two ``[[flexarm.torques]]`` tables of a two-joint flexarm scenario (TOML text):
    joint 1 with amplitude ``a`` [N m], joint 2 with ``b``, both the same ``profile`` and shape
    line (``"width = 0.3"``, ``"frequency = 1.0"``). Placeholders such as ``"{a}"`` pass
    through for a later ``str.format``."""
    return "".join(f'[[flexarm.torques]]\njoint = {j}\nprofile = "{profile}"\n'
                   f"amplitude = {amp}\n{shape}\n" for j, amp in ((1, a), (2, b)))
