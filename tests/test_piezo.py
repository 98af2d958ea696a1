"""Piezoelectric patches on beams: per-element FEM sections, static actuation
against closed forms (moment pair, composite neutral axis, PVDF bimorph), assumed-modes
convergence, modal input vectors on every basis kind, twist pairs, sign convention, errors."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.fem import FEMBeam, hermite, mesh_with_nodes_at, planar_element
from flexdyn.beam.fem_basis import CraigBamptonBasis, FEMBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.piezo import (
    PVDF,
    PZT_5A,
    PZT_5H,
    Patch,
    PatchedBeam,
    PiezoMaterial,
    TwistPair,
    cantilever_tip_deflection_per_volt,
    collocated_pair,
)
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.stacked import StackedBasis
from flexdyn.errors import NonPhysicalError, ShapeError
from tolerances import (
    PIEZO_AMM_STATIC_REL,
    PIEZO_CURVATURE_OUTSIDE,
    PIEZO_NODAL_EXACT,
    PIEZO_STATIC_REL,
)

L, B, H = 0.5, 0.03, 2e-3  # aluminium cantilever [m]
TP = 0.5e-3  # patch thickness [m]
X1, X2 = 0.02, 0.12  # patch span [m]
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))


def _curvatures(beam: FEMBeam, u: np.ndarray) -> np.ndarray:
    """v'' at each element's midpoint from the nodal (v, theta_z) of the static solution."""
    v = u[beam.dofs_named(("v",))]
    th = u[beam.dofs_named(("theta_z",))]
    out = []
    for e, le in enumerate(beam.element_lengths):
        h2 = hermite(0.5, float(le), deriv=2)
        out.append(h2 @ np.array([v[e], th[e], v[e + 1], th[e + 1]]))
    return np.asarray(out)


# --- FEM with per-element sections -----------------------------------------------------------
def test_fem_sections_default_and_explicit_forms_agree():
    a = FEMBeam(PROPS, 10, bc="clamped-free")
    b = FEMBeam(PROPS, None, bc="clamped-free", nodes=np.linspace(0, L, 11),
                sections=[PROPS] * 10)
    c = FEMBeam(PROPS, 10, bc="clamped-free", sections={"EIz": np.full(10, PROPS.EIz)})
    np.testing.assert_array_equal(a.K, b.K)
    np.testing.assert_array_equal(a.M, c.M)
    assert a.le == pytest.approx(L / 10)
    # two unequal elements with their own sections: K is the sum of the element matrices
    nodes = np.array([0.0, 0.1, 0.5])
    s = FEMBeam(PROPS, None, nodes=nodes, sections=[PROPS.scaled(2.0), PROPS])
    K = np.zeros((9, 9))
    K[:6, :6] += planar_element(2.0 * PROPS.EIz, 2.0 * PROPS.EA, PROPS.rhoA, 0.1)[0]
    K[3:, 3:] += planar_element(PROPS.EIz, PROPS.EA, PROPS.rhoA, 0.4)[0]
    np.testing.assert_allclose(s.K, K, rtol=1e-15, atol=0)
    assert not s.uniform_mesh
    with pytest.raises(NonPhysicalError, match="le"):
        _ = s.le
    assert s.element_at(np.array([0.05, 0.1, 0.3, 0.5])).tolist() == [0, 1, 1, 1]


def test_fem_stepped_cantilever_tip_compliance():
    # tip force on a two-segment cantilever: w(L) = int_0^L (L - x)^2 / EI(x) dx
    a, EI1, EI2 = 0.13, 2.0 * PROPS.EIz, PROPS.EIz
    nodes = mesh_with_nodes_at(L, [a], 20)
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    beam = FEMBeam(PROPS, None, bc="clamped-free", nodes=nodes,
                   sections={"EIz": np.where(mids < a, EI1, EI2)})
    f = np.zeros(beam.ndof)
    f[beam.dof_index(-1, "v")] = 1.0
    w = beam.static(f)[beam.dof_index(-1, "v")]
    ref = (L**3 - (L - a) ** 3) / (3 * EI1) + (L - a) ** 3 / (3 * EI2)
    assert abs(w / ref - 1) < PIEZO_STATIC_REL


def test_fem_section_errors():
    with pytest.raises(ShapeError, match="sections"):
        FEMBeam(PROPS, 4, sections=[PROPS] * 3)
    with pytest.raises(NonPhysicalError, match="nodes"):
        FEMBeam(PROPS, None, nodes=[0.0, 0.3, 0.2, L])
    with pytest.raises(ShapeError, match="n_elements"):
        FEMBeam(PROPS, 5, nodes=[0.0, 0.2, L])
    with pytest.raises(NonPhysicalError, match="sections"):
        FEMBeam(PROPS, 2, sections={"E": [1.0, 2.0]})
    assert np.ptp(np.diff(mesh_with_nodes_at(L, [X1, X2], 50))) < 1e-15


# --- static actuation -------------------------------------------------------------------------
@pytest.mark.parametrize("pair", [False, True])
def test_static_patch_moment_pair(pair):
    act, sen = collocated_pair(PZT_5H, X1, X2, TP, B)
    patches = [act, sen] if pair else [act]
    pb = PatchedBeam(PROPS, patches, depth_y=H, include_stiffness=pair, include_mass=pair)
    beam = pb.fem_beam(20)  # 21 elements; the solve's round-off grows like n^4
    u = beam.static(pb.fem_load(beam, 0))
    kap = _curvatures(beam, u)
    mids = 0.5 * (beam.nodes[:-1] + beam.nodes[1:])
    inside = (mids > X1) & (mids < X2)
    assert np.max(np.abs(kap[~inside])) < PIEZO_CURVATURE_OUTSIDE * np.min(np.abs(kap[inside]))
    EI = pb.section_at(0.5 * (X1 + X2)).EIz
    if pair:  # symmetric pair: the neutral axis stays on the mid-plane, EI grows
        assert pb.neutral_axis(0) == 0.0
        I_p = B * TP**3 / 12 + B * TP * ((H + TP) / 2) ** 2
        assert EI == pytest.approx(PROPS.EIz + 2 * PZT_5H.E * I_p, rel=1e-14)
    else:
        assert EI == PROPS.EIz
    # g_a = -E_p b_p d31 z_m with z_m = (h + t_p) / 2 (the pair keeps the axis)
    assert pb.gains[0] == pytest.approx(-PZT_5H.E * B * PZT_5H.d31 * (H + TP) / 2, rel=1e-14)
    ref = cantilever_tip_deflection_per_volt(pb.gains[0], X1, X2, L, EI)
    tip = u[beam.dof_index(-1, "v")]
    assert abs(tip / ref - 1) < PIEZO_STATIC_REL
    assert tip > 0  # PZT on +y poled outward, V > 0: the beam curves towards +y


def test_single_patch_composite_neutral_axis_matches_bimetal():
    # equal widths: Timoshenko's bi-metal strip (1925) curvature for a free-strain mismatch
    # Lambda = d31 V / t_p between the layers, kappa = 6 (1 + m)^2 Lambda / (h (3 (1 + m)^2 +
    # (1 + m n) (m^2 + 1 / (m n)))), m = t1 / t2, n = E1 / E2, h = t1 + t2
    patch = Patch(PZT_5A, X1, X2, TP, B, face="+y")
    pb = PatchedBeam(PROPS, [patch], depth_y=H, include_mass=False)
    beam = pb.fem_beam(50)
    u = beam.static(pb.fem_load(beam, 0))
    kap = _curvatures(beam, u)[beam.element_at(0.5 * (X1 + X2))]
    m, n = TP / H, PZT_5A.E / ALUMINIUM.E
    lam = PZT_5A.d31 * 1.0 / TP
    ref = 6 * (1 + m) ** 2 * lam / ((TP + H) * (3 * (1 + m) ** 2 + (1 + m * n)
                                                  * (m**2 + 1 / (m * n))))
    assert abs(abs(kap) / abs(ref) - 1) < PIEZO_STATIC_REL
    # the composite axis: E A weighted centroid, and z_m measured from it
    EA_p = PZT_5A.E * B * TP
    y_na = EA_p * (H + TP) / 2 / (PROPS.EA + EA_p)
    assert pb.neutral_axis(0) == pytest.approx(y_na, rel=1e-14)
    assert pb.gains[0] == pytest.approx(-PZT_5A.E * B * PZT_5A.d31 * ((H + TP) / 2 - y_na),
                                        rel=1e-14)


def test_pvdf_series_bimorph_deflection():
    t = 1e-4  # total thickness [m]: two oppositely poled layers of t / 2, no host
    top = Patch(PVDF, 0.0, L, t / 2, B, face="+y", poling=1)
    bottom = Patch(PVDF, 0.0, L, t / 2, B, face="-y", poling=1)
    pb = PatchedBeam(None, [top, bottom], depth_y=0.0, length=L)
    beam = pb.fem_beam(20)
    V = 10.0  # series connection: V / 2 across each layer, opposite sign relative to poling
    u = beam.static(0.5 * V * (pb.fem_load(beam, 0) - pb.fem_load(beam, 1)))
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    w = np.array([u[beam.dof_index(beam.node_at(s), "v")] for s in x])
    ref = 3 * PVDF.d31 * V * x**2 / (2 * t**2)
    # d31 > 0: V > 0 stretches the top layer, the strip curves towards -y
    np.testing.assert_allclose(-w / ref, 1.0, rtol=PIEZO_STATIC_REL, atol=0)


def test_assumed_modes_convergence():
    act = Patch(PZT_5H, X1, X2, TP, B)
    pb = PatchedBeam(PROPS, [act], depth_y=H, include_stiffness=False, include_mass=False)
    basis = AnalyticBasis(PROPS, "clamped-free", 30)
    b = pb.input_matrix(basis)[:, 0]
    tip = basis.shapes([L])[0]
    terms = tip * b / np.diag(basis.stiffness)
    ref = cantilever_tip_deflection_per_volt(pb.gains[0], X1, X2, L, PROPS.EIz)
    ns = np.arange(1, 31)
    err = np.abs(np.cumsum(terms) / ref - 1)  # the convergence curve (n, error)
    curve = np.column_stack([ns, err])
    assert curve[9, 1] <= PIEZO_AMM_STATIC_REL
    assert curve[29, 1] < curve[9, 1] < curve[2, 1]  # it converges


# --- modal vectors on every basis -------------------------------------------------------------
def test_input_matrix_on_fem_and_craig_bampton_equals_nodal_projection():
    act, sen = collocated_pair(PZT_5H, X1, X2, TP, B)
    pb = PatchedBeam(PROPS, [act, sen], depth_y=H)
    beam = pb.fem_beam(50)
    fb = FEMBasis(beam, 8)
    Bm = pb.input_matrix(fb)
    ref = np.column_stack([fb.vectors.T @ pb.fem_load(beam, k) for k in range(2)])
    assert np.max(np.abs(Bm - ref)) < PIEZO_NODAL_EXACT * np.max(np.abs(ref))
    np.testing.assert_array_equal(pb.output_matrix(fb), Bm.T)
    # Craig-Bampton of the uniform host (patch mass/stiffness not in a CB of props): still a
    # basis whose columns interpolate nodal vectors
    cb = CraigBamptonBasis(PROPS, 50, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta_z"), (L, "theta_z")], n_modes=4)
    bare = PatchedBeam(PROPS, [act], depth_y=H, include_stiffness=False, include_mass=False)
    Bcb = bare.input_matrix(cb)[:, 0]
    ref = cb.vectors.T @ bare.fem_load(cb.beam, 0)
    assert np.max(np.abs(Bcb - ref)) < PIEZO_NODAL_EXACT * np.max(np.abs(ref))


def test_space_frame_planes_stacked_basis_and_floating_body():
    # square tube-like section: patches on +y (plane v) and +z (plane w)
    props = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.02, 0.02))
    py = Patch(PZT_5H, X1, X2, TP, 0.02, face="+y")
    pz = Patch(PZT_5H, X1, X2, TP, 0.02, face="+z")
    pb = PatchedBeam(props, [py, pz], depth_y=0.02, depth_z=0.02, include_stiffness=False,
                     include_mass=False)
    beam = pb.fem_beam(25, kind="frame")
    u_y = beam.static(pb.fem_load(beam, 0))
    u_z = beam.static(pb.fem_load(beam, 1))
    EI = props.EIz
    ref = cantilever_tip_deflection_per_volt(pb.gains[0], X1, X2, L, EI)
    assert abs(u_y[beam.dof_index(-1, "v")] / ref - 1) < PIEZO_STATIC_REL
    assert abs(u_z[beam.dof_index(-1, "w")] / ref - 1) < PIEZO_STATIC_REL  # +z: towards +z
    assert abs(u_y[beam.dof_index(-1, "w")]) < 1e-12 * ref
    fv = FEMBasis(beam, 4, planes=("v",))
    fw = FEMBasis(beam, 4, planes=("w",))
    st = StackedBasis(fv, fw)
    Bst = pb.input_matrix(st)
    assert np.all(Bst[4:, 0] == 0) and np.all(Bst[:4, 1] == 0)
    np.testing.assert_allclose(Bst[:4, 0], pb.input_matrix(fv)[:, 0], rtol=1e-14)
    np.testing.assert_allclose(Bst[4:, 1], pb.input_matrix(fw)[:, 1], rtol=1e-14)
    # floating-frame body: the self-equilibrated moment pair does no work on the frame
    body = FloatingBeam(AnalyticBasis(PROPS, "clamped-free", 4), gravity=(0.0, 0.0))
    one = PatchedBeam(PROPS, [Patch(PZT_5H, X1, X2, TP, B, voltage_limit=50.0)], depth_y=H)
    f = one.body_force(body, [80.0])
    assert np.all(f[:3] == 0.0)
    np.testing.assert_allclose(f[3:], 50.0 * one.input_matrix(body.basis)[:, 0], rtol=1e-15)


def test_twist_pair_static_twist():
    props = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))
    mat = PiezoMaterial("anisotropic", E=PZT_5H.E, d31=PZT_5H.d31, rho=PZT_5H.rho,
                        eps33=PZT_5H.eps33, G=PZT_5H.G)
    tw = TwistPair(mat, X1, X2, TP, B, d36=2.0 * PZT_5H.d31)
    pb = PatchedBeam(props, [tw], depth_y=H, include_stiffness=False, include_mass=False)
    assert pb.gains[0] == pytest.approx(4 * PZT_5H.G * B * (H + TP) / 2 * 2 * PZT_5H.d31)
    beam = pb.fem_beam(50, kind="frame")
    u = beam.static(pb.fem_load(beam, 0))
    phi_tip = u[beam.dof_index(-1, "theta_x")]
    assert abs(phi_tip / (pb.gains[0] * (X2 - X1) / props.GJ) - 1) < PIEZO_STATIC_REL
    fb = FEMBasis(beam, 12, planes=("v",), include_torsion=True)
    assert "phi" in fb.family
    Bt = pb.input_matrix(fb)[:, 0]
    ref = fb.vectors.T @ pb.fem_load(beam, 0)
    assert np.max(np.abs(Bt - ref)) < PIEZO_NODAL_EXACT * np.max(np.abs(ref))
    assert tw.capacitance == pytest.approx(2 * PZT_5H.eps33 * B * (X2 - X1) / TP)


def test_materials_and_capacitance():
    assert PZT_5H.E == pytest.approx(60.6e9, rel=1e-3) and PZT_5H.d31 < 0
    assert PZT_5A.d31 == -171e-12 and PVDF.d31 > 0
    p = Patch(PZT_5H, X1, X2, TP, B, voltage_limit=200.0)
    assert p.capacitance == pytest.approx(3400 * 8.8541878128e-12 * B * (X2 - X1) / TP)
    np.testing.assert_array_equal(p.saturate([-300.0, 10.0, 250.0]), [-200.0, 10.0, 200.0])


@pytest.mark.parametrize("kwargs, name", [
    ({"thickness": -1e-3}, "thickness"),
    ({"width": 0.0}, "width"),
    ({"voltage_limit": 0.0}, "voltage_limit"),
    ({"voltage_limit": -5.0}, "voltage_limit"),
    ({"x2": 0.01}, "x2"),
    ({"face": "top"}, "face"),
])
def test_patch_bad_values_named(kwargs, name):
    args = {"material": PZT_5H, "x1": X1, "x2": X2, "thickness": TP, "width": B} | kwargs
    with pytest.raises(NonPhysicalError) as exc:
        Patch(**args)
    assert exc.value.name == name


def test_patch_outside_beam_and_partial_overlap_named():
    with pytest.raises(NonPhysicalError) as exc:
        PatchedBeam(PROPS, [Patch(PZT_5H, 0.45, 0.55, TP, B)], depth_y=H)
    assert exc.value.name == "x2"
    with pytest.raises(NonPhysicalError, match="whole"):
        PatchedBeam(PROPS, [Patch(PZT_5H, 0.1, 0.2, TP, B),
                            Patch(PZT_5H, 0.15, 0.25, TP, B, face="-y")], depth_y=H)
    with pytest.raises(NonPhysicalError) as exc:
        PatchedBeam(PROPS.__class__.planar(L, 1.0, 1.0), [Patch(PZT_5H, X1, X2, TP, B)],
                    depth_y=H)
    assert exc.value.name == "EA"
    with pytest.raises(NonPhysicalError) as exc:
        PatchedBeam(PROPS, [Patch(PZT_5H, X1, X2, TP, B)], depth_y=-H)
    assert exc.value.name == "depth_y"
