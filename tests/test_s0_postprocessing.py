"""Post-processing of the S0 coupled cases: the quasi-static vibration measure v_f of
``_vibration_coupled`` (one compiled loop over the samples: constrained accelerations and
the modal block of M, then one product for all samples) equals the direct formula
v_f = -Phi_m K_mm^-1 M_mm eta_m'' with the beam's own (numpy) mass matrix at every sample."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from flexdyn.assembly.planar import constrained_dynamics, modal_inertia_forces
from flexdyn.runners.assembly import build_assembly
from flexdyn.scenario.loader import load_scenario
from flexdyn.studies.s0 import runner as s0r
from tolerances import KERNEL_EQUIV_REL


def test_vibration_measure_equals_direct_formula() -> None:
    asm, q0, info = build_assembly(load_scenario("s0"))  # the study's coupled assembly
    beam = "beam"
    fb = info["beams"][beam]
    bs = asm.slices[beam]
    rng = np.random.default_rng(3)
    ns = 7
    q = q0 + np.zeros((ns, asm.nv))
    q[:, bs.start + 3:bs.stop] += 1e-4 * rng.standard_normal((ns, bs.stop - bs.start - 3))
    v = 0.05 * rng.standard_normal((ns, asm.nv))
    tau = rng.standard_normal((ns, asm.nv))
    rec = _Result(SimpleNamespace(t=np.arange(ns) * 1e-3,
                                  channels={"q": q, "v": v, "tau": tau}))
    amp = s0r._vibration_coupled(rec, asm, beam, fb)
    nb = len(fb.basis.interface_dofs)
    s = np.linspace(0.0, fb.length, s0r.STATIONS)
    Phi = fb.basis.shapes(s, "v", 0)[:, nb:]
    Kmm = np.asarray(fb.K)[nb:, nb:]
    data = fb.create_data()
    for k in range(ns):
        a, _ = constrained_dynamics(asm, q[k], v[k], tau[k])
        Mmm = fb.mass_matrix(data, q[k][bs])[3 + nb:, 3 + nb:]
        ref = -Phi @ np.linalg.solve(Kmm, Mmm @ a[bs][3 + nb:])
        err = np.max(np.abs(rec.channels["v_f"][k] - ref)) / np.max(np.abs(ref))
        assert err < KERNEL_EQUIV_REL, (k, err)
        assert abs(amp[k] - np.max(np.abs(ref))) <= KERNEL_EQUIV_REL * np.max(np.abs(ref))
    assert np.max(amp) > 0.0
    # the compiled batch ran (not the per-sample fallback)
    out = np.empty((ns, bs.stop - bs.start - 3 - nb))
    assert modal_inertia_forces(asm, q, v, tau, bs.start + 3 + nb, bs.stop, out)


class _Result:
    """The part of SimulationResult that _vibration_coupled reads and writes."""

    def __init__(self, ns: SimpleNamespace) -> None:
        self.t = ns.t
        self.channels = dict(ns.channels)
        self.units = {}

    def __getitem__(self, key: str) -> np.ndarray:
        return self.channels[key]
