"""Viscoelastic damping layers on finite-element beams: free and constrained layers, loss factors
from complex eigenvalues and modal strain energy, closed-form references, modal reduction and
time-domain systems with their energy books.

Geometry (written for x-y bending; on a frame beam a layer in plane 'w' is the same with
(w, z, theta = -theta_y) for (v, y, theta_z); twist is not stiffened by a layer). With x the
axis and y the transverse direction of v: a rectangular base of
thickness h1 [m] (mid-plane y = 0, axial displacement u and deflection v of the FEM nodes) and,
over a segment [x1, x2] whose ends are mesh nodes, on the face ``top`` (+y, s = +1) or
``bottom`` (-y, s = -1):

- a free (unconstrained) layer of thickness h2, width b, Young's modulus E2* (a
  :mod:`~flexdyn.beam.viscoelastic` model), density rho2, mid-plane at y2 = s (h1 + h2) / 2.
  Plane sections stay plane across base and layer (perfect bond, Euler-Bernoulli): the layer
  strain is u' - y v''. Its energy (1/2) int E2 b [h2 (u' - y2 v'')^2 + h2^3 v''^2 / 12] dx
  couples extension and bending; with the base's EA this is the composite section of Oberst
  (condensing u' at zero axial force gives EI = D - B^2 / A, the neutral-axis shift), and it is
  linear in E2.
- a constrained layer: a viscoelastic core (thickness h2, shear modulus G2*, density rho2) and
  an elastic constraining layer (h3, E3, rho3, axial displacement u3 of its mid-plane, a dof of
  its own at the covered nodes). Three-layer assumptions of Mead & Markus (1969) and Rao
  (1978): one deflection v for all layers, base and constraining layer Euler-Bernoulli about
  their own mid-planes, the core carries shear only, with strain
  gamma = (s (u3 - u) + d v') / h2, d = h2 + (h1 + h3) / 2; energy
  (1/2) int [G2 b h2 gamma^2 + E3 b h3 u3'^2 + E3 b h3^3 v''^2 / 12] dx (the core's extension
  and bending are neglected), linear in G2.

Element (own to this module, on top of the base's :func:`~flexdyn.beam.fem.planar_element`
matrices assembled by :class:`~flexdyn.beam.fem.FEMBeam`): cubic Hermite v (the base's), u
linear plus a quadratic bubble 4 xi (1 - xi) per covered element, u3 linear plus a bubble, so
u' and gamma can follow v'' and v' exactly (no shear or membrane locking); 4-point Gauss
quadrature (exact for every integrand here). Inertia: transverse rho A of all layers, axial
inertia of base, free layer and constraining layer at their u; rotary inertia and the core's
in-plane inertia neglected (Euler-Bernoulli).

Every model is affine in the viscoelastic moduli: K(omega) = K0 + sum_j mu_j(omega) K_j, with
K0 the elastic part, K_j the stiffness of layer j per unit modulus and mu_j its complex modulus.

- Complex-eigenvalue loss factor of mode k (Johnson & Kienholz 1982; Nashif, Jones &
  Henderson 1985, ch. 6): K(omega_k) phi = lambda M phi, omega_k = sqrt(Re lambda) iterated
  until it equals the frequency at which the moduli are taken, eta_k = Im lambda / Re lambda;
  the mode is followed by MAC from the real mode it starts from.
- Modal strain energy (Johnson & Kienholz 1982): real modes of Re K(omega_k),
  eta_k = phi^T Im K phi / phi^T Re K phi, frequency iterated the same way.
- Time domain (:class:`ViscoelasticSystem`): Zener terms get an internal displacement field
  z_j per layer (the anelastic displacement field of Lesieutre & Bianchini 1995),
  M q'' + (K0 + sum E0_j K_j) q + sum E1_j K_j (q - z_j) + sum c_j K_j q' = f,
  z_j' = (q - z_j) / tau_j; stored energy q'^T M q' / 2 + q^T K_s q / 2
  + sum E1_j (q - z_j)^T K_j (q - z_j) / 2, dissipated power
  sum (E1_j / tau_j) (q - z_j)^T K_j (q - z_j) + sum c_j q'^T K_j q' (Kelvin-Voigt: c = E tau).

Use (a runner's view)::

    lb = LayeredBeam(FEMBeam(props, 20, bc="clamped-free"), [ConstrainedLayer(...)])
    res = lb.loss_factors(3)        # frequencies_hz, loss_factors, damping_ratios, mse_...
    red = lb.reduce(4)              # modes + Ritz vectors; red.row(lb.dof_row(-1, "v"))
    sysm = red.time_domain(force=f, damping=C, output_rows={"tip": row})
    result = sysm.simulate(sysm.initial_state(q0), dt, duration)   # or integrate(sysm, ...)

Speed (bench/bench_layers.py, bench/results/layers.json): with exact stepping
(:meth:`ViscoelasticSystem.simulate`) a Zener layer reduced to n bending modes carries 2n
coordinates (the modes and their Ritz vectors) and one internal field, 6n + 2 states against
the bare beam's 2n + 2; measured 2-8x the bare beam's cost per simulated second at n = 2..6,
a few ms per simulated second either way. Explicit RK4 is limited by the core's stiff Ritz
modes (steps 10-40x shorter).

Closed forms: :func:`oberst_free_layer` (Oberst & Frankenfeld 1952), :func:`ross_kerwin_ungar`
and :func:`rku_simply_supported` (Ross, Kerwin & Ungar 1959).

References: Oberst, H. & Frankenfeld, K., "Ueber die Daempfung der Biegeschwingungen duenner
Bleche durch fest haftende Belaege", Acustica 2, 1952; Ross, D., Ungar, E. E. & Kerwin, E. M.,
"Damping of plate flexural vibrations by means of viscoelastic laminae", in *Structural
Damping*, ASME, 1959; Mead, D. J. & Markus, S., "The forced vibration of a three-layer, damped
sandwich beam with arbitrary boundary conditions", J. Sound Vib. 10(2), 1969; Rao, D. K.,
"Frequency and loss factors of sandwich beams under various boundary conditions", J. Mech.
Eng. Sci. 20(5), 1978; Johnson, C. D. & Kienholz, D. A., "Finite element prediction of damping
in structures with constrained viscoelastic layers", AIAA J. 20(9), 1982; Nashif, A. D., Jones,
D. I. G. & Henderson, J. P., *Vibration Damping*, Wiley, 1985; Lesieutre, G. A. & Bianchini, E.,
"Time domain modeling of linear viscoelasticity using anelastic displacement fields", J. Vib.
Acoust. 117, 1995. SI units: m, kg, Pa, s; frequencies in Hz where named ``_hz``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam._layers_kernels import lti_books_run
from flexdyn.beam.fem import RIGID_THRESHOLD, FEMBeam, hermite
from flexdyn.beam.fem_basis import CraigBamptonBasis, FEMBasis
from flexdyn.beam.section import Material
from flexdyn.beam.viscoelastic import ComplexModulus, KelvinVoigt, TimeDomainForm, Zener
from flexdyn.errors import (
    LayerPlacementError,
    NonPhysicalError,
    ShapeError,
    UnsupportedBasisError,
    check_positive,
)
from flexdyn.sim.result import SimulationResult

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
ViscoelasticModel = ComplexModulus | KelvinVoigt | Zener
FACES = {"top": 1.0, "bottom": -1.0}

_G_XI, _G_W = np.polynomial.legendre.leggauss(4)
_G_XI = 0.5 * (_G_XI + 1.0)
_G_W = 0.5 * _G_W


def _check_model(name: str, model: object) -> None:
    if not isinstance(model, ComplexModulus | KelvinVoigt | Zener):
        raise NonPhysicalError(f"{name}: expected a ComplexModulus, KelvinVoigt or Zener model, "
                               f"got {type(model).__name__}", name=name,
                               expected="ComplexModulus | KelvinVoigt | Zener",
                               got=type(model).__name__)


def _check_face(face: str) -> None:
    if face not in FACES:
        raise NonPhysicalError(f"face: expected 'top' or 'bottom', got {face!r}", name="face",
                               expected=tuple(FACES), got=face)


def _check_plane(plane: str) -> None:
    if plane not in ("v", "w"):
        raise NonPhysicalError(f"plane: expected 'v' or 'w', got {plane!r}", name="plane",
                               expected="'v' | 'w'", got=plane)


def _check_span(x1: float, x2: float) -> None:
    for name, v in (("x1", x1), ("x2", x2)):
        if not math.isfinite(float(v)):
            raise LayerPlacementError(f"{name}: expected a finite position [m], got {v!r}",
                                      name=name, expected="finite", got=v)
    if not x2 > x1:
        raise LayerPlacementError(f"x2: expected x2 > x1 = {x1}, got {x2}", name="x2",
                                  expected=f"> {x1}", got=x2)


@dataclass(frozen=True)
class FreeLayer:
    """Free (unconstrained) viscoelastic layer over [x1, x2] [m] on one face of the base.

    ``thickness`` h2 [m], ``width`` b [m], ``material`` the Young's modulus model E2*,
    ``density`` rho2 [kg/m^3], ``face`` 'top' or 'bottom' of the bending ``plane``: 'v' (x-y
    bending, faces +y / -y) or, on a frame beam, 'w' (x-z bending, faces +z / -z).
    """

    x1: float
    x2: float
    thickness: float
    width: float
    material: ViscoelasticModel
    density: float
    face: str = "top"
    plane: str = "v"

    def __post_init__(self) -> None:
        _check_span(self.x1, self.x2)
        check_positive("thickness", self.thickness)
        check_positive("width", self.width)
        check_positive("density", self.density)
        _check_model("material", self.material)
        _check_face(self.face)
        _check_plane(self.plane)


@dataclass(frozen=True)
class ConstrainedLayer:
    """Constrained layer over [x1, x2] [m]: viscoelastic core + elastic constraining layer.

    ``width`` b [m] (core and constraining layer); ``core_thickness`` h2 [m],
    ``core_material`` the shear modulus model G2*, ``core_density`` rho2 [kg/m^3];
    ``constraining_thickness`` h3 [m], ``constraining`` its :class:`Material` (E3, rho3);
    ``face`` 'top' or 'bottom' of the bending ``plane`` ('v': +y / -y; 'w', frame beams:
    +z / -z). The constraining layer's ends are free (it is not held by the beam's supports).
    """

    x1: float
    x2: float
    width: float
    core_thickness: float
    core_material: ViscoelasticModel
    core_density: float
    constraining_thickness: float
    constraining: Material
    face: str = "top"
    plane: str = "v"

    def __post_init__(self) -> None:
        _check_span(self.x1, self.x2)
        check_positive("width", self.width)
        check_positive("core_thickness", self.core_thickness)
        check_positive("core_density", self.core_density)
        check_positive("constraining_thickness", self.constraining_thickness)
        _check_model("core_material", self.core_material)
        if not isinstance(self.constraining, Material):
            raise NonPhysicalError(f"constraining: expected a Material, got "
                                   f"{type(self.constraining).__name__}", name="constraining",
                                   expected="Material", got=type(self.constraining).__name__)
        _check_face(self.face)
        _check_plane(self.plane)


Layer = FreeLayer | ConstrainedLayer


# --------------------------------------------------------------------------------------------
# Closed-form references
# --------------------------------------------------------------------------------------------
def oberst_free_layer(E1: float, h1: float, E2: float, h2: float,
                      eta2: float) -> tuple[float, float]:
    """Oberst's full formula for a base (E1, h1) fully covered by a free layer (E2, h2, loss
    factor eta2), both of one width (Oberst & Frankenfeld 1952; Nashif, Jones & Henderson
    1985, sec. 6.2), neutral-axis shift included. With e = E2 / E1, h = h2 / h1:

        EI_c / EI_1 = 1 + e h^3 + 3 (1 + h)^2 e h / (1 + e h),
        eta / eta2 = e h (3 + 6 h + 4 h^2 + 2 e h^3 + e^2 h^4)
                     / ((1 + e h) (1 + 4 e h + 6 e h^2 + 4 e h^3 + e^2 h^4)),

    first order in eta2. Returns (EI_c / EI_1 [storage], eta).
    """
    e = check_positive("E2", E2) / check_positive("E1", E1)
    h = check_positive("h2", h2) / check_positive("h1", h1)
    eh = e * h
    den = 1.0 + 4 * eh + 6 * eh * h + 4 * eh * h**2 + eh**2 * h**2
    ratio = 1.0 + eh * h**2 + 3.0 * (1.0 + h) ** 2 * eh / (1.0 + eh)
    eta = eta2 * eh * (3 + 6 * h + 4 * h**2 + 2 * eh * h**2 + eh**2 * h**2) / ((1 + eh) * den)
    return float(ratio), float(eta)


def ross_kerwin_ungar(h1: float, E1: float, h2: float, G2: complex, h3: float, E3: float,
                      wavenumber: float, E2: complex = 0.0) -> complex:
    """Complex flexural rigidity per unit width B* [N m] of a three-layer beam (base 1, core 2,
    constraining layer 3) bending at ``wavenumber`` p [1/m] (Ross, Kerwin & Ungar 1959; Nashif,
    Jones & Henderson 1985, sec. 6.3). With h21 = (h1 + h2) / 2, h31 = (h1 + h3) / 2 + h2 and
    the shear parameter g = G2* / (E3 h3 h2 p^2):

        D = [E2 h2 (h21 - h31/2) + g (E2 h2 h21 + E3 h3 h31)]
            / [E1 h1 + E2 h2 / 2 + g (E1 h1 + E2 h2 + E3 h3)],
        B = E1 h1^3/12 + E2 h2^3/12 + E3 h3^3/12 - (E2 h2^2/12) (h31 - D)/(1 + g)
            + E1 h1 D^2 + E2 h2 (h21 - D)^2 + E3 h3 (h31 - D)^2
            - [E2 h2 (h21 - D)/2 + E3 h3 (h31 - D)] (h31 - D)/(1 + g).

    The loss factor is Im B / Re B. ``E2`` the core's Young's modulus (0: shear-only core, the
    assumption of :class:`ConstrainedLayer`). Moduli may be complex [Pa]; thicknesses [m].
    """
    for name, v in (("h1", h1), ("E1", E1), ("h2", h2), ("h3", h3), ("E3", E3),
                    ("wavenumber", wavenumber)):
        check_positive(name, v)
    if not abs(G2) > 0.0:
        raise NonPhysicalError(f"G2: expected a non-zero core modulus, got {G2!r}", name="G2",
                               expected="!= 0", got=G2)
    g = G2 / (E3 * h3 * h2 * wavenumber**2)
    h21 = 0.5 * (h1 + h2)
    h31 = 0.5 * (h1 + h3) + h2
    D = ((E2 * h2 * (h21 - 0.5 * h31) + g * (E2 * h2 * h21 + E3 * h3 * h31))
         / (E1 * h1 + 0.5 * E2 * h2 + g * (E1 * h1 + E2 * h2 + E3 * h3)))
    c = (h31 - D) / (1.0 + g)
    B = (E1 * h1**3 / 12 + E2 * h2**3 / 12 + E3 * h3**3 / 12 - E2 * h2**2 / 12 * c
         + E1 * h1 * D**2 + E2 * h2 * (h21 - D) ** 2 + E3 * h3 * (h31 - D) ** 2
         - (0.5 * E2 * h2 * (h21 - D) + E3 * h3 * (h31 - D)) * c)
    return complex(B)


def rku_simply_supported(length: float, width: float, h1: float, material1: Material,
                         layer: ConstrainedLayer, n_modes: int, tol: float = 1e-12,
                         max_iter: int = 100) -> tuple[FloatArray, FloatArray]:
    """Frequencies [Hz] and loss factors of modes 1..n of a simply supported beam fully covered
    by ``layer``, from :func:`ross_kerwin_ungar` at p_k = k pi / L (the sandwich's exact modes
    are sin(p_k x) when the layers' ends are free axially): lambda_k = b B*(G2(omega_k)) p_k^4
    / rhoA, omega_k = sqrt(Re lambda_k) iterated to a fixed point, eta_k = Im B* / Re B*.
    rhoA sums base, core and constraining layer; the core is shear-only (E2 = 0). Base of
    width ``width`` and thickness h1 of ``material1``."""
    L = check_positive("length", length)
    b = check_positive("width", width)
    rhoA = b * (material1.rho * h1 + layer.core_density * layer.core_thickness
                + layer.constraining.rho * layer.constraining_thickness)
    freqs, etas = [], []
    for k in range(1, int(n_modes) + 1):
        p = k * math.pi / L
        omega = 0.0
        for _ in range(max_iter):
            G2 = complex(layer.core_material.modulus(omega))
            B = ross_kerwin_ungar(h1, material1.E, layer.core_thickness, G2,
                                  layer.constraining_thickness, layer.constraining.E, p)
            w_new = math.sqrt(b * B.real * p**4 / rhoA)
            done = abs(w_new - omega) <= tol * w_new
            omega = w_new
            if done:
                break
        freqs.append(omega / (2 * math.pi))
        etas.append(B.imag / B.real)
    return np.asarray(freqs), np.asarray(etas)


# --------------------------------------------------------------------------------------------
# Affine viscoelastic model: K(omega) = K0 + sum mu_j(omega) K_j
# --------------------------------------------------------------------------------------------
@dataclass
class ModalLossFactors:
    """Loss factors of the lowest bending modes (ascending by the iterated frequency).

    Attributes
    ----------
    frequencies_hz: (n,) sqrt(Re lambda) / 2 pi, complex-eigenvalue method.
    loss_factors: (n,) Im lambda / Re lambda at the moduli of that frequency.
    eigenvalues: (n,) complex lambda [rad^2/s^2].
    modes: (n_coords, n) complex mode shapes (model coordinates, M-normalised, phi^T M phi = 1).
    mse_frequencies_hz, mse_loss_factors: (n,) the modal-strain-energy method.
    real_modes: (n_coords, n) the real modes of the MSE method (M-normalised).
    iterations: (n,) fixed-point iterations of the complex method.
    """

    frequencies_hz: FloatArray
    loss_factors: FloatArray
    eigenvalues: ComplexArray
    modes: ComplexArray
    mse_frequencies_hz: FloatArray
    mse_loss_factors: FloatArray
    real_modes: FloatArray
    iterations: NDArray[np.int_]

    @property
    def damping_ratios(self) -> FloatArray:
        """zeta of the free decay e^{s t}, s^2 = -lambda (a hysteretic mode read as viscous):
        zeta = Im sqrt(lambda) / |sqrt(lambda)|; ~ eta / 2 for small eta."""
        r = np.sqrt(self.eigenvalues.astype(complex))
        return np.abs(r.imag) / np.abs(r)


def _mac(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """MAC |a^H b|^2 / (|a|^2 |b|^2) of vector a (n,) against the columns of b (n, m)."""
    a = np.asarray(a)
    b = np.asarray(b)
    num = np.abs(np.conj(a) @ b) ** 2
    return num / (np.vdot(a, a).real * np.einsum("ij,ij->j", np.conj(b), b).real)


class AffineViscoelasticModel:
    """M q'' + K(omega) q = f with K(omega) = K0 + sum_j mu_j(omega) K_j (module docstring).

    Parameters
    ----------
    M, K0: (n, n) real symmetric mass and elastic stiffness of the model coordinates q.
    terms: list of (viscoelastic model mu_j, K_j (n, n) stiffness per unit modulus [1/m^2 ...]).
    transverse_mass: (n, n) the part of M that is transverse (v) motion: a mode is a bending
        mode when its share q^T M_T q / q^T M q exceeds 1/2.
    stiffness_scale: EI / (rhoA L^4) [1/s^2]: omega^2 below RIGID_THRESHOLD times it is rigid.
    """

    def __init__(self, M: FloatArray, K0: FloatArray,
                 terms: Sequence[tuple[ViscoelasticModel, FloatArray]],
                 transverse_mass: FloatArray, stiffness_scale: float) -> None:
        self.M = np.asarray(M, dtype=float)
        self.K0 = np.asarray(K0, dtype=float)
        self.terms = [(mat, np.asarray(K, dtype=float)) for mat, K in terms]
        self.transverse_mass = np.asarray(transverse_mass, dtype=float)
        self.stiffness_scale = float(stiffness_scale)
        self.n = self.M.shape[0]

    # --- stiffness --------------------------------------------------------------------------
    def stiffness(self, omega: float) -> ComplexArray:
        """K(omega) = K0 + sum mu_j(omega) K_j, complex (n, n); omega [rad/s]."""
        K = self.K0.astype(complex)
        for mat, Kj in self.terms:
            K = K + complex(mat.modulus(omega)) * Kj
        return K

    # --- eigen solutions --------------------------------------------------------------------
    def _bending(self, V: ArrayLike) -> NDArray[np.bool_]:
        V = np.asarray(V)
        t = np.einsum("ij,ik,kj->j", np.conj(V), self.transverse_mass, V).real
        m = np.einsum("ij,ik,kj->j", np.conj(V), self.M, V).real
        return t > 0.5 * m

    def _real_modes(self, K: FloatArray, m: int) -> tuple[FloatArray, FloatArray]:
        """Lowest m eigenpairs of K phi = omega^2 M phi (omega^2 ascending, M-normalised)."""
        m = min(m, self.n)
        lam, V = scipy.linalg.eigh(K, self.M, subset_by_index=[0, m - 1])
        return lam, V

    def _near(self, K: ComplexArray | FloatArray, sigma: float, k: int
              ) -> tuple[ComplexArray, ComplexArray]:
        """k eigenpairs of K phi = lambda M phi nearest sigma (shift-invert Arnoldi, ARPACK
        through scipy; dense eig for small models)."""
        n = self.n
        if n <= 60:
            lam, V = scipy.linalg.eig(K, self.M)
            return lam, V
        lu = scipy.linalg.lu_factor(K - sigma * self.M)
        Mm = self.M
        op = scipy.sparse.linalg.LinearOperator(
            (n, n), matvec=lambda x: scipy.linalg.lu_solve(lu, Mm @ x), dtype=complex)
        try:
            mu, V = scipy.sparse.linalg.eigs(op, k=min(k, n - 2), which="LM",
                                             v0=np.ones(n, dtype=complex))
        except scipy.sparse.linalg.ArpackNoConvergence:  # rare: the dense solution instead
            lam, V = scipy.linalg.eig(K, self.M)
            return lam, V
        return sigma + 1.0 / mu, V

    def loss_factors(self, n_modes: int = 3, tol: float = 1e-10,
                     max_iter: int = 60) -> ModalLossFactors:
        """Complex-eigenvalue and modal-strain-energy loss factors of the lowest ``n_modes``
        bending modes (module docstring); frequency fixed points to relative ``tol``."""
        if isinstance(n_modes, bool) or int(n_modes) != n_modes or n_modes < 1:
            raise ShapeError(f"n_modes: expected an integer >= 1, got {n_modes!r}",
                             name="n_modes", expected=">= 1", got=n_modes)
        n_modes = int(n_modes)
        floor = RIGID_THRESHOLD * self.stiffness_scale
        m = min(self.n, 3 * n_modes + 8)
        lam0, V0 = self._real_modes(self.stiffness(0.0).real, m)
        keep = (lam0 > floor) & self._bending(V0)
        if keep.sum() < n_modes:
            raise ShapeError(f"n_modes: the model gives {int(keep.sum())} bending modes among "
                             f"its lowest {m}, expected {n_modes}", name="n_modes",
                             expected=f"<= {int(keep.sum())}", got=n_modes)
        starts = [(lam0[i], V0[:, i]) for i in np.flatnonzero(keep)[:n_modes]]
        out = {key: [] for key in ("f", "eta", "lam", "phi", "fm", "etam", "phim", "it")}
        for lam_s, phi_s in starts:
            # modal strain energy: real modes of Re K(omega), omega iterated
            omega, phi = math.sqrt(lam_s), phi_s
            for _ in range(max_iter):
                K = self.stiffness(omega)
                lam, V = self._real_modes(K.real, m)
                j = int(np.argmax(_mac(phi, V)))
                w_new, phi = math.sqrt(max(lam[j], 0.0)), V[:, j]
                done = abs(w_new - omega) <= tol * w_new
                omega = w_new
                if done:
                    break
            K = self.stiffness(omega)
            out["fm"].append(omega / (2 * math.pi))
            out["etam"].append(float(phi @ K.imag @ phi / (phi @ K.real @ phi)))
            out["phim"].append(phi)
            # complex eigenvalue, moduli at sqrt(Re lambda), followed by MAC
            vec: ComplexArray = phi.astype(complex)
            it = 0
            for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
                K = self.stiffness(omega)
                lam_c, V = self._near(K, omega**2, 6)
                j = int(np.argmax(_mac(vec, V)))
                lam_j, vec = complex(lam_c[j]), V[:, j]
                w_new = math.sqrt(max(lam_j.real, 0.0))
                done = abs(w_new - omega) <= tol * w_new
                omega = w_new
                if done:
                    break
            vec = vec / np.sqrt(vec @ self.M @ vec)
            out["f"].append(omega / (2 * math.pi))
            out["eta"].append(lam_j.imag / lam_j.real)
            out["lam"].append(lam_j)
            out["phi"].append(vec)
            out["it"].append(it)
        order = np.argsort(out["f"])
        return ModalLossFactors(
            frequencies_hz=np.asarray(out["f"])[order],
            loss_factors=np.asarray(out["eta"])[order],
            eigenvalues=np.asarray(out["lam"])[order],
            modes=np.asarray(out["phi"]).T[:, order],
            mse_frequencies_hz=np.asarray(out["fm"])[order],
            mse_loss_factors=np.asarray(out["etam"])[order],
            real_modes=np.asarray(out["phim"]).T[:, order],
            iterations=np.asarray(out["it"])[order])

    # --- reduction and time domain ----------------------------------------------------------
    def reduce(self, n_modes: int, omega_ref: float | None = None,
               enrich: bool = True) -> ReducedViscoelasticModel:
        """Galerkin reduction on the lowest ``n_modes`` bending modes phi_k of
        Re K(omega_ref) phi = omega^2 M phi; rigid and non-bending modes are left out.
        ``enrich`` adds the Ritz vectors (Re K + s M)^-1 K_j phi_k (s = ``stiffness_scale``),
        the static response to each layer's forces in those modes, which carries the core
        shear the real modes miss; the basis is then re-orthogonalised (Rayleigh-Ritz: the
        columns are M-normalised real modes of the subspace, ascending). ``omega_ref`` [rad/s]
        default: the first bending mode's modal-strain-energy frequency. The internal
        displacement fields of the time domain live in the same basis."""
        if isinstance(n_modes, bool) or int(n_modes) != n_modes or n_modes < 1:
            raise ShapeError(f"n_modes: expected an integer >= 1, got {n_modes!r}",
                             name="n_modes", expected=">= 1", got=n_modes)
        if omega_ref is None:
            omega_ref = 2 * math.pi * float(self.loss_factors(1).mse_frequencies_hz[0])
        m = min(self.n, 3 * int(n_modes) + 8)
        lam, V = self._real_modes(self.stiffness(float(omega_ref)).real, m)
        keep = np.flatnonzero((lam > RIGID_THRESHOLD * self.stiffness_scale)
                              & self._bending(V))[: int(n_modes)]
        if len(keep) < n_modes:
            raise ShapeError(f"n_modes: the model gives {len(keep)} bending modes among its "
                             f"lowest {m}, expected {n_modes}", name="n_modes",
                             expected=f"<= {len(keep)}", got=n_modes)
        V = V[:, keep]
        if enrich and self.terms:
            # static responses to the layers' forces of the kept modes: the core's shear field
            # that the real modes of one modulus miss (Ritz vectors)
            Kr = self.stiffness(float(omega_ref)).real + self.stiffness_scale * self.M
            F = np.hstack([K @ V for _, K in self.terms])
            S = np.hstack([V, scipy.linalg.solve(Kr, F, assume_a="sym")])
            U, sv, _ = scipy.linalg.svd(S / np.linalg.norm(S, axis=0), full_matrices=False)
            Q = U[:, sv > 1e-10 * sv[0]]
            _, Y = scipy.linalg.eigh(Q.T @ Kr @ Q, Q.T @ self.M @ Q)
            V = Q @ Y
        return ReducedViscoelasticModel(self, V)

    def time_domain(self, force: Callable[[float, FloatArray], FloatArray] | None = None,
                    output_rows: Mapping[str, ArrayLike] | None = None,
                    damping: ArrayLike | None = None) -> ViscoelasticSystem:
        """:class:`ViscoelasticSystem` of this model (Zener / Kelvin-Voigt terms only; a
        :class:`~flexdyn.beam.viscoelastic.ComplexModulus` raises
        :class:`~flexdyn.errors.NonCausalModelError`); ``damping`` (n, n) extra viscous
        damping on the model coordinates."""
        return ViscoelasticSystem(self.M, self.K0, self.terms, force=force,
                                  output_rows=output_rows, damping=damping)


class ReducedViscoelasticModel(AffineViscoelasticModel):
    """An :class:`AffineViscoelasticModel` projected on real modes: q_parent = ``vectors`` eta.

    ``vectors`` (n_parent, n) M-normalised; ``parent`` the model reduced; ``row(r)`` maps a
    parent output row (n_parent,) to this model's coordinates.
    """

    def __init__(self, parent: AffineViscoelasticModel, vectors: FloatArray) -> None:
        V = np.asarray(vectors, dtype=float)
        self.parent = parent
        self.vectors = V
        super().__init__(V.T @ parent.M @ V, V.T @ parent.K0 @ V,
                         [(mat, V.T @ K @ V) for mat, K in parent.terms],
                         V.T @ parent.transverse_mass @ V, parent.stiffness_scale)

    def row(self, r: ArrayLike) -> FloatArray:
        """Output row of the parent's coordinates (n_parent,) -> (n,)."""
        return np.asarray(r, dtype=float) @ self.vectors


# --------------------------------------------------------------------------------------------
# Layered FEM beam
# --------------------------------------------------------------------------------------------
def _element_rows(le: float) -> dict[str, FloatArray]:
    """Interpolation rows at the 4 Gauss points (4, 10) for the local vector
    (u_a, v_a, theta_a, u_b, v_b, theta_b, c, u3_a, u3_b, c3)."""
    xi = _G_XI
    rows = {k: np.zeros((4, 10)) for k in ("u", "du", "v", "dv", "ddv", "u3", "du3")}
    lin = np.stack([1.0 - xi, xi, 4.0 * xi * (1.0 - xi)], axis=1)
    dlin = np.stack([-np.ones(4), np.ones(4), 4.0 * (1.0 - 2.0 * xi)], axis=1) / le
    rows["u"][:, [0, 3, 6]] = lin
    rows["du"][:, [0, 3, 6]] = dlin
    rows["u3"][:, [7, 8, 9]] = lin
    rows["du3"][:, [7, 8, 9]] = dlin
    for key, d in (("v", 0), ("dv", 1), ("ddv", 2)):
        rows[key][:, [1, 2, 4, 5]] = hermite(xi, le, d)
    return rows


def _gram(a: FloatArray, b: FloatArray, le: float) -> FloatArray:
    """int a^T b dx over the element from Gauss rows a, b (4, m)."""
    return np.einsum("g,gi,gj->ij", _G_W * le, a, b)


@dataclass
class _LayerTerm:
    layer: Layer
    elements: NDArray[np.int_]
    K_unit: FloatArray = field(repr=False)


class LayeredBeam(AffineViscoelasticModel):
    """An FEM beam carrying free and constrained viscoelastic layers (module docstring).

    Parameters
    ----------
    source: a planar or frame :class:`~flexdyn.beam.fem.FEMBeam` (its supports and point
        masses as set up; on a frame beam each layer acts in its bending plane, twist is not
        stiffened) or a FEM basis built on one (:class:`~flexdyn.beam.fem_basis.FEMBasis`,
        :class:`~flexdyn.beam.fem_basis.CraigBamptonBasis`: their beam is used). Other bases
        (assumed modes, stacked) raise :class:`~flexdyn.errors.UnsupportedBasisError`. The
        beam needs EA (the layers couple extension and bending).
    layers: :class:`FreeLayer` / :class:`ConstrainedLayer` objects; their ends must be nodes
        of the beam, inside [0, L]; two layers on the same face must not overlap.
    base_thickness: h1 [m] through the bending plane, a float (plane 'v') or a mapping
        {'v': H, 'w': B}; default sqrt(12 EI / EA) of that plane (a solid rectangular base).

    Model coordinates are the beam's free dofs followed by the layers' own dofs (u bubbles of
    the covered elements, u3 and its bubbles of each constrained layer), in that order;
    ``to_full`` and ``dof_row`` map between them and the beam's nodal dofs.

    Attributes: ``beam``, ``layers``, ``base_thickness``, ``ndof`` (all dofs), ``free`` (model
    coordinate -> dof index), ``M_full``, ``K0_full`` and the per-layer ``layer_terms``.
    """

    def __init__(self, source: FEMBeam | FEMBasis | CraigBamptonBasis,
                 layers: Sequence[Layer],
                 base_thickness: float | Mapping[str, float] | None = None) -> None:
        if isinstance(source, FEMBasis | CraigBamptonBasis):
            beam = source.beam
        elif isinstance(source, FEMBeam):
            beam = source
        else:
            raise UnsupportedBasisError(
                f"layers: expected a planar FEMBeam or a FEM basis (FEMBasis, "
                f"CraigBamptonBasis) built on one, got {type(source).__name__}; constrained and "
                f"free layers need the FEM's nodal dofs", got=type(source).__name__,
                expected="FEMBeam | FEMBasis | CraigBamptonBasis")
        props = beam.props
        if props.EA is None:
            raise NonPhysicalError("EA: layers couple extension and bending; expected the "
                                   "base's axial stiffness, got None", name="EA",
                                   expected="> 0", got=None)
        self.beam = beam
        self.layers = tuple(layers)
        for lay in self.layers:
            if not isinstance(lay, FreeLayer | ConstrainedLayer):
                raise NonPhysicalError(f"layers: expected FreeLayer or ConstrainedLayer, got "
                                       f"{type(lay).__name__}", name="layers",
                                       expected="FreeLayer | ConstrainedLayer",
                                       got=type(lay).__name__)
            if lay.plane == "w" and beam.kind != "frame":
                raise UnsupportedBasisError(
                    "layers: plane 'w' (x-z bending) needs a frame FEMBeam, got kind "
                    f"{beam.kind!r}", got=beam.kind, expected="frame")
        given = ({} if base_thickness is None else dict(base_thickness)
                 if isinstance(base_thickness, Mapping) else {"v": base_thickness})
        planes = ("v",) if beam.kind == "planar" else ("v", "w")
        thick: dict[str, float] = {}
        for pl in planes:
            if pl in given:
                thick[pl] = check_positive(f"base_thickness[{pl!r}]", given[pl])
            elif pl == "v" or props.EIy is not None:
                thick[pl] = math.sqrt(12.0 * props.bending(pl) / props.EA)
        self.base_thickness = thick["v"] if beam.kind == "planar" else thick
        spans = [self._span(lay) for lay in self.layers]
        self._check_overlap(spans)
        nodes = beam.nodes
        le = np.diff(nodes)
        nb = beam.ndof
        covered = sorted({e for a, b in spans for e in range(a, b)})
        bubble = {e: nb + i for i, e in enumerate(covered)}
        n_extra = len(covered)
        u3_dofs: list[tuple[NDArray[np.int_], NDArray[np.int_]]] = []
        for lay, (a, b) in zip(self.layers, spans, strict=True):
            if isinstance(lay, ConstrainedLayer):
                nodal = nb + n_extra + np.arange(b - a + 1)
                bub = nodal[-1] + 1 + np.arange(b - a)
                u3_dofs.append((nodal, bub))
                n_extra += 2 * (b - a) + 1
            else:
                u3_dofs.append((np.zeros(0, int), np.zeros(0, int)))
        ndof = nb + n_extra
        M = np.zeros((ndof, ndof))
        K0 = np.zeros((ndof, ndof))
        M[:nb, :nb] = beam.M
        K0[:nb, :nb] = beam.K

        ndn = beam.ndn
        # local (u, v, theta) of nodes a, b -> nodal dofs; frame 'w': (u, w, theta_y), and
        # theta_y = -w' flips the sign of the rotation rows
        offs = {"v": [beam.dof_names.index(k) for k in ("u", "v", "theta_z")]}
        if beam.kind == "frame":
            offs["w"] = [beam.dof_names.index(k) for k in ("u", "w", "theta_y")]
        sign_w = np.ones(10)
        sign_w[[2, 5]] = -1.0

        def gidx(e: int, lay_i: int | None, plane: str = "v") -> NDArray[np.int_]:
            g = np.full(10, -1)
            o = offs[plane]
            g[:6] = np.r_[ndn * e + np.asarray(o), ndn * (e + 1) + np.asarray(o)]
            g[6] = bubble[e]
            if lay_i is not None and len(u3_dofs[lay_i][0]):
                a = spans[lay_i][0]
                nodal, bub = u3_dofs[lay_i]
                g[7:9] = nodal[e - a: e - a + 2]
                g[9] = bub[e - a]
            return g

        def scatter(A: FloatArray, g: NDArray[np.int_], Ke: FloatArray) -> None:
            use = np.flatnonzero(g >= 0)
            A[np.ix_(g[use], g[use])] += Ke[np.ix_(use, use)]

        sections = getattr(beam, "sections", None)  # per-element sections when the beam has them
        for e in covered:  # base axial bubble (the linear part is the beam's own)
            sec = props if sections is None else sections[e]
            EA1 = props.EA if sec.EA is None else sec.EA
            r = _element_rows(le[e])
            Kb = EA1 * _gram(r["du"], r["du"], le[e])
            Mb = sec.rhoA * _gram(r["u"], r["u"], le[e])
            lin = np.array([0, 3])
            Kb[np.ix_(lin, lin)] = 0.0
            Mb[np.ix_(lin, lin)] = 0.0
            scatter(K0, gidx(e, None), Kb)
            scatter(M, gidx(e, None), Mb)
        self.layer_terms: list[_LayerTerm] = []
        for i, (lay, (a, b)) in enumerate(zip(self.layers, spans, strict=True)):
            s = FACES[lay.face]
            if lay.plane not in thick:
                raise NonPhysicalError("base_thickness: plane 'w' needs EIy or a given "
                                       "thickness, got neither", name="base_thickness",
                                       expected="{'w': B}", got=base_thickness)
            h1 = thick[lay.plane]
            Ku = np.zeros((ndof, ndof))
            for e in range(a, b):
                r = _element_rows(le[e])
                if lay.plane == "w":
                    r = {k: v * sign_w for k, v in r.items()}
                g = gidx(e, i, lay.plane)
                if isinstance(lay, FreeLayer):
                    h2, bw = lay.thickness, lay.width
                    y2 = s * 0.5 * (h1 + h2)
                    ax = r["du"] - y2 * r["ddv"]
                    Ke = bw * (h2 * _gram(ax, ax, le[e])
                               + h2**3 / 12.0 * _gram(r["ddv"], r["ddv"], le[e]))
                    Me = lay.density * bw * h2 * (_gram(r["v"], r["v"], le[e])
                                                  + _gram(r["u"], r["u"], le[e]))
                    scatter(Ku, g, Ke)
                    scatter(M, g, Me)
                else:
                    bw, h2, h3 = lay.width, lay.core_thickness, lay.constraining_thickness
                    E3, rho3 = lay.constraining.E, lay.constraining.rho
                    d = h2 + 0.5 * (h1 + h3)
                    gam = s * (r["u3"] - r["u"]) + d * r["dv"]
                    Ke = bw / h2 * _gram(gam, gam, le[e])
                    Kel = E3 * bw * (h3 * _gram(r["du3"], r["du3"], le[e])
                                     + h3**3 / 12.0 * _gram(r["ddv"], r["ddv"], le[e]))
                    Me = ((rho3 * h3 + lay.core_density * h2) * bw * _gram(r["v"], r["v"], le[e])
                          + rho3 * h3 * bw * _gram(r["u3"], r["u3"], le[e]))
                    scatter(Ku, g, Ke)
                    scatter(K0, g, Kel)
                    scatter(M, g, Me)
            self.layer_terms.append(_LayerTerm(lay, np.arange(a, b), Ku))
        self.ndof = ndof
        self.M_full = M
        self.K0_full = K0
        fixed = np.asarray(beam.fixed, dtype=int)
        mask = np.ones(ndof, dtype=bool)
        mask[fixed] = False
        self.free = np.flatnonzero(mask)
        f = self.free
        trans = np.zeros(ndof, dtype=bool)
        trans[beam.dofs_named(("v", "theta_z") if beam.kind == "planar"
                              else ("v", "w", "theta_y", "theta_z"))] = True
        MT = np.where(trans[:, None] & trans[None, :], M, 0.0)
        scale = props.EI_weak / (props.rhoA * props.length**4)
        super().__init__(M[np.ix_(f, f)], K0[np.ix_(f, f)],
                         [(t.layer.material if isinstance(t.layer, FreeLayer)
                           else t.layer.core_material, t.K_unit[np.ix_(f, f)])
                          for t in self.layer_terms],
                         MT[np.ix_(f, f)], scale)

    def _span(self, lay: Layer) -> tuple[int, int]:
        L = self.beam.length
        tol = 1e-9 * L
        if lay.x1 < -tol or lay.x2 > L + tol:
            raise LayerPlacementError(f"layer: expected a span inside [0, {L}] m, got "
                                      f"[{lay.x1}, {lay.x2}]", name="x1/x2",
                                      expected=f"[0, {L}]", got=(lay.x1, lay.x2))
        idx = []
        for name, x in (("x1", lay.x1), ("x2", lay.x2)):
            k = int(np.argmin(np.abs(self.beam.nodes - x)))
            if abs(self.beam.nodes[k] - x) > tol:
                raise LayerPlacementError(f"{name}: expected a node position of the mesh "
                                          f"(layer edges on nodes), got {x!r}", name=name,
                                          expected="node position", got=x)
            idx.append(k)
        return idx[0], idx[1]

    def _check_overlap(self, spans: list[tuple[int, int]]) -> None:
        for i in range(len(spans)):
            for j in range(i):
                li, lj = self.layers[i], self.layers[j]
                if (li.face == lj.face and li.plane == lj.plane
                        and spans[i][0] < spans[j][1] and spans[j][0] < spans[i][1]):
                    raise LayerPlacementError(
                        f"layers: expected layers on one face not to overlap, got "
                        f"[{lj.x1}, {lj.x2}] and [{li.x1}, {li.x2}] on {li.face!r}",
                        name="layers", expected="disjoint spans per face",
                        got=((lj.x1, lj.x2), (li.x1, li.x2)))

    def to_full(self, q: ArrayLike) -> NDArray:
        """Model coordinates (n, ...) -> all dofs (ndof, ...), held dofs zero."""
        qa = np.asarray(q)
        out = np.zeros((self.ndof,) + qa.shape[1:], dtype=qa.dtype)
        out[self.free] = qa
        return out

    def beam_vector(self, b: ArrayLike) -> FloatArray:
        """A vector on the beam's nodal dofs (beam.ndof,), e.g. a patch's input vector or an
        output row, in model coordinates (n,): the layers' own dofs get zero."""
        a = np.asarray(b, dtype=float)
        if a.shape != (self.beam.ndof,):
            raise ShapeError(f"b: expected shape ({self.beam.ndof},), got {a.shape}", name="b",
                             expected=(self.beam.ndof,), got=a.shape)
        full = np.zeros(self.ndof)
        full[: self.beam.ndof] = a
        return full[self.free]

    def dof_row(self, node: int, name: str) -> FloatArray:
        """Output row (n,) picking the beam's dof ``name`` at ``node`` from the coordinates
        (a held dof gives a zero row)."""
        i = self.beam.dof_index(node, name)
        r = np.zeros(self.ndof)
        r[i] = 1.0
        return r[self.free]


# --------------------------------------------------------------------------------------------
# Time domain
# --------------------------------------------------------------------------------------------
class ViscoelasticSystem:
    """Linear time-domain system of an affine viscoelastic model, for
    :func:`flexdyn.sim.integrators.integrate`.

    State x = (q (n), q' (n), z_1 .. z_m (n each, one per Zener term), W_in, W_diss): see the
    module docstring for the equations. Kelvin-Voigt terms add c K_j q' (no state), as does
    ``damping`` (n, n), an extra symmetric positive semi-definite viscous damping (structural
    damping, or a velocity feedback law such as direct velocity feedback), its power booked in
    W_diss; a
    :class:`~flexdyn.beam.viscoelastic.ComplexModulus` raises
    :class:`~flexdyn.errors.NonCausalModelError`. ``force(t, x) -> (n,)`` generalised force on q
    (default none); W_in' = q' . f. Outputs: ``q``, ``kinetic_energy``, ``potential_energy``
    (elastic plus the Maxwell arms' stored energy), ``work_in``, ``work_diss`` [J] and one
    channel per ``output_rows`` entry (row . q). ``linear_part`` is the constant state matrix
    (the energy rows zero), ``state_matrix`` / ``input_matrix`` give A (2n + m n square) and
    B (2n + m n, n) of the mechanical states. :meth:`simulate` steps the system exactly
    (matrix exponential, force held over each step) with exact energy books.
    """

    def __init__(self, M: FloatArray, K0: FloatArray,
                 terms: Sequence[tuple[ViscoelasticModel, FloatArray]],
                 force: Callable[[float, FloatArray], FloatArray] | None = None,
                 output_rows: Mapping[str, ArrayLike] | None = None,
                 damping: ArrayLike | None = None) -> None:
        n = M.shape[0]
        forms: list[tuple[TimeDomainForm, FloatArray]] = [(mat.time_domain(), K)
                                                          for mat, K in terms]
        Ks = K0.copy()
        C = np.zeros_like(K0)
        self._zener: list[tuple[float, float, FloatArray]] = []
        if damping is not None:
            C = C + _sym_psd("damping", damping, n)
        for form, K in forms:
            Ks = Ks + form.elastic * K
            if form.kind == "zener":
                assert form.relaxation_time is not None
                self._zener.append((form.arm, form.relaxation_time, K))
            elif form.viscosity > 0.0:
                C = C + form.viscosity * K
        m = len(self._zener)
        N = (2 + m) * n
        Minv = scipy.linalg.cho_solve(scipy.linalg.cho_factor(M), np.eye(n))
        A = np.zeros((N, N))
        A[:n, n:2 * n] = np.eye(n)
        A[n:2 * n, :n] = -Minv @ Ks
        A[n:2 * n, n:2 * n] = -Minv @ C
        for j, (E1, tau, K) in enumerate(self._zener):
            zj = slice((2 + j) * n, (3 + j) * n)
            A[n:2 * n, :n] -= E1 * (Minv @ K)
            A[n:2 * n, zj] = E1 * (Minv @ K)
            A[zj, :n] = np.eye(n) / tau
            A[zj, zj] = -np.eye(n) / tau
        B = np.zeros((N, n))
        B[n:2 * n] = Minv
        self.n, self.n_internal = n, m
        self.M, self.K_static, self.C = M, Ks, C
        self.A, self.B = A, B
        self.force = force
        self.output_rows = {k: np.asarray(v, dtype=float) for k, v in (output_rows or {}).items()}
        for k, v in self.output_rows.items():
            if v.shape != (n,):
                raise ShapeError(f"output_rows[{k!r}]: expected shape ({n},), got {v.shape}",
                                 name=f"output_rows.{k}", expected=(n,), got=v.shape)
        self.units = {"q": "model", "kinetic_energy": "J", "potential_energy": "J",
                      "work_in": "J", "work_diss": "J"} | {k: "m" for k in self.output_rows}

    @property
    def state_size(self) -> int:
        """(2 + m) n + 2."""
        return self.A.shape[0] + 2

    def state_matrix(self) -> FloatArray:
        """A of the mechanical states (q, q', z_j), (2 + m) n square."""
        return self.A

    def input_matrix(self) -> FloatArray:
        """B mapping the generalised force f (n,) to the mechanical state rates."""
        return self.B

    def initial_state(self, q0: ArrayLike | None = None, v0: ArrayLike | None = None,
                      relaxed: bool = True) -> FloatArray:
        """State at q0, q0' = v0 (zeros by default), W = 0; internal fields z_j = q0 when
        ``relaxed`` (held long at q0: Maxwell arms unstrained), else 0 (a sudden deformation)."""
        n = self.n
        x = np.zeros(self.state_size)
        q = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        v = np.zeros(n) if v0 is None else np.asarray(v0, dtype=float)
        for name, a in (("q0", q), ("v0", v)):
            if a.shape != (n,):
                raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                                 expected=(n,), got=a.shape)
        x[:n], x[n:2 * n] = q, v
        if relaxed:
            for j in range(self.n_internal):
                x[(2 + j) * n:(3 + j) * n] = q
        return x

    def _force(self, t: float, x: FloatArray) -> FloatArray | None:
        if self.force is None:
            return None
        f = np.asarray(self.force(t, x), dtype=float)
        if f.shape != (self.n,):
            raise ShapeError(f"force: expected shape ({self.n},), got {f.shape}", name="force",
                             expected=(self.n,), got=f.shape)
        return f

    def dissipated_power(self, x: FloatArray) -> float:
        """Power dissipated by the dashpots at state x [W] (>= 0)."""
        n = self.n
        q, v = x[:n], x[n:2 * n]
        p = float(v @ self.C @ v)
        for j, (E1, tau, K) in enumerate(self._zener):
            r = q - x[(2 + j) * n:(3 + j) * n]
            p += E1 / tau * float(r @ K @ r)
        return p

    def rhs(self, t: float, x: FloatArray) -> FloatArray:
        N = self.A.shape[0]
        dx = np.empty_like(x)
        dx[:N] = self.A @ x[:N]
        f = self._force(t, x)
        n = self.n
        if f is None:
            dx[N] = 0.0
        else:
            dx[:N] += self.B @ f
            dx[N] = float(x[n:2 * n] @ f)
        dx[N + 1] = self.dissipated_power(x)
        return dx

    def linear_part(self, t: float, x: FloatArray) -> FloatArray:
        N = self.A.shape[0]
        L = np.zeros((N + 2, N + 2))
        L[:N, :N] = self.A
        return L

    def energies(self, x: FloatArray) -> tuple[float, float]:
        """(kinetic, stored) energy [J] at state x."""
        n = self.n
        q, v = x[:n], x[n:2 * n]
        T = 0.5 * float(v @ self.M @ v)
        V = 0.5 * float(q @ self.K_static @ q)
        for j, (E1, _tau, K) in enumerate(self._zener):
            r = q - x[(2 + j) * n:(3 + j) * n]
            V += 0.5 * E1 * float(r @ K @ r)
        return T, V

    def energy_forms(self) -> tuple[FloatArray, FloatArray]:
        """(E, D) (N, N) on the mechanical states x = (q, q', z_j): the stored plus kinetic
        energy is x^T E x / 2 [J] (M on q', K_s on q, E1_j K_j on each Maxwell arm's strain
        q - z_j) and the dissipated power x^T D x [W] (C on q', E1_j / tau_j K_j on q - z_j);
        E A + A^T E = -2 D, so d/dt (x^T E x / 2) = q' . f - x^T D x along x' = A x + B f."""
        n, N = self.n, self.A.shape[0]
        E = np.zeros((N, N))
        D = np.zeros((N, N))
        E[:n, :n] = self.K_static
        E[n:2 * n, n:2 * n] = self.M
        D[n:2 * n, n:2 * n] = self.C
        for j, (E1, tau, K) in enumerate(self._zener):
            idx = np.r_[0:n, (2 + j) * n:(3 + j) * n]
            arm = np.block([[K, -K], [-K, K]])
            E[np.ix_(idx, idx)] += E1 * arm
            D[np.ix_(idx, idx)] += E1 / tau * arm
        return E, D

    def outputs(self, t: float, x: FloatArray) -> dict[str, FloatArray | float]:
        n, N = self.n, self.A.shape[0]
        T, V = self.energies(x)
        out: dict[str, FloatArray | float] = {
            "q": x[:n].copy(), "kinetic_energy": T, "potential_energy": V,
            "work_in": float(x[N]), "work_diss": float(x[N + 1])}
        for k, r in self.output_rows.items():
            out[k] = float(r @ x[:n])
        return out

    def discretise(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Exact zero-order-hold step of the mechanical states with the generalised force f
        (n,) held over dt [s], and its energy books.

        With y = (x, f) (x the (2 + m) n mechanical states) and y' = A_y y (f constant):
        x(t + dt) = Phi[:N] y(t) (Phi = e^{A_y dt}, one matrix exponential), and the work of
        f and the dissipated energy over the step are the quadratic forms y^T Gw y and
        y^T Gd y, Gw, Gd = int_0^dt e^{A_y^T t} Q e^{A_y t} dt from Van Loan's block
        exponential (Van Loan, "Computing integrals involving the matrix exponential", IEEE
        Trans. Autom. Control 23(3), 1978), Q the input-power and dissipation forms. Returns
        (Phi (N + n, N + n), Gw, Gd (N + n, N + n)), N = (2 + m) n.
        """
        h = check_positive("dt", dt)
        n, N = self.n, self.A.shape[0]
        Ny = N + n
        Ay = np.zeros((Ny, Ny))
        Ay[:N, :N] = self.A
        Ay[:N, N:] = self.B
        Qd = np.zeros((Ny, Ny))  # dissipated power y^T Qd y
        Qd[n:2 * n, n:2 * n] = self.C
        for j, (E1, tau, K) in enumerate(self._zener):
            idx = np.r_[0:n, (2 + j) * n:(3 + j) * n]
            Qd[np.ix_(idx, idx)] += E1 / tau * np.block([[K, -K], [-K, K]])
        Qw = np.zeros((Ny, Ny))  # input power q' . f
        Qw[n:2 * n, N:] = 0.5 * np.eye(n)
        Qw[N:, n:2 * n] = 0.5 * np.eye(n)

        Phi, Gd = van_loan_integral(Ay, Qd, h)
        _, Gw = van_loan_integral(Ay, Qw, h)
        return Phi, Gw, Gd

    def simulate(self, x0: ArrayLike, dt: float, duration: float, output_every: int = 1,
                 backend: str = "numba") -> SimulationResult:
        """Exact discretisation of the linear system with the force held over each step
        (zero-order hold, sampled at the step's start; Franklin, Powell & Workman, *Digital
        Control of Dynamic Systems*, 3rd ed., 1998, sec. 4.3.3), and the energy books integrated
        exactly along the step: with y = (x, f), y' = A_y y, each increment of W_diss and W_in
        is y_k^T (int_0^h e^{A_y^T t} Q e^{A_y t} dt) y_k by Van Loan's block exponential (Van
        Loan, "Computing integrals involving the matrix exponential", IEEE Trans. Autom.
        Control 23(3), 1978). Exact for any step length: dt only samples the force and the
        output. Returns a :class:`~flexdyn.sim.result.SimulationResult` with the channels of
        :meth:`outputs` every ``output_every`` steps and ``energy_balance_rel`` in its metrics.
        ``backend`` "numba" runs the step loop compiled when there is no force callback (the
        callback is Python, so a forced run takes the numpy loop, the reference).
        """
        h = check_positive("dt", dt)
        T = check_positive("duration", duration)
        x = np.array(x0, dtype=float)
        if x.shape != (self.state_size,):
            raise ShapeError(f"x0: expected shape ({self.state_size},), got {x.shape}",
                             name="x0", expected=(self.state_size,), got=x.shape)
        n, N = self.n, self.A.shape[0]
        Ny = N + n
        Phi, Gw, Gd = self.discretise(h)
        steps = int(math.ceil(T / h - 1e-9))
        every = max(1, int(output_every))
        n_out = steps // every + (1 if steps % every else 0) + 1
        if backend not in ("numba", "numpy"):
            raise NonPhysicalError(f"backend: expected 'numba' or 'numpy', got {backend!r}",
                                   name="backend", expected="'numba' | 'numpy'", got=backend)
        X = np.empty((n_out, x.size))
        if backend == "numba" and self.force is None:
            lti_books_run(np.ascontiguousarray(Phi[:N]), Gw, Gd, x, np.zeros((steps, n)),
                           False, every, X)
        else:
            X[0] = x
            y = np.zeros(Ny)
            r = 0
            for k in range(steps):
                y[:N] = x[:N]
                f = self._force(k * h, x)
                y[N:] = 0.0 if f is None else f
                x[N] += float(y @ Gw @ y)
                x[N + 1] += float(y @ Gd @ y)
                x[:N] = Phi[:N] @ y
                if (k + 1) % every == 0 or k + 1 == steps:
                    r += 1
                    X[r] = x
        t = np.minimum(np.arange(n_out) * every * h, steps * h)
        res = SimulationResult(t=t, channels=self.channels(X), units=dict(self.units))
        res.metrics["energy_balance_rel"] = res.energy_balance_rel()
        return res

    def channels(self, X: ArrayLike) -> dict[str, FloatArray]:
        """The :meth:`outputs` channels of many states X (k, state_size) at once."""
        X = np.asarray(X, dtype=float)
        n, N = self.n, self.A.shape[0]
        q, v = X[:, :n], X[:, n:2 * n]
        T = 0.5 * np.einsum("ki,ij,kj->k", v, self.M, v)
        V = 0.5 * np.einsum("ki,ij,kj->k", q, self.K_static, q)
        for j, (E1, _tau, K) in enumerate(self._zener):
            r = q - X[:, (2 + j) * n:(3 + j) * n]
            V = V + 0.5 * E1 * np.einsum("ki,ij,kj->k", r, K, r)
        out = {"q": q.copy(), "kinetic_energy": T, "potential_energy": V,
               "work_in": X[:, N].copy(), "work_diss": X[:, N + 1].copy()}
        for key, row in self.output_rows.items():
            out[key] = q @ row
        return out


def van_loan_integral(Ay: ArrayLike, Q: ArrayLike, h: float) -> tuple[FloatArray, FloatArray]:
    """(Phi, G) = (e^{A_y h}, int_0^h e^{A_y^T t} Q e^{A_y t} dt) (both (Ny, Ny), G symmetrised)
    from Van Loan's block exponential (Van Loan, "Computing integrals involving the matrix
    exponential", IEEE Trans. Autom. Control 23(3), 1978). The block holds e^{-A^T h}, which
    overflows for heavily damped (stiff) modes: it is taken over h / 2^k with rho(A_y) h / 2^k
    <= 1 (rho the spectral radius), then doubled k times with G(2h) = G(h) + Phi(h)^T G(h)
    Phi(h), Phi(2h) = Phi(h)^2."""
    Ay = np.asarray(Ay, dtype=float)
    Q = np.asarray(Q, dtype=float)
    Ny = Ay.shape[0]
    rho = float(np.abs(np.linalg.eigvals(Ay)).max()) if Ny else 0.0
    k_half = max(0, math.ceil(math.log2(max(rho * h, 1e-300))))
    h0 = h / 2.0**k_half
    Z = np.zeros((2 * Ny, 2 * Ny))
    Z[:Ny, :Ny] = -Ay.T
    Z[:Ny, Ny:] = Q
    Z[Ny:, Ny:] = Ay
    E = scipy.linalg.expm(Z * h0)
    Phi = E[Ny:, Ny:]
    G = Phi.T @ E[:Ny, Ny:]
    for _ in range(k_half):
        G = G + Phi.T @ G @ Phi
        Phi = Phi @ Phi
    return Phi, 0.5 * (G + G.T)


def _sym_psd(name: str, A: ArrayLike, n: int) -> FloatArray:
    a = np.asarray(A, dtype=float)
    if a.shape != (n, n):
        raise ShapeError(f"{name}: expected shape ({n}, {n}), got {a.shape}", name=name,
                         expected=(n, n), got=a.shape)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * max(float(np.abs(a).max()), 1e-300)):
        raise NonPhysicalError(f"{name}: expected a symmetric matrix", name=name,
                               expected="symmetric", got="asymmetric")
    ev = np.linalg.eigvalsh(a)
    if ev.size and ev[0] < -1e-12 * max(float(np.abs(ev).max()), 1e-300):
        raise NonPhysicalError(f"{name}: expected positive semi-definite damping, got "
                               f"eigenvalue {ev[0]:.3e}", name=name, expected=">= 0",
                               got=float(ev[0]))
    return a
