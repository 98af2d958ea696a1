"""A beam with bonded piezoelectric patches and, optionally, viscoelastic layers, as one linear
time-invariant model with electrical ports, and its sampled closed loop under an active damping
law, stepped exactly (the plant of the ``smart-beam`` scenario kind).

Model
-----
A planar FEM beam (:class:`~flexdyn.beam.fem.FEMBeam`, nodes at every patch and layer edge,
each element with its composite patch section from :class:`~flexdyn.beam.piezo.PatchedBeam`)
is reduced to coordinates q (n,):

- without layers: the first ``n_modes`` mass-normalised FEM modes (M = I, K = diag omega^2);
- with layers (:class:`~flexdyn.beam.layers.LayeredBeam` on that beam): the Ritz-enriched
  reduction :meth:`~flexdyn.beam.layers.AffineViscoelasticModel.reduce` on ``n_modes`` bending
  modes, the cores' Zener or Kelvin-Voigt terms kept (:class:`~flexdyn.beam.layers.
  ViscoelasticSystem`, Zener internal fields as states).

The structural damping is modal, ratio zeta_s on every real mode of (K_s, M) (K_s the relaxed
stiffness): C = M Phi diag(2 zeta_s omega) Phi^T M. Patch voltages V (m_a,) act through the
generalised force f = b V, b (n, m_a) the projection of the nodal moment pairs g_a [theta(x2) -
theta(x1)] (Preumont, *Vibration Control of Active Structures*, 3rd ed., 2011, ch. 4); the
sensor charges are Q = c q, c (m_s, n) the same projection of the sensor patches (collocated
sensor: c = b^T). The mechanical state x = (q, q', z_j) (N,) obeys x' = A x + B_f b V.

Sampled loop
------------
A law of :mod:`flexdyn.control.vibration_feedback` (or :class:`~flexdyn.control.lqg.ModalLQG`)
with realisation (Ak, Bk, Ck, Dk) on its measured signal y = C_y x is sampled at the step h:
u_k = sat(Ck xk_k + Dk y_k), held over [t_k, t_k + h); the plant and the controller state
advance by their exact zero-order-hold maps (one matrix exponential each, built once), and the
work of the voltages and the dissipated energy over each step are exact quadratic forms in
(x_k, u_k) (Van Loan's integrals, :func:`~flexdyn.beam.layers.van_loan_integral`).

By default (``form="modal"``) the loop steps real modal coordinates xi of the plant
(:func:`modal_form`): x = T xi with T a real basis of the eigenvectors kept (Re v, Im v per
complex pair, v per real pole), e^{Lam h} block-diagonal (2 x 2 and 1 x 1 blocks), so the
state map costs O(N) per step instead of O(N^2); every plant, bare or layered, is stepped by
this one path (compiled: :func:`~flexdyn.control.smart_kernels.modal_loop_run`). A bare beam
keeps all its 2 n states (the modal form equals the dense stepping to round-off); a layered
beam keeps its ``n_modes`` lowest complex pairs and ``relaxation_states`` real poles (those
with the largest share of the static tip flexibility) of the Ritz reduction's (2 + m) n
states. The reduction is a Galerkin projection in the energy inner product on an A-invariant
subspace, so the kept eigenvalues (the modal damping of the layers) are exact and the energy
books of the reduced loop close to round-off; the dropped Ritz pairs and relaxation poles
change the response to a static initial deflection and to the voltages by the amount
bench/bench_smart.py reports (``accuracy_*``). ``form="dense"`` steps every mechanical state
with dense products (the reference) (Franklin, Powell & Workman, *Digital Control of Dynamic
Systems*, 3rd ed., 1998, sec. 4.3.3). The dynamics are exact for any step: the step only
samples the law.

Damping ratios by mode identity: the eigenvalues of the continuous closed loop are matched to
the open-loop real modes by the mass-weighted MAC of their displacement parts
|phi^T M v_q|^2 / ((phi^T M phi) (v_q^H M v_q)) (Allemang & Brown, "A correlation coefficient
for modal vector analysis", Proc. 1st IMAC, 1982; an optimal assignment,
scipy.optimize.linear_sum_assignment); zeta = -Re lambda / |lambda|.

Units: SI (m, s, V, C, A, J).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.damping import modal_damping
from flexdyn.beam.electromechanical import PiezoBeamModel, closed_loop_matrix, zoh
from flexdyn.beam.fem import FEMBeam, mesh_with_nodes_at
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.layers import (
    Layer,
    LayeredBeam,
    ModalLossFactors,
    ViscoelasticSystem,
    van_loan_integral,
)
from flexdyn.beam.piezo import Patch, PatchedBeam
from flexdyn.beam.section import BeamProperties
from flexdyn.control.smart_kernels import modal_loop_run, sampled_loop_run
from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative, check_positive
from flexdyn.sim.metrics import energy_balance_rel

__all__ = ["LoopRun", "ModalForm", "SmartBeamPlant", "build_smart_plant", "modal_form",
           "sampled_loop_matrix", "simulate_loop"]

FloatArray = NDArray[np.float64]
OUTPUTS = ("charge", "current", "voltage", "tip", "tip_velocity")


class SmartBeamPlant:
    """Linear model of a patched (optionally layered) beam with its electrical ports (module
    docstring). It offers what the laws of :mod:`flexdyn.control.vibration_feedback` and
    :class:`~flexdyn.control.lqg.ModalLQG` read from a plant for their closed loops: ``A``
    (N, N), ``B`` (N, m_a) [per volt], ``output(name)``.

    Parameters
    ----------
    system: the :class:`ViscoelasticSystem` of the coordinates (structural damping included).
    b: (n, m_a) generalised force per actuator volt [N m / V per coordinate].
    c: (m_s, n) sensor charge per coordinate [C].
    tip_row: (n,) tip deflection per coordinate [m].
    capacitance: (m_s,) sensor capacitances [F].
    layered: whether the coordinates carry viscoelastic layers.

    Attributes: ``n``, ``N`` (mechanical states), ``omega`` (n,) [rad/s] and ``Phi`` (n, n)
    the real M-normalised modes of (K_s, M) (K_s the relaxed stiffness), ``M``, ``layered``;
    set by :func:`build_smart_plant`: ``beam`` (the FEM beam), ``patched`` (its
    :class:`~flexdyn.beam.piezo.PatchedBeam`), ``patched_model`` (the
    :class:`~flexdyn.beam.electromechanical.PiezoBeamModel` of the beam without layers, on the
    same mesh and modes: the LQG design model), ``loss`` (the layered beam's
    :class:`~flexdyn.beam.layers.ModalLossFactors` of its first modes, or None).
    """

    def __init__(self, system: ViscoelasticSystem, b: ArrayLike, c: ArrayLike,
                 tip_row: ArrayLike, capacitance: ArrayLike, layered: bool = False) -> None:
        self.system = system
        self.n = system.n
        self.N = system.A.shape[0]
        self.b = np.asarray(b, dtype=float).reshape(self.n, -1)
        self.c = np.asarray(c, dtype=float).reshape(-1, self.n)
        self.tip_row = np.asarray(tip_row, dtype=float).reshape(self.n)
        self.capacitance = np.asarray(capacitance, dtype=float).reshape(-1)
        if self.capacitance.shape != (self.c.shape[0],):
            raise ShapeError(f"capacitance: expected {self.c.shape[0]} values, got "
                             f"{self.capacitance.shape}", name="capacitance",
                             expected=self.c.shape[0], got=self.capacitance.shape)
        self.layered = bool(layered)
        self.M = system.M
        lam, Phi = scipy.linalg.eigh(system.K_static, system.M)
        self.omega = np.sqrt(np.maximum(lam, 0.0))
        self.Phi = Phi
        self.A = system.A
        self.B = system.B @ self.b
        self.beam: FEMBeam | None = None
        self.patched: PatchedBeam | None = None
        self.patched_model: PiezoBeamModel | None = None
        self.loss: ModalLossFactors | None = None

    def output(self, name: str) -> tuple[FloatArray, FloatArray]:
        """(C, D) of output ``name`` on the mechanical state: 'charge' [C], 'current' [A],
        'voltage' [V] (sensors), 'tip' [m], 'tip_velocity' [m/s]."""
        n, N = self.n, self.N
        ma = self.b.shape[1]
        rows = {"charge": (self.c, 0), "current": (self.c, 1),
                "voltage": (self.c / self.capacitance[:, None], 0),
                "tip": (self.tip_row[None, :], 0), "tip_velocity": (self.tip_row[None, :], 1)}
        if name not in rows:
            raise NonPhysicalError(f"output: expected one of {OUTPUTS}, got {name!r}",
                                   name="output", expected=OUTPUTS, got=name)
        r, block = rows[name]
        C = np.zeros((r.shape[0], N))
        C[:, block * n:(block + 1) * n] = r
        return C, np.zeros((r.shape[0], ma))

    def residues(self, actuator: int = 0, sensor: int = 0) -> FloatArray:
        """Modal residues r_k = (c Phi)_sk (Phi^T b)_ka (n,) of the charge transfer function
        sensor <- actuator on the real modes of (K_s, M) [C / (V s^2)]."""
        return (self.c[sensor] @ self.Phi) * (self.Phi.T @ self.b[:, actuator])

    def residue_sign(self, actuator: int = 0, sensor: int = 0) -> float:
        """sgn of the channel's residues (that of the largest |r_k| when they differ)."""
        r = self.residues(actuator, sensor)
        return float(np.sign(r[np.argmax(np.abs(r))]))

    def dvf_gain(self, added_zeta: float, mode: int = 0, actuator: int = 0,
                 sensor: int = 0) -> float:
        """DVF gain g [V/A] whose first-order damping increment g |r_k| / (2 omega_k) on mode
        ``mode`` (0-based) equals ``added_zeta`` (Preumont 2011, ch. 6)."""
        z = check_positive("added_zeta", added_zeta)
        r = abs(float(self.residues(actuator, sensor)[mode]))
        if r == 0.0:
            raise NonPhysicalError(f"mode {mode + 1}: expected a mode the patch pair "
                                   "controls, got a zero residue", name="mode",
                                   expected="|r_k| > 0", got=0.0)
        return 2.0 * z * float(self.omega[mode]) / r

    def closed_loop(self, law: Any | None) -> FloatArray:
        """Continuous closed-loop matrix under ``law`` (state (x, xk)); A for None."""
        if law is None:
            return self.A.copy()
        C, D = law.plant_output(self)
        return closed_loop_matrix(self.A, self.B, C, D, law.realisation())

    def modal_damping(self, A_cl: ArrayLike, n_modes: int = 3
                      ) -> tuple[NDArray[np.complex128], FloatArray, FloatArray]:
        """(lambda, zeta, mac) (n_modes,) of the closed-loop eigenvalues matched to the first
        ``n_modes`` real modes by the mass-weighted MAC of the displacement part (module
        docstring)."""
        lam, V = np.linalg.eig(np.asarray(A_cl, dtype=float))
        keep = lam.imag > 1e-9 * np.abs(lam)
        lam, Vq = lam[keep], V[: self.n, keep]
        P = self.Phi[:, :n_modes]
        MP = self.M @ P
        num = np.abs(MP.T @ Vq) ** 2
        den = np.outer(np.einsum("ij,ij->j", P, MP),
                       np.einsum("ij,ik,kj->j", np.conj(Vq), self.M, Vq).real)
        mac = num / den
        rows, cols = scipy.optimize.linear_sum_assignment(-mac)
        order = np.argsort(rows)
        lam_k = lam[cols[order]]
        return lam_k, -lam_k.real / np.abs(lam_k), mac[rows[order], cols[order]]

    def static_state(self, tip: float) -> FloatArray:
        """Mechanical state (N,) at rest under the static tip force that gives the tip
        deflection ``tip`` [m] (relaxed internal fields: held long at that shape)."""
        q = np.linalg.solve(self.system.K_static, self.tip_row)
        flex = float(self.tip_row @ q)
        if not flex > 0.0:
            raise NonPhysicalError(f"tip: expected a beam whose tip can deflect (a free tip, "
                                   f"static flexibility > 0), got a tip flexibility {flex:.3e} "
                                   "m/N (a supported tip)", name="tip",
                                   expected="tip flexibility > 0", got=flex)
        q *= tip / flex
        return self.system.initial_state(q)[: self.N]


def _add_tip_body(beam: FEMBeam, body: tuple[float, float, float]) -> None:
    """Add a rigid body (m, S, J) at the last node of a planar ``beam`` (see
    :func:`build_smart_plant`); J >= S^2 / m (its own inertia about its centre >= 0)."""
    if len(body) != 3:
        raise ShapeError(f"tip_body: expected (m, S, J), got {len(body)} values",
                         name="tip_body", expected=3, got=len(body))
    m, S, J = (float(x) for x in body)
    check_nonnegative("tip_body mass", m)
    check_nonnegative("tip_body inertia", J)
    if m * J < S * S * (1.0 - 1e-12) or (m == 0.0 and S != 0.0):
        raise NonPhysicalError(f"tip_body: expected J >= S^2 / m (a positive semi-definite "
                               f"mass block), got m = {m}, S = {S}, J = {J}", name="tip_body",
                               expected="J m >= S^2", got=(m, S, J))
    v, th = beam.dof_index(-1, "v"), beam.dof_index(-1, "theta_z")
    beam.add_point_mass(len(beam.nodes) - 1, m, J)
    beam.M[v, th] += S
    beam.M[th, v] += S


def build_smart_plant(props: BeamProperties, depth: float, patches: Sequence[Patch],
                      actuators: Sequence[int], sensors: Sequence[int], *,
                      layers: Sequence[Layer] = (), n_modes: int = 6, elements: int = 20,
                      bc: str = "clamped-free", zeta_s: float = 0.0,
                      loss_modes: int = 3, relaxation_states: int = 2,
                      tip_body: tuple[float, float, float] | None = None) -> SmartBeamPlant:
    """The :class:`SmartBeamPlant` of a beam.

    Parameters
    ----------
    props: the host beam (length L [m], EA needed with layers or patch stiffness).
    depth: host depth [m] through the bending plane (faces +/-y at +/- depth / 2).
    patches: the bonded :class:`~flexdyn.beam.piezo.Patch` objects; ``actuators`` and
        ``sensors`` index them (driven by voltages, read as charges). With no patches, or no
        actuators or no sensors, the plant has no ports and ``patched_model`` is None (a
        passive beam; ``patched`` is None without patches).
    layers: :class:`~flexdyn.beam.layers.FreeLayer` / ``ConstrainedLayer`` objects (Zener or
        Kelvin-Voigt cores).
    n_modes: bending modes kept (with layers: plus their Ritz vectors).
    elements: about this many FEM elements (nodes added at every patch and layer edge).
    bc: supports of the FEM beam.
    zeta_s: structural damping ratio on every real mode of (K_s, M), >= 0.
    loss_modes: modes whose loss factors are computed when there are layers.
    relaxation_states: with layers, the slowest real (relaxation) poles that the sampled loop
        keeps beside the ``n_modes`` complex pairs (:func:`modal_form`; ``n_modes`` and
        ``relaxation_states`` are set on the plant).
    tip_body: (m [kg], S [kg m], J [kg m^2]) of a rigid body fixed to the node at x = L:
        its mass, static moment m c and inertia J_c + m c^2 about that node (c [m] the centre
        of mass beyond the node, along the beam axis). Its kinetic energy
        (m v^2 + 2 S v theta + J theta^2) / 2 (v, theta the node's deflection and slope; the
        axial motion u carries m too) adds [[m, S], [S, J]] to the (v, theta_z) mass block of
        that node (Meirovitch, *Fundamentals of Vibrations*, 2001, ch. 8: the clamped-free
        beam with a tip body). Default: none.
    """
    check_nonnegative("zeta_s", zeta_s)
    check_positive("depth", depth)
    pb = PatchedBeam(props, list(patches), depth_y=depth) if len(patches) else None
    L = props.length
    edges = set() if pb is None else set(pb.edges.tolist())
    for lay in layers:
        edges |= {float(lay.x1), float(lay.x2)}
    nodes = mesh_with_nodes_at(L, sorted(e for e in edges if 0.0 < e < L), elements)
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    beam = FEMBeam(props, None, bc=bc, nodes=nodes,
                   sections=None if pb is None else [pb.section_at(float(x)) for x in mids])
    if tip_body is not None:
        _add_tip_body(beam, tip_body)
    f_a = np.zeros((beam.ndof, 0))
    f_s = np.zeros((beam.ndof, 0))
    if len(actuators):
        f_a = np.stack([pb.fem_load(beam, k) for k in actuators], axis=1)
    if len(sensors):
        f_s = np.stack([pb.fem_load(beam, k) for k in sensors], axis=1)
    tip_dof = beam.dof_index(len(nodes) - 1, "v")
    cap = pb.capacitances[list(sensors)] if pb is not None and len(sensors) else np.zeros(0)
    basis = FEMBasis(beam, n_modes)
    bare = (PiezoBeamModel(basis, pb, actuators=actuators, sensors=sensors, damping=zeta_s)
            if len(actuators) and len(sensors) else None)
    if not layers:
        V = basis.vectors
        M = np.eye(basis.n)
        K = np.asarray(basis.stiffness, dtype=float)
        sysm = ViscoelasticSystem(M, K, [], damping=modal_damping(M, K, zeta_s))
        plant = SmartBeamPlant(sysm, V.T @ f_a, (V.T @ f_s).T, V[tip_dof], cap)
    else:
        lb = LayeredBeam(beam, list(layers), base_thickness=depth)
        red = lb.reduce(n_modes)
        Ks = ViscoelasticSystem(red.M, red.K0, red.terms).K_static
        sysm = ViscoelasticSystem(red.M, red.K0, red.terms,
                                  damping=modal_damping(red.M, Ks, zeta_s))
        b = np.array([red.row(lb.beam_vector(f_a[:, j])) for j in range(f_a.shape[1])]
                     ).reshape(-1, red.n).T
        c = np.array([red.row(lb.beam_vector(f_s[:, j])) for j in range(f_s.shape[1])]
                     ).reshape(-1, red.n)
        tip = np.zeros(beam.ndof)
        tip[tip_dof] = 1.0
        plant = SmartBeamPlant(sysm, b, c, red.row(lb.beam_vector(tip)), cap, layered=True)
        plant.loss = lb.loss_factors(loss_modes)
    plant.beam, plant.patched, plant.patched_model = beam, pb, bare
    plant.n_modes = int(n_modes)
    plant.relaxation_states = int(relaxation_states) if layers else 0
    return plant


@dataclass
class LoopRun:
    """Result of :func:`simulate_loop`: t (K,) [s] recorded times, x (K, N) mechanical states,
    tip (K,) [m], voltage (K, m_a) [V] the command held from each recorded time on (the last
    step's at the end), kinetic, potential, work_in, work_diss (K,) [J],
    energy_balance_rel (:func:`flexdyn.sim.metrics.energy_balance_rel`), voltage_peak [V]
    (max |u| over every step)."""

    t: FloatArray
    x: FloatArray
    tip: FloatArray
    voltage: FloatArray
    kinetic: FloatArray
    potential: FloatArray
    work_in: FloatArray
    work_diss: FloatArray
    energy_balance_rel: float | None
    voltage_peak: float


@dataclass
class ModalForm:
    """A plant's mechanical states in real modal coordinates, possibly truncated
    (:func:`modal_form`): x ~ T xi, xi' = Lam xi + B_xi u.

    T (N, r) a real basis of the A-invariant subspace of the kept eigenvalues ``lam`` (one
    column pair (Re v, Im v) per complex pair, one column per real pole), Lam (r, r) real
    block-diagonal (2 x 2 blocks [[sigma, omega], [-omega, sigma]], 1 x 1 blocks), B_xi (r, m_a)
    the actuators' input in the energy inner product, E_xi = T^T E T and D_xi = T^T D T (r, r)
    the energy and dissipation forms on xi, P (r, m_a) the voltages' power rows (q'(T xi) . b u
    = xi^T P u); ``partner`` (r,) the other row of each row's block (itself for a real pole);
    E (N, N) the energy form of the mechanical states.
    """

    T: FloatArray
    lam: NDArray[np.complex128]
    Lam: FloatArray
    B_xi: FloatArray
    E_xi: FloatArray
    D_xi: FloatArray
    P: FloatArray
    partner: NDArray[np.int64]
    E: FloatArray

    def project(self, x: ArrayLike) -> FloatArray:
        """xi (r,) of a mechanical state x (N,): its E-orthogonal projection on span T."""
        return np.linalg.solve(self.E_xi, self.T.T @ (self.E @ np.asarray(x, dtype=float)))


def modal_form(plant: SmartBeamPlant, n_pairs: int | None = None,
               n_real: int | None = None) -> ModalForm:
    """The :class:`ModalForm` of ``plant``: its real modal coordinates, truncated.

    Parameters
    ----------
    plant: the plant (state x (N,), x' = A x + B u).
    n_pairs: complex pairs kept, the lowest by |lambda| (default: the plant's ``n_modes``,
        or all its pairs).
    n_real: real (relaxation) poles kept, those with the largest share of the static tip
        flexibility, the DC residue |(c v_i)(w_i^T b)| / |lambda_i| of tip force to tip
        deflection (w_i the left eigenvector; a real pole of an internal field in the null
        space of its core stiffness has none). Default: the plant's ``relaxation_states``
        (0 for a bare beam).

    Returns
    -------
    ModalForm with r = 2 n_pairs + n_real coordinates.

    The reduction is a Galerkin projection on span T in the energy inner product E (the stored
    plus kinetic energy form, :meth:`~flexdyn.beam.layers.ViscoelasticSystem.energy_forms`):
    Lam = (T^T E T)^-1 T^T E A T is block-diagonal because span T is invariant under A (the
    kept eigenvalues are exact), and B_xi = (T^T E T)^-1 T^T E B. Since E A + A^T E = -2 D,
    d/dt (xi^T E_xi xi / 2) = xi^T P u - xi^T D_xi xi exactly: the reduced loop's energy
    books close to round-off whatever is dropped.
    """
    A = plant.A
    E, D = plant.system.energy_forms()
    lam, V = np.linalg.eig(A)
    scale = np.abs(lam).max()
    cplx = np.flatnonzero(lam.imag > 1e-9 * scale)
    real = np.flatnonzero(np.abs(lam.imag) <= 1e-9 * scale)
    cplx = cplx[np.argsort(np.abs(lam[cplx]))]
    # real poles ranked by their share of the static tip flexibility (the DC residue
    # (c v_i)(w_i^T b) / |lambda_i| of tip force -> tip deflection, w_i the left eigenvector):
    # the relaxation states a static load (the initial condition) and the slow creep need
    tip_x = np.zeros(A.shape[0])
    tip_x[: plant.n] = plant.tip_row
    b_tip = plant.system.B @ plant.tip_row
    W = np.linalg.inv(V)
    dc = np.abs((tip_x @ V[:, real]) * (W[real] @ b_tip) / lam[real])
    real = real[np.argsort(-dc)]
    n_pairs = getattr(plant, "n_modes", len(cplx)) if n_pairs is None else int(n_pairs)
    n_real = getattr(plant, "relaxation_states", 0) if n_real is None else int(n_real)
    if not (0 < n_pairs <= len(cplx)) or not (0 <= n_real <= len(real)):
        raise ShapeError(f"modal_form: expected 1 <= n_pairs <= {len(cplx)} and 0 <= n_real "
                         f"<= {len(real)}, got {n_pairs}, {n_real}", name="n_pairs",
                         expected=(len(cplx), len(real)), got=(n_pairs, n_real))
    cols, lams, partner = [], [], []
    r = 0
    for i in cplx[:n_pairs]:
        v = V[:, i]
        v = v / v[np.argmax(np.abs(v))]  # a real-dominant phase: Re v and Im v independent
        v = v / np.linalg.norm(v)  # one scale for both columns (Lam keeps its form)
        cols += [v.real, v.imag]
        lams.append(lam[i])
        partner += [r + 1, r]
        r += 2
    for i in real[:n_real]:
        cols.append(V[:, i].real / np.linalg.norm(V[:, i].real))
        lams.append(lam[i])
        partner.append(r)
        r += 1
    T = np.stack(cols, axis=1)
    Lam = np.zeros((r, r))
    k = 0
    for lm in lams:
        if lm.imag > 0.0:
            # A (a + i b) = (s + i w)(a + i b): A a = s a - w b, A b = w a + s b
            Lam[k:k + 2, k:k + 2] = [[lm.real, lm.imag], [-lm.imag, lm.real]]
            k += 2
        else:
            Lam[k, k] = lm.real
            k += 1
    E_xi = T.T @ E @ T
    E_xi = 0.5 * (E_xi + E_xi.T)
    B_xi = np.linalg.solve(E_xi, T.T @ E @ plant.B)
    n = plant.n
    form = ModalForm(T=T, lam=np.asarray(lams), Lam=Lam, B_xi=B_xi, E_xi=E_xi,
                     D_xi=0.5 * (T.T @ D @ T + (T.T @ D @ T).T), P=T[n:2 * n].T @ plant.b,
                     partner=np.asarray(partner, dtype=np.int64), E=E)
    return form


class _LoopMaps:
    """The exact maps of one step h of plant + law (built once per plant, law and h): on the
    mechanical state x (``modal`` None) or on the coordinates xi of a :class:`ModalForm`."""

    def __init__(self, plant: SmartBeamPlant, law: Any | None, h: float,
                 modal: ModalForm | None = None) -> None:
        N = plant.N
        n = plant.n
        m = plant.b.shape[1]
        self.modal = modal
        if modal is None:
            Phi, Gw, Gd = plant.system.discretise(h)
            T = np.zeros((N + n, N + m))  # (x, f) = T (x, u), f = b u
            T[:N, :N] = np.eye(N)
            T[N:, N:] = plant.b
            self.F = Phi[:N] @ T  # x_{k+1} = F (x_k, u_k)
            self.Gw = T.T @ Gw @ T
            self.Gd = T.T @ Gd @ T
        else:
            r = modal.T.shape[1]
            Ay = np.zeros((r + m, r + m))
            Ay[:r, :r] = modal.Lam
            Ay[:r, r:] = modal.B_xi
            Qd = np.zeros((r + m, r + m))
            Qd[:r, :r] = modal.D_xi
            Qw = np.zeros((r + m, r + m))  # input power xi^T P u
            Qw[:r, r:] = 0.5 * modal.P
            Qw[r:, :r] = 0.5 * modal.P.T
            Phi, self.Gd = van_loan_integral(Ay, Qd, h)
            _, self.Gw = van_loan_integral(Ay, Qw, h)
            self.F = Phi[:r]
            # e^{Lam h} is block-diagonal like Lam: its two entries per row, kept exactly so
            idx = np.arange(r)
            self.diag = self.F[idx, idx].copy()
            self.off = np.where(modal.partner != idx, self.F[idx, modal.partner], 0.0)
            self.F[:, :r] = 0.0
            self.F[idx, idx] = self.diag
            self.F[idx, modal.partner] += self.off
            N = r
            self._telescope(modal, h)
        # the work of a held force over a step is int q' . f dt: bilinear in (x_k, f) plus
        # quadratic in f, never quadratic in x_k; the state-state block is round-off
        self.Gw[:N, :N] = 0.0
        self.N = N
        self.m = m
        self.Cy = np.zeros((0, N))
        self.Pk = self.Gk = self.Ck = self.Dk = None
        self.limits = None
        if law is None:
            return
        Cy, Dy = law.plant_output(plant)
        if np.any(Dy):
            raise NonPhysicalError("sampled loop: expected a strictly proper measured output "
                                   "(no feedthrough)", name="feedthrough", expected=0.0,
                                   got=float(np.abs(Dy).max()))
        Ak, Bk, Ck, Dk = law.realisation()
        self.Cy = Cy if modal is None else Cy @ modal.T
        if Ak.size:
            self.Pk, self.Gk = zoh(Ak, Bk, h)
            self.Ck = Ck
        self.Dk = Dk
        self.limits = getattr(law, "limits", None)

    def _telescope(self, modal: ModalForm, h: float) -> None:
        """The state-state block of the dissipation books as a difference of endpoint forms:
        with S solving the Stein equation Phi^T S Phi - S + G_xx = 0 (Phi = e^{Lam h},
        scipy.linalg.solve_discrete_lyapunov; every kept pole damped, |e^{lambda h}| < 1),
        x_k^T G_xx x_k = x_k^T S x_k - x_{k+1}^T S x_{k+1} + 2 x_k^T Phi^T S Gam u_k
        + u_k^T Gam^T S Gam u_k (x_{k+1} = Phi x_k + Gam u_k), so the sum over the steps is
        x_0^T S x_0 - x_K^T S x_K plus terms linear in x_k: O(N) per step, the quadratic
        forms only at the recorded steps, the same books exactly. An undamped kept pole
        (the Stein equation singular) keeps the per-step form (``xx_books``)."""
        r = self.F.shape[0]
        Px, Gam = self.F[:, :r], self.F[:, r:]
        Gxx = self.Gd[:r, :r]
        self.S = np.zeros((r, r))
        self.xx_books = True
        if not np.any(modal.D_xi):
            self.Gd[:r, :r] = 0.0
            self.xx_books = False
            return
        if float(np.max(np.exp(modal.lam.real * h))) >= 1.0 - 1e-12:
            return
        S = scipy.linalg.solve_discrete_lyapunov(Px.T, Gxx)
        S = 0.5 * (S + S.T)
        G = self.Gd.copy()
        G[:r, :r] = 0.0
        G[:r, r:] += Px.T @ S @ Gam
        G[r:, :r] = G[:r, r:].T
        G[r:, r:] += Gam.T @ S @ Gam
        self.Gd, self.S, self.xx_books = G, S, False

    def transition(self) -> FloatArray:
        """Transition matrix of the unsaturated sampled loop on (x, xk)."""
        N = self.N
        Fx, Fu = self.F[:, :N], self.F[:, N:]
        if self.Dk is None:
            return Fx
        top = Fx + Fu @ self.Dk @ self.Cy
        if self.Pk is None:
            return top
        return np.block([[top, Fu @ self.Ck], [self.Gk @ self.Cy, self.Pk]])


def sampled_loop_matrix(plant: SmartBeamPlant, law: Any | None, dt: float,
                        modal: ModalForm | None = None) -> FloatArray:
    """Transition matrix of the loop sampled at dt [s] (plant and law held over each period,
    the measurement taken at the period's start), state (x, xk), or (xi, xk) on the
    coordinates of ``modal`` (a :class:`ModalForm`); its spectral radius < 1 iff the sampled
    loop is stable (saturation aside)."""
    return _LoopMaps(plant, law, check_positive("dt", dt), modal).transition()


def simulate_loop(plant: SmartBeamPlant, law: Any | None, x0: ArrayLike, dt: float,
                  duration: float, output_every: int = 1, backend: str = "numba",
                  form: str = "modal", modal: ModalForm | None = None) -> LoopRun:
    """Sampled closed loop of ``plant`` under ``law`` (None: open loop, V = 0) from the
    mechanical state x0 (N,), step (= control period) dt [s], over ``duration`` [s] (a whole
    number of steps, rounded); states recorded every ``output_every`` steps (module
    docstring). The law's command is saturated at its ``limits`` [V] when it has them.

    ``form`` "modal" (default) steps the real modal coordinates xi of :func:`modal_form`
    (``modal``, default ``modal_form(plant)``: every mode of a bare beam, the retained modes
    and relaxation states of a layered one), starting from the projection of x0 and
    recording x = T xi; "dense" steps the mechanical states x themselves (the reference).
    ``backend`` "numba" runs the step loop compiled (:mod:`flexdyn.control.smart_kernels`),
    "numpy" the reference loop."""
    h = check_positive("dt", dt)
    steps = max(1, int(round(check_positive("duration", duration) / h)))
    every = max(1, int(output_every))
    if backend not in ("numba", "numpy"):
        raise NonPhysicalError(f"backend: expected 'numba' or 'numpy', got {backend!r}",
                               name="backend", expected="'numba' | 'numpy'", got=backend)
    if form not in ("modal", "dense"):
        raise NonPhysicalError(f"form: expected 'modal' or 'dense', got {form!r}",
                               name="form", expected="'modal' | 'dense'", got=form)
    x = np.array(x0, dtype=float).reshape(-1)
    if x.shape != (plant.N,):
        raise ShapeError(f"x0: expected shape ({plant.N},), got {x.shape}", name="x0",
                         expected=(plant.N,), got=x.shape)
    if form == "modal":
        modal = modal_form(plant) if modal is None else modal
        x = modal.project(x)
    else:
        modal = None
    maps = _LoopMaps(plant, law, h, modal)
    N = maps.N
    m = maps.m
    nk = 0 if maps.Pk is None else maps.Pk.shape[0]
    ny = maps.Cy.shape[0]
    Z = np.zeros((nk + m, nk + ny))  # (xk', u) = Z (xk, y)
    if maps.Dk is not None:
        Z[nk:, nk:] = maps.Dk
        if nk:
            Z[:nk, :nk], Z[:nk, nk:], Z[nk:, :nk] = maps.Pk, maps.Gk, maps.Ck
    lim = np.full(m, np.inf) if maps.limits is None else np.asarray(maps.limits, dtype=float)
    n_rec = steps // every + 1
    X = np.empty((n_rec, N))
    W = np.zeros((n_rec, 2))
    U = np.zeros((steps, m))
    xk = np.zeros(nk)
    Cy = np.ascontiguousarray(maps.Cy)
    S = maps.S if modal is not None else np.zeros((N, N))
    if backend == "numba" and modal is not None:
        peak = float(modal_loop_run(maps.diag, maps.off, modal.partner,
                                    np.ascontiguousarray(maps.F[:, N:]), maps.Gw, maps.Gd, S,
                                    maps.xx_books, Cy, Z, lim, x, xk, every, X, W, U))
    elif backend == "numba":
        peak = float(sampled_loop_run(np.ascontiguousarray(maps.F), maps.Gw, maps.Gd, Cy, Z,
                                      lim, x, xk, every, X, W, U))
    else:
        F, Gw, Gd = maps.F, maps.Gw, maps.Gd
        z = np.zeros(N + m)
        X[0] = x
        s0 = float(x @ S @ x)
        w_in = w_d = 0.0
        r = 0
        for k in range(steps):
            s = np.concatenate([xk, Cy @ x])
            out = Z @ s
            xk = out[:nk]
            u = np.minimum(np.maximum(out[nk:], -lim), lim)
            z[:N] = x
            z[N:] = u
            U[k] = u
            w_in += z @ Gw @ z
            w_d += z @ Gd @ z
            x = F @ z
            if (k + 1) % every == 0:
                r += 1
                X[r] = x
                W[r] = w_in, w_d + s0 - float(x @ S @ x)
        peak = float(np.max(np.abs(U))) if U.size else 0.0
    Urec = np.vstack([U[::every][:n_rec], U[-1:]])[:n_rec]
    t = h * every * np.arange(n_rec)
    if modal is not None:
        # the energies as quadratic forms on xi (r, r): x^T E x / 2 on x = T xi
        n = plant.n
        Tv = modal.T[n:2 * n]
        K_xi = Tv.T @ plant.M @ Tv
        kinetic = 0.5 * np.sum((X @ K_xi) * X, axis=1)
        potential = 0.5 * np.sum((X @ (modal.E_xi - K_xi)) * X, axis=1)
        tip = X @ (plant.tip_row @ modal.T[:n])
        X = X @ modal.T.T
    else:
        ch = plant.system.channels(np.hstack([X, np.zeros((n_rec, 2))]))
        kinetic, potential = ch["kinetic_energy"], ch["potential_energy"]
        tip = X[:, : plant.n] @ plant.tip_row
    ebr = energy_balance_rel(kinetic, potential, W[:, 0], W[:, 1])
    return LoopRun(t=t, x=X, tip=tip, voltage=Urec, kinetic=kinetic, potential=potential,
                   work_in=W[:, 0], work_diss=W[:, 1], energy_balance_rel=ebr,
                   voltage_peak=peak)
