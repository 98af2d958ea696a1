"""Modal bases from finite-element beams: FEM normal modes and Craig-Bampton reductions.

Both bases hold nodal vectors Phi (ndof, n) of a :class:`~flexdyn.beam.fem.FEMBeam` and
interpolate them with the element shape functions, so shapes, derivatives and the generalised
matrices are consistent with the FEM matrices:

- v(x) from the nodal (v, theta_z) by cubic Hermite interpolation (theta_z = v');
- w(x) from the nodal (w, -theta_y) by cubic Hermite interpolation (theta_y = -w');
- phi(x) from the nodal theta_x by linear interpolation.

Derivatives deriv = 0..3 are exact derivatives of the piecewise cubics: deriv 2 is piecewise
linear and continuous only in the mean, deriv 3 is piecewise CONSTANT (the shear of a Hermite
element); phi' is piecewise constant and phi'', phi''' are zero. At an interior node x_k the
derivatives are those of the element to the right of x_k (at x = L, of the last element).
``breakpoints`` are the node positions, so piecewise Gauss quadrature is exact.

Axial dofs u are never part of a basis: the floating-frame body treats the beam axis as
inextensible. Sources: Cook, Malkus, Plesha & Witt, *Concepts and Applications of FEA*, 4th
ed., ch. 11 (eigenproblems) and sec. 11.5/12 (reduction); Craig & Bampton, "Coupling of
substructures for dynamic analyses", AIAA J. 6(7), 1968 (constraint + fixed-interface modes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.basis import COMPONENTS, ModalBasis
from flexdyn.beam.fem import RIGID_THRESHOLD, FEMBeam, _check_count, hermite
from flexdyn.beam.section import BeamProperties
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError

FloatArray = NDArray[np.float64]

_PLANE_DOFS = {"v": ("v", "theta_z"), "w": ("w", "theta_y")}


class _NodalBasis(ModalBasis):
    """Shared interpolation of nodal vectors Phi (ndof, n) of an FEMBeam (see module doc)."""

    beam: FEMBeam

    def _set_vectors(self, beam: FEMBeam, phi_full: FloatArray,
                     components: tuple[str, ...]) -> None:
        self.beam = beam
        self.props = beam.props
        self.n = phi_full.shape[1]
        self.components = components
        self.breakpoints = beam.nodes.copy()
        self.vectors = phi_full
        self.stiffness = phi_full.T @ beam.K @ phi_full
        self.mass = phi_full.T @ beam.M @ phi_full
        # nodal (value, slope) tables per component, shape (n_nodes, n)
        nn, ndn = len(beam.nodes), beam.ndn
        table = phi_full.reshape(nn, ndn, self.n)

        def col(name: str) -> FloatArray:
            return table[:, beam.dof_names.index(name), :]

        self._nodal: dict[str, tuple[FloatArray, FloatArray | None]] = {}
        if "v" in components:
            self._nodal["v"] = (col("v"), col("theta_z"))
        if "w" in components:
            self._nodal["w"] = (col("w"), -col("theta_y"))
        if "phi" in components:
            self._nodal["phi"] = (col("theta_x"), None)

    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> FloatArray:
        """Shape functions (deriv-th x-derivative, 0..3) at x [m]: (len(x), n); see module doc.

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].
        component : str
            ``"v"``, ``"w"`` or ``"phi"``.
        deriv : int
            Order of the x-derivative, 0 to 3.
        """
        if component not in COMPONENTS:
            raise NonPhysicalError(f"component: expected one of {COMPONENTS}, got "
                                   f"{component!r}", name="component", expected=COMPONENTS,
                                   got=component)
        if isinstance(deriv, bool) or deriv not in (0, 1, 2, 3):
            raise NonPhysicalError(f"deriv: expected 0..3, got {deriv!r}", name="deriv",
                                   expected="0..3", got=deriv)
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        if xa.ndim != 1:
            raise ShapeError(f"x: expected a 1-D array, got shape {xa.shape}", name="x",
                             expected="(m,)", got=xa.shape)
        L = self.beam.length
        tol = 1e-12 * L
        if xa.size and (xa.min() < -tol or xa.max() > L + tol):
            raise NonPhysicalError(f"x: expected positions in [0, {L}], got "
                                   f"[{xa.min()}, {xa.max()}]", name="x",
                                   expected=f"[0, {L}]", got=(xa.min(), xa.max()))
        if component not in self._nodal:
            return np.zeros((xa.size, self.n))
        if self.beam.uniform_mesh:
            le = self.beam.le
            e = np.clip(np.floor(xa / le).astype(int), 0, self.beam.n_elements - 1)
            xi = xa / le - e
            le_col = le
        else:  # explicit nodes (e.g. at patch or layer edges): each x in its own element
            e = np.asarray(self.beam.element_at(xa), dtype=int)
            le = self.beam.element_lengths[e]
            xi = (xa - self.beam.nodes[e]) / le
            le_col = le[:, None]
        val, slope = self._nodal[component]
        if slope is None:  # linear twist
            if deriv == 0:
                return (1.0 - xi)[:, None] * val[e] + xi[:, None] * val[e + 1]
            if deriv == 1:
                return (val[e + 1] - val[e]) / le_col
            return np.zeros((xa.size, self.n))
        H = hermite(xi, le, deriv)  # (m, 4)
        return (H[:, 0:1] * val[e] + H[:, 1:2] * slope[e]
                + H[:, 2:3] * val[e + 1] + H[:, 3:4] * slope[e + 1])


class FEMBasis(_NodalBasis):
    """Mass-normalised FEM normal modes of a constrained beam, as a :class:`ModalBasis`.

    Eigenproblem K phi = omega^2 M phi of ``beam`` (its supports and point masses as set up)
    restricted to the bending dofs of ``planes`` ('v': v, theta_z; 'w': w, theta_y) and, with
    ``include_torsion``, the twist theta_x. The families decouple in the linear FEM, so each is
    solved on its own (no mixing of degenerate v/w pairs) and the n lowest are merged, ascending
    (ties in the order v, w, phi). Rigid-body modes (omega^2 below RIGID_THRESHOLD times the
    family's natural scale) are left out unless ``keep_rigid``: the floating frame carries the
    rigid motion. Columns are mass-normalised: ``mass`` = Phi^T M Phi = I and ``stiffness`` =
    Phi^T K Phi = diag(omega^2) (the FEM matrices: the tip body is included when added).
    ``vectors`` (ndof, n) are the nodal modes; ``family`` (n,) names each column's family.

    Parameters
    ----------
    beam : FEMBeam
        The beam with its supports and point masses.
    n : int
        Number of modes kept (the lowest).
    planes : sequence of str
        Bending planes: ``"v"`` and/or ``"w"``.
    include_torsion : bool
        Also solve the twist family theta_x.
    keep_rigid : bool
        Keep the rigid-body modes.
    """

    def __init__(self, beam: FEMBeam, n: int, planes: Sequence[str] = ("v",),
                 include_torsion: bool = False, keep_rigid: bool = False) -> None:
        n = _check_count("n", n)
        planes = tuple(planes)
        families: list[tuple[str, tuple[str, ...]]] = []
        for p in planes:
            if p not in _PLANE_DOFS:
                raise NonPhysicalError(f"planes: expected 'v' and/or 'w', got {p!r}",
                                       name="planes", expected="'v' | 'w'", got=p)
            if p == "w" and beam.kind != "frame":
                raise NonPhysicalError("planes: plane 'w' needs a frame beam, got a planar one",
                                       name="planes", expected="kind 'frame'", got=beam.kind)
            families.append((p, _PLANE_DOFS[p]))
        if include_torsion:
            if beam.kind != "frame" or "theta_x" in beam.inactive:
                raise NonPhysicalError("include_torsion: expected a frame beam with GJ and "
                                       "rhoIp", name="include_torsion",
                                       expected="frame with GJ, rhoIp", got=beam.kind)
            families.append(("phi", ("theta_x",)))
        if not families:
            raise NonPhysicalError("planes: expected at least one family, got none",
                                   name="planes", expected="('v',) ...", got=planes)
        freqs: list[FloatArray] = []
        vecs: list[FloatArray] = []
        tags: list[str] = []
        for tag, dofs in families:
            act = beam.active_dofs(dofs)
            scale = beam._shift_scale(act)
            m = min(len(act), n + (0 if keep_rigid else 3))
            f, V = beam.eigen(m, dofs=dofs)
            keep = keep_rigid | ((2 * np.pi * f) ** 2 * np.sign(f) > RIGID_THRESHOLD * scale)
            freqs.append(f[keep])
            vecs.append(V[:, keep])
            tags += [tag] * int(keep.sum())
        f_all = np.concatenate(freqs)
        if len(f_all) < n:
            raise ShapeError(f"n: the mesh gives {len(f_all)} modes, expected n = {n}; use "
                             "more elements", name="n", expected=f"<= {len(f_all)}", got=n)
        order = np.argsort(f_all, kind="stable")[:n]
        phi = np.concatenate(vecs, axis=1)[:, order]
        comps = tuple(c for c in COMPONENTS if c in {t for t, _ in families})
        self._set_vectors(beam, phi, comps)
        self.frequencies_hz = f_all[order]
        self.family = np.asarray(tags)[order]


def fem_basis(props: BeamProperties, bc: str, n_elements: int, n: int,
              planes: Sequence[str] = ("v",), include_torsion: bool = False,
              tip_mass: float = 0.0, tip_inertia: float = 0.0,
              tip_polar_inertia: float = 0.0) -> FEMBasis:
    """:class:`FEMBasis` of a uniform beam with boundary condition ``bc`` and a tip body at
    x = L (mass [kg], bending rotary inertia [kg m^2], polar inertia [kg m^2]). Planar elements
    when only plane 'v' is asked for, frame elements otherwise."""
    planes = tuple(planes)
    kind = "planar" if planes == ("v",) and not include_torsion else "frame"
    if kind == "planar" and tip_polar_inertia:
        raise NonPhysicalError("tip_polar_inertia: needs include_torsion, expected 0 without, "
                               f"got {tip_polar_inertia!r}", name="tip_polar_inertia",
                               expected=0.0, got=tip_polar_inertia)
    beam = FEMBeam(props, n_elements, kind=kind, bc=bc)
    beam.add_point_mass(-1, tip_mass, tip_inertia, Jx=tip_polar_inertia)
    return FEMBasis(beam, n, planes=planes, include_torsion=include_torsion)


class CraigBamptonBasis(_NodalBasis):
    """Craig-Bampton basis of a uniform FEM beam: interface constraint modes + fixed-interface
    normal modes (Craig & Bampton 1968).

    Parameters
    ----------
    props, n_elements, kind : BeamProperties, int, str
        The beam (:class:`FEMBeam` of these arguments, no other supports).
    fixed : sequence of (float, str)
        (x [m] on a node, dof name): dofs held at zero in every column (e.g. the chord-frame
        condition v(0) = v(L) = 0).
    interface : sequence of (float, str)
        (x [m], dof name): boundary dofs b. Column j < len(interface) is the static
        constraint mode: unit value at interface dof j, zero at the other interface dofs and
        the interior i statically condensed, Psi_i = -K_ii^-1 K_ib.
    n_modes : int
        Number of fixed-interface normal modes appended (K_ii phi = omega^2 M_ii phi,
        interface also held), mass-normalised, ascending.

    Notes
    -----
    The active dofs are the bending dofs (planar: v, theta_z; frame: v, w, theta_x, theta_y,
    theta_z); axial u is excluded (inextensible axis). ``stiffness`` = T^T K T and ``mass`` =
    T^T M T are the reduced (non-diagonal) matrices, T the transformation (columns: interface
    first, in the given order, then modes); ``interface_dofs`` are their global FEM indices;
    ``fixed_interface_frequencies_hz`` (n_modes,) those of the normal modes;
    ``frequencies_hz`` is None (not an eigenbasis; :meth:`reduced_frequencies_hz` solves the
    reduced problem).
    """

    def __init__(self, props: BeamProperties, n_elements: int,
                 fixed: Sequence[tuple[float, str]], interface: Sequence[tuple[float, str]],
                 n_modes: int, kind: str = "planar") -> None:
        beam = FEMBeam(props, n_elements, kind=kind)
        n_modes = _check_count("n_modes", n_modes, minimum=0)
        fixed_idx = [self._index(beam, x, s) for x, s in fixed]
        b = [self._index(beam, x, s) for x, s in interface]
        if len(set(b)) != len(b) or set(b) & set(fixed_idx):
            raise NonPhysicalError("interface: expected distinct dofs, none of them fixed, got "
                                   f"{list(interface)}", name="interface",
                                   expected="distinct, not fixed", got=list(interface))
        beam._fixed.update(fixed_idx)
        names = ("v", "theta_z") if kind == "planar" else ("v", "w", "theta_x", "theta_y",
                                                           "theta_z")
        act = beam.active_dofs(names)
        i = np.setdiff1d(act, b)
        if n_modes > len(i):
            raise ShapeError(f"n_modes: expected at most {len(i)}, got {n_modes}",
                             name="n_modes", expected=f"<= {len(i)}", got=n_modes)
        # fixed-interface problem (interface held too); its lowest eigenvalue also tells
        # whether the fixed + interface dofs remove every rigid-body mode
        beam_i = FEMBeam(props, n_elements, kind=kind)
        beam_i._fixed = set(beam._fixed) | set(b)
        f, V = beam_i.eigen(max(n_modes, 1), dofs=names)
        if (2 * np.pi * f[0]) ** 2 * np.sign(f[0]) < RIGID_THRESHOLD * beam._shift_scale(i):
            raise SingularConfigurationError(
                "Craig-Bampton: the interior stiffness (fixed + interface dofs held) is "
                "singular; expected fixed/interface dofs that remove every rigid-body mode, "
                f"got fixed={list(fixed)}, interface={list(interface)}",
                fixed=list(fixed), interface=list(interface))
        K = beam.K
        psi = -scipy.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)], assume_a="pos")
        T = np.zeros((beam.ndof, len(b) + n_modes))
        T[b, np.arange(len(b))] = 1.0
        T[i, : len(b)] = psi
        T[:, len(b):] = V[:, :n_modes]
        self.fixed_interface_frequencies_hz = f[:n_modes]
        self._set_vectors(beam, T, ("v",) if kind == "planar" else COMPONENTS)
        self.interface_dofs = np.asarray(b, dtype=int)
        self.fixed_dofs = np.asarray(sorted(fixed_idx), dtype=int)
        self.frequencies_hz = None

    @staticmethod
    def _index(beam: FEMBeam, x: float, name: str) -> int:
        if beam._name(name) == "u":
            raise NonPhysicalError("dof name: axial 'u' is not part of a Craig-Bampton basis "
                                   "(inextensible axis)", name="dof",
                                   expected="bending/twist dof", got=name)
        return beam.dof_index(beam.node_at(x), name)

    def reduced_frequencies_hz(self, n: int | None = None) -> FloatArray:
        """Natural frequencies [Hz] of the reduced problem stiffness q = omega^2 mass q.

        Parameters
        ----------
        n : int, optional
            Number of frequencies (the lowest; None: all).
        """
        m = self.n if n is None else _check_count("n", n)
        lam = scipy.linalg.eigh(self.stiffness, self.mass, eigvals_only=True,
                                subset_by_index=[0, m - 1])
        return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)
