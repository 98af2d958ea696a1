"""Finite-element Euler-Bernoulli beams: planar and space-frame elements, assembly, eigen- and
static solutions, geometric (axial-load) stiffness and the spinning-cantilever reference.

Element models (Przemieniecki, *Theory of Matrix Structural Analysis*, 1968, ch. 5 and 11;
Cook, Malkus, Plesha & Witt, *Concepts and Applications of FEA*, 4th ed., ch. 2, 11 and 18):

- bending: cubic Hermite interpolation of the transverse displacement on an element of length
  l, xi = (x - x_a) / l in [0, 1],
  v(xi) = H1 v_a + l H2 theta_a + H3 v_b + l H4 theta_b with
  H1 = 1 - 3 xi^2 + 2 xi^3, H2 = xi - 2 xi^2 + xi^3, H3 = 3 xi^2 - 2 xi^3, H4 = xi^3 - xi^2,
  stiffness int EI psi_i'' psi_j'' dx, consistent mass int rhoA psi_i psi_j dx, geometric
  stiffness int N psi_i' psi_j' dx (N > 0 tension, stiffening);
- axial and torsion: linear interpolation, stiffness EA/l [[1, -1], [-1, 1]] (GJ/l for twist),
  consistent mass rhoA l/6 [[2, 1], [1, 2]] (rhoIp l/6 for twist).

Rotary inertia of the cross-section in bending and shear deformation are neglected
(Euler-Bernoulli). Frame conventions (docs/architecture.md): x is the beam axis; bending in x-y
has displacement v and rotation theta_z = +v'; bending in x-z has displacement w and rotation
theta_y = -w' (right-handed rotation about y turns +x towards -z), so the x-z element is the
Hermite element with the signs of the rotation rows/columns flipped.

Nodal dof order: planar (u, v, theta) with theta = theta_z; frame (u, v, w, theta_x, theta_y,
theta_z). SI units: m, kg, N, Pa; frequencies in Hz.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.section import BeamProperties
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    check_nonnegative,
    check_positive,
)

FloatArray = NDArray[np.float64]

PLANAR_DOFS = ("u", "v", "theta_z")
FRAME_DOFS = ("u", "v", "w", "theta_x", "theta_y", "theta_z")
BOUNDARY_CONDITIONS = ("clamped-free", "free-free", "clamped-clamped", "pinned-pinned",
                       "clamped-pinned", "pinned-free", "free-clamped", "pinned-clamped")

# Gauss-Legendre rule on [0, 1] with 4 points: exact for polynomials of degree <= 7, hence for
# int N(x) psi_i'(x) psi_j'(x) dx with N a polynomial of degree <= 3 (psi' psi' has degree 4).
_G4_XI, _G4_W = np.polynomial.legendre.leggauss(4)
_G4_XI = 0.5 * (_G4_XI + 1.0)
_G4_W = 0.5 * _G4_W


# --------------------------------------------------------------------------------------------
# Hermite cubic shape functions on xi in [0, 1]
# --------------------------------------------------------------------------------------------
def hermite(xi: ArrayLike, le: float, deriv: int = 0) -> FloatArray:
    """Hermite cubic element shape functions (psi_1..psi_4) and their x-derivatives.

    psi = (H1, le H2, H3, le H4) multiply the nodal values (v_a, theta_a, v_b, theta_b) with
    theta = dv/dx. ``xi`` = (x - x_a) / le, any shape; returns shape xi.shape + (4,) with the
    ``deriv``-th derivative with respect to x (deriv 0..3; factor le^-deriv applied).
    """
    t = np.asarray(xi, dtype=float)
    one = np.ones_like(t)
    if deriv == 0:
        h = (1 - 3 * t**2 + 2 * t**3, t - 2 * t**2 + t**3, 3 * t**2 - 2 * t**3, t**3 - t**2)
    elif deriv == 1:
        h = (-6 * t + 6 * t**2, 1 - 4 * t + 3 * t**2, 6 * t - 6 * t**2, 3 * t**2 - 2 * t)
    elif deriv == 2:
        h = (-6 + 12 * t, -4 + 6 * t, 6 - 12 * t, 6 * t - 2)
    elif deriv == 3:
        h = (12 * one, 6 * one, -12 * one, 6 * one)
    else:
        raise NonPhysicalError(f"deriv: expected 0..3, got {deriv!r}", name="deriv",
                               expected="0..3", got=deriv)
    scale = le ** (-deriv)
    return np.stack([h[0] * scale, h[1] * le * scale, h[2] * scale, h[3] * le * scale], axis=-1)


def _hermite_stiffness(EI: float, le: float) -> FloatArray:
    """int_0^le EI psi_i'' psi_j'' dx, dofs (v_a, theta_a, v_b, theta_b)."""
    l = le
    return EI / l**3 * np.array([[12.0, 6 * l, -12.0, 6 * l],
                                 [6 * l, 4 * l**2, -6 * l, 2 * l**2],
                                 [-12.0, -6 * l, 12.0, -6 * l],
                                 [6 * l, 2 * l**2, -6 * l, 4 * l**2]])


def _hermite_mass(rhoA: float, le: float) -> FloatArray:
    """int_0^le rhoA psi_i psi_j dx (consistent mass), dofs (v_a, theta_a, v_b, theta_b)."""
    l = le
    return rhoA * l / 420.0 * np.array([[156.0, 22 * l, 54.0, -13 * l],
                                        [22 * l, 4 * l**2, 13 * l, -3 * l**2],
                                        [54.0, 13 * l, 156.0, -22 * l],
                                        [-13 * l, -3 * l**2, -22 * l, 4 * l**2]])


def _hermite_geometric(N: float, le: float) -> FloatArray:
    """int_0^le N psi_i' psi_j' dx for constant N, dofs (v_a, theta_a, v_b, theta_b)."""
    l = le
    return N / (30.0 * l) * np.array([[36.0, 3 * l, -36.0, 3 * l],
                                      [3 * l, 4 * l**2, -3 * l, -(l**2)],
                                      [-36.0, -3 * l, 36.0, -3 * l],
                                      [3 * l, -(l**2), -3 * l, 4 * l**2]])


def _bar(c: float, le: float) -> tuple[FloatArray, FloatArray]:
    """Linear two-node element: (c / le) [[1, -1], [-1, 1]] and (c le / 6) [[2, 1], [1, 2]]."""
    return (c / le * np.array([[1.0, -1.0], [-1.0, 1.0]]),
            c * le / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]]))


# Local positions in the element matrices.
_PLANAR_AXIAL = np.array([0, 3])
_PLANAR_BEND = np.array([1, 2, 4, 5])
_FRAME_AXIAL = np.array([0, 6])
_FRAME_TORSION = np.array([3, 9])
_FRAME_BEND_V = np.array([1, 5, 7, 11])  # v_a, theta_z_a, v_b, theta_z_b
_FRAME_BEND_W = np.array([2, 4, 8, 10])  # w_a, theta_y_a, w_b, theta_y_b
_SIGN_W = np.array([1.0, -1.0, 1.0, -1.0])  # theta_y = -w'


def _place(target: FloatArray, idx: NDArray[np.int_], block: FloatArray) -> None:
    target[np.ix_(idx, idx)] += block


def planar_element(EI: float, EA: float, rhoA: float, le: float) -> tuple[FloatArray, FloatArray]:
    """Planar Euler-Bernoulli beam element (Przemieniecki 1968, eqs. 5.24 and 11.17).

    Dof order (u1, v1, theta1, u2, v2, theta2), theta = dv/dx. Hermite cubic bending (EI
    [N m^2]) plus linear axial (EA [N], may be 0 for an inextensible model), consistent mass
    (rhoA [kg/m]) for both; le [m]. Returns (Ke, Me), each (6, 6), symmetric.
    """
    check_positive("EI", EI)
    check_nonnegative("EA", EA)
    check_positive("rhoA", rhoA)
    check_positive("le", le)
    Ke = np.zeros((6, 6))
    Me = np.zeros((6, 6))
    _place(Ke, _PLANAR_AXIAL, _bar(EA, le)[0])
    _place(Me, _PLANAR_AXIAL, _bar(rhoA, le)[1])
    _place(Ke, _PLANAR_BEND, _hermite_stiffness(EI, le))
    _place(Me, _PLANAR_BEND, _hermite_mass(rhoA, le))
    return Ke, Me


def planar_geometric(N: float, le: float) -> FloatArray:
    """Geometric stiffness of the planar element for a constant axial force N [N] (> 0 tension).

    KGe = int_0^le N psi_i' psi_j' dx on the bending dofs (Cook et al., sec. 18.2); the axial
    rows are zero. Dof order as :func:`planar_element`; returns (6, 6).
    """
    check_positive("le", le)
    KG = np.zeros((6, 6))
    _place(KG, _PLANAR_BEND, _hermite_geometric(float(N), le))
    return KG


def _frame_props(props: BeamProperties) -> tuple[float, float, float, float, float, float]:
    EIz = props.EIz
    EIy = props.bending("w")  # raises NonPhysicalError when the beam has no x-z stiffness
    EA = 0.0 if props.EA is None else props.EA
    GJ = 0.0 if props.GJ is None else props.GJ
    rhoIp = 0.0 if props.rhoIp is None else props.rhoIp
    return EIz, EIy, EA, GJ, props.rhoA, rhoIp


def frame_element(props: BeamProperties, le: float) -> tuple[FloatArray, FloatArray]:
    """Space-frame (3-D) Euler-Bernoulli element (Przemieniecki 1968, eqs. 5.116 and 11.42).

    Nodal dofs (u, v, w, theta_x, theta_y, theta_z), element order node a then node b (12).
    Axial EA and torsion GJ / rhoIp linear; bending x-y with EIz on (v, theta_z = v'); bending
    x-z with EIy on (w, theta_y = -w'), i.e. the Hermite element with the theta_y rows and
    columns negated. Missing EA, GJ or rhoIp (``None``) contribute zero (the assembled
    :class:`FEMBeam` then holds those dofs). Returns (Ke, Me), each (12, 12).
    """
    check_positive("le", le)
    EIz, EIy, EA, GJ, rhoA, rhoIp = _frame_props(props)
    Ke = np.zeros((12, 12))
    Me = np.zeros((12, 12))
    _place(Ke, _FRAME_AXIAL, _bar(EA, le)[0])
    _place(Me, _FRAME_AXIAL, _bar(rhoA, le)[1])
    _place(Ke, _FRAME_TORSION, _bar(GJ, le)[0])
    _place(Me, _FRAME_TORSION, _bar(rhoIp, le)[1])
    _place(Ke, _FRAME_BEND_V, _hermite_stiffness(EIz, le))
    _place(Me, _FRAME_BEND_V, _hermite_mass(rhoA, le))
    S = np.outer(_SIGN_W, _SIGN_W)
    _place(Ke, _FRAME_BEND_W, S * _hermite_stiffness(EIy, le))
    _place(Me, _FRAME_BEND_W, S * _hermite_mass(rhoA, le))
    return Ke, Me


def frame_geometric(N: float, le: float) -> FloatArray:
    """Geometric stiffness of the frame element for a constant axial force N [N] (> 0 tension).

    int N psi_i' psi_j' dx in both bending planes (sign convention of :func:`frame_element`).
    The torsional (Wagner) term N Ip / (A le) is omitted: it needs Ip/A, and the project's
    checks (buckling, tension, spinning) are all bending. Returns (12, 12).
    """
    check_positive("le", le)
    KG = np.zeros((12, 12))
    g = _hermite_geometric(float(N), le)
    _place(KG, _FRAME_BEND_V, g)
    _place(KG, _FRAME_BEND_W, np.outer(_SIGN_W, _SIGN_W) * g)
    return KG


# --------------------------------------------------------------------------------------------
# Assembled beam
# --------------------------------------------------------------------------------------------
def _check_count(name: str, value: int, minimum: int = 1) -> int:
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise ShapeError(f"{name}: expected an integer >= {minimum}, got {value!r}", name=name,
                         expected=f">= {minimum}", got=value)
    return int(value)


def _check_nodes(nodes: ArrayLike, length: float) -> FloatArray:
    x = np.asarray(nodes, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ShapeError(f"nodes: expected a 1-D array of at least 2 positions, got shape "
                         f"{x.shape}", name="nodes", expected="(n_elements + 1,)", got=x.shape)
    tol = 1e-12 * length
    if (abs(x[0]) > tol or abs(x[-1] - length) > tol or not np.all(np.isfinite(x))
            or np.any(np.diff(x) <= 0.0)):
        raise NonPhysicalError(f"nodes: expected strictly increasing positions from 0 to "
                               f"L = {length}, got [{x[0]}, ..., {x[-1]}] ({x.size} nodes)",
                               name="nodes", expected=f"0 < ... < {length}", got=x.tolist())
    x = x.copy()
    x[0], x[-1] = 0.0, length
    return x


_SECTION_FIELDS = ("EIz", "EIy", "EA", "GJ", "rhoA", "rhoIp")


def _element_sections(props: BeamProperties, ne: int,
                      sections: Sequence[BeamProperties] | Mapping[str, ArrayLike] | None
                      ) -> tuple[BeamProperties, ...]:
    """The section of each element: ``props`` everywhere, or per element (see FEMBeam)."""
    if sections is None:
        return (props,) * ne
    if isinstance(sections, Mapping):
        cols: dict[str, FloatArray] = {}
        for key, val in sections.items():
            if key not in _SECTION_FIELDS:
                raise NonPhysicalError(f"sections: expected fields among {_SECTION_FIELDS}, "
                                       f"got {key!r}", name="sections",
                                       expected=_SECTION_FIELDS, got=key)
            a = np.asarray(val, dtype=float)
            if a.shape != (ne,):
                raise ShapeError(f"sections[{key!r}]: expected shape ({ne},), got {a.shape}",
                                 name=f"sections.{key}", expected=(ne,), got=a.shape)
            cols[key] = a
        return tuple(replace(props, **{k: float(v[e]) for k, v in cols.items()})
                     for e in range(ne))
    secs = tuple(sections)
    if len(secs) != ne:
        raise ShapeError(f"sections: expected {ne} sections (one per element), got "
                         f"{len(secs)}", name="sections", expected=ne, got=len(secs))
    for p in secs:
        if not isinstance(p, BeamProperties):
            raise NonPhysicalError(f"sections: expected BeamProperties, got "
                                   f"{type(p).__name__}", name="sections",
                                   expected="BeamProperties", got=type(p).__name__)
    return tuple(replace(p, length=props.length) for p in secs)


class FEMBeam:
    """Finite-element beam on [0, L]: assembled stiffness and mass, supports, solutions.

    Elements may differ: each carries its own section (``sections``) and length (``nodes``),
    e.g. a bonded patch's segment with the patch's added mass and bending stiffness, its edges
    on nodes. By default every element has the section ``props`` and all are equal in length.

    Parameters
    ----------
    props : BeamProperties
        Sectional properties of the beam (planar kind: EIz, rhoA, optional EA; frame kind:
        also EIy and optional EA, GJ, rhoIp); its ``length`` is L, and it sets which
        optional fields exist (EA, GJ, rhoIp ``None`` holds those dofs) and the natural
        eigen-solver scale.
    n_elements : int or None
        Number of elements; equal elements (nodes at x_k = k L / n_elements) unless
        ``nodes`` is given, in which case it may be ``None`` or must equal len(nodes) - 1.
    kind : str
        ``"planar"`` (3 dofs per node: u, v, theta_z; alias "theta") or ``"frame"`` (6 dofs
        per node: u, v, w, theta_x, theta_y, theta_z).
    bc : str, optional
        Optional boundary-condition name, applied with :meth:`apply_bc`.
    sections : sequence of BeamProperties or mapping, optional
        Optional per-element sections, either a sequence of n_elements
        :class:`BeamProperties` (their ``length`` is not used) or a mapping from field names
        ("EIz", "EIy", "EA", "GJ", "rhoA", "rhoIp") to (n_elements,) arrays that replace
        those fields of ``props`` element by element [SI units of each field].
    nodes : array_like, shape (n_elements + 1,), optional
        Optional (n_elements + 1,) strictly increasing node positions [m] from 0 to L.

    Attributes
    ----------
    K, M : ndarray, shape (ndof, ndof)
        (ndof, ndof) dense assembled stiffness [N/m, N, N m] and mass [kg, kg m, kg m^2];
        point masses added with :meth:`add_point_mass` go into M.
    nodes : ndarray, shape (n_elements + 1,)
        Node positions x [m].
    element_lengths : ndarray, shape (n_elements,)
        Length of each element [m].
    sections : tuple of BeamProperties
        Tuple of n_elements :class:`BeamProperties`, the section of each element.
    uniform_mesh : bool
        True when all elements have the same length (then ``le`` is that length; on an
        unequal mesh reading ``le`` raises :class:`NonPhysicalError`).
    dof_names : tuple of str
        The nodal dof names in order; ndof = len(nodes) * len(dof_names).
    fixed : tuple of int
        Sorted tuple of fixed (zero) global dofs. Dofs of a missing property (EA, GJ or
        rhoIp ``None``: inextensible or torsion-free model) are held as well, see
        ``inactive``.
    """

    def __init__(self, props: BeamProperties, n_elements: int | None, kind: str = "planar",
                 bc: str | None = None, *,
                 sections: Sequence[BeamProperties] | Mapping[str, ArrayLike] | None = None,
                 nodes: ArrayLike | None = None) -> None:
        if kind not in ("planar", "frame"):
            raise NonPhysicalError(f"kind: expected 'planar' or 'frame', got {kind!r}",
                                   name="kind", expected="'planar' | 'frame'", got=kind)
        self.props = props
        self.kind = kind
        self.length = props.length
        if nodes is None:
            if n_elements is None:
                raise ShapeError("n_elements: expected an integer >= 1 when no nodes are "
                                 "given, got None", name="n_elements", expected=">= 1",
                                 got=None)
            self.n_elements = _check_count("n_elements", n_elements)
            self.nodes = np.linspace(0.0, props.length, self.n_elements + 1)
        else:
            self.nodes = _check_nodes(nodes, props.length)
            ne = len(self.nodes) - 1
            if n_elements is not None and _check_count("n_elements", n_elements) != ne:
                raise ShapeError(f"n_elements: expected len(nodes) - 1 = {ne}, got "
                                 f"{n_elements!r}", name="n_elements", expected=ne,
                                 got=n_elements)
            self.n_elements = ne
        self.element_lengths = np.diff(self.nodes)
        self.uniform_mesh = bool(np.ptp(self.element_lengths)
                                 <= 1e-12 * props.length)
        self._le = props.length / self.n_elements
        self.sections = _element_sections(props, self.n_elements, sections)
        self.dof_names = PLANAR_DOFS if kind == "planar" else FRAME_DOFS
        self.ndn = len(self.dof_names)
        self.ndof = self.ndn * (self.n_elements + 1)
        self._elem_dofs = (np.arange(self.n_elements)[:, None] * self.ndn
                           + np.arange(2 * self.ndn)[None, :])
        uniform = self.uniform_mesh and all(p == props for p in self.sections)
        if uniform:  # one element matrix, broadcast
            Ke, Me = self._element(props, self._le)
            Ke_all = np.broadcast_to(Ke, (self.n_elements,) + Ke.shape)
            Me_all = np.broadcast_to(Me, (self.n_elements,) + Me.shape)
        else:
            pairs = [self._element(p, float(le))
                     for p, le in zip(self.sections, self.element_lengths, strict=True)]
            Ke_all = np.stack([k for k, _ in pairs])
            Me_all = np.stack([m for _, m in pairs])
        self.K = self.assemble(Ke_all)
        self.M = self.assemble(Me_all)
        inactive: list[str] = []
        if props.EA is None:
            inactive.append("u")
        if kind == "frame" and (props.GJ is None or props.rhoIp is None):
            inactive.append("theta_x")
        self.inactive = tuple(inactive)
        self._fixed: set[int] = set()
        for name in inactive:
            self._fixed.update(self.dof_index(k, name) for k in range(len(self.nodes)))
        self.bc: str | None = None
        if bc is not None:
            self.apply_bc(bc)

    def _element(self, p: BeamProperties, le: float) -> tuple[FloatArray, FloatArray]:
        if self.kind == "planar":
            return planar_element(p.EIz, 0.0 if p.EA is None else p.EA, p.rhoA, le)
        return frame_element(p, le)

    @property
    def le(self) -> float:
        """Element length [m] of an equal-element mesh (NonPhysicalError on an unequal one:
        use :attr:`element_lengths`)."""
        if not self.uniform_mesh:
            raise NonPhysicalError("le: expected an equal-element mesh, got unequal element "
                                   "lengths (use element_lengths)", name="le",
                                   expected="uniform mesh", got="unequal elements")
        return self._le

    def element_at(self, x: ArrayLike) -> NDArray[np.int_]:
        """Index of the element holding each x [m] (an interior node belongs to the element on
        its right, x = L to the last element).

        Parameters
        ----------
        x : array_like
            Positions along the beam [m], in [0, L].
        """
        xa = np.asarray(x, dtype=float)
        e = np.searchsorted(self.nodes, xa, side="right") - 1
        return np.clip(e, 0, self.n_elements - 1)

    # --- indexing ---------------------------------------------------------------------------
    def _name(self, name: str) -> str:
        if name == "theta" and self.kind == "planar":
            return "theta_z"
        if name not in self.dof_names:
            valid = self.dof_names + (("theta",) if self.kind == "planar" else ())
            raise NonPhysicalError(f"dof name: expected one of {valid}, got {name!r}",
                                   name="dof", expected=valid, got=name)
        return name

    def _node(self, node: int) -> int:
        n = len(self.nodes)
        if isinstance(node, bool) or int(node) != node or not (-n <= node < n):
            raise ShapeError(f"node: expected an integer in [{-n}, {n - 1}], got {node!r}",
                             name="node", expected=f"[{-n}, {n - 1}]", got=node)
        return int(node) % n

    def dof_index(self, node: int, name: str) -> int:
        """Global dof index of dof ``name`` at node ``node`` (negative counts from the tip).

        Parameters
        ----------
        node : int
            Node index (negative counts from the tip).
        name : str
            Dof name (one of :attr:`dof_names`, or an alias).
        """
        return self._node(node) * self.ndn + self.dof_names.index(self._name(name))

    def dofs_named(self, names: Iterable[str]) -> NDArray[np.int_]:
        """All global dof indices of the given dof names, sorted.

        Parameters
        ----------
        names : iterable of str
            Dof names.
        """
        offs = sorted({self.dof_names.index(self._name(s)) for s in names})
        return np.sort((np.arange(len(self.nodes))[:, None] * self.ndn
                        + np.asarray(offs)[None, :]).ravel())

    def node_at(self, x: float) -> int:
        """Index of the node at position x [m]; NonPhysicalError if x is not on a node.

        Parameters
        ----------
        x : float
            Position along the beam [m].
        """
        k = int(np.argmin(np.abs(self.nodes - x)))
        if abs(self.nodes[k] - x) > 1e-9 * self.length:
            raise NonPhysicalError(f"x: expected a node position, got {x!r}"
                                   "", name="x", expected="node position", got=x)
        return k

    # --- assembly and supports --------------------------------------------------------------
    def assemble(self, element_matrices: FloatArray) -> FloatArray:
        """Assemble (n_elements, 2 ndn, 2 ndn) element matrices into a dense (ndof, ndof).

        Parameters
        ----------
        element_matrices : ndarray, shape (n_elements, 2 ndn, 2 ndn)
            One matrix per element, on the dofs of its two nodes.
        """
        want = (self.n_elements, 2 * self.ndn, 2 * self.ndn)
        if element_matrices.shape != want:
            raise ShapeError(f"element matrices: expected shape {want}, got "
                             f"{element_matrices.shape}", name="element_matrices",
                             expected=want, got=element_matrices.shape)
        A = np.zeros((self.ndof, self.ndof))
        idx = self._elem_dofs
        np.add.at(A, (idx[:, :, None], idx[:, None, :]), element_matrices)
        return A

    @property
    def fixed(self) -> tuple[int, ...]:
        """Sorted global indices of the held (zero) dofs."""
        return tuple(sorted(self._fixed))

    @property
    def free(self) -> NDArray[np.int_]:
        """Global indices of the free (unconstrained) dofs."""
        mask = np.ones(self.ndof, dtype=bool)
        mask[list(self._fixed)] = False
        return np.flatnonzero(mask)

    def fix(self, node: int, names: str | Iterable[str]) -> None:
        """Hold dof(s) ``names`` at node ``node`` at zero.

        Parameters
        ----------
        node : int
            Node index (negative counts from the tip).
        names : str or iterable of str
            Dof name(s) held at zero.
        """
        if isinstance(names, str):
            names = (names,)
        self._fixed.update(self.dof_index(node, s) for s in names)

    def _end_dofs(self, end: str) -> tuple[str, ...]:
        if end == "clamped":
            return self.dof_names
        if end == "pinned":
            return ("u", "v") if self.kind == "planar" else ("u", "v", "w", "theta_x")
        return ()

    def apply_bc(self, bc: str) -> None:
        """Apply the named boundary condition ``"<left>-<right>"`` at x = 0 and x = L.

        Each end is ``clamped`` (every dof held), ``pinned`` or ``free`` (nothing held). A
        pinned end holds all translations and, for the frame kind, the twist theta_x (a fork
        support, the usual simply supported beam): the bending rotations stay free in both
        planes. This removes the axial and torsional rigid modes wherever there is a support;
        free-free keeps all rigid-body modes (eigenvalues ~ 0, filtered by the helpers).
        Accepted: clamped-free, free-free, clamped-clamped, pinned-pinned, clamped-pinned and
        their mirrors (free-clamped, pinned-clamped), pinned-free.

        Parameters
        ----------
        bc : str
            One of :data:`flexdyn.beam.section.BOUNDARY_CONDITIONS`.
        """
        if bc not in BOUNDARY_CONDITIONS:
            raise NonPhysicalError(f"bc: expected one of {BOUNDARY_CONDITIONS}, got {bc!r}",
                                   name="bc", expected=BOUNDARY_CONDITIONS, got=bc)
        left, right = bc.split("-")
        self.fix(0, self._end_dofs(left))
        self.fix(-1, self._end_dofs(right))
        self.bc = bc

    def add_point_mass(self, node: int, m: float, J: float = 0.0, Jx: float = 0.0) -> None:
        """Rigid point body at ``node``: mass m [kg] on the translations (u, v and w), rotary
        inertia J [kg m^2] on the bending rotations (theta_z; frame: theta_y and theta_z) and,
        frame kind only, Jx [kg m^2] on the twist theta_x (body's centre of mass at the node).

        Parameters
        ----------
        node : int
            Node index (negative counts from the tip).
        m : float
            Mass [kg] (>= 0).
        J : float
            Rotary inertia about the bending axes [kg m^2] (>= 0).
        Jx : float
            Rotary inertia about the beam axis [kg m^2] (frame kind; >= 0).
        """
        check_nonnegative("m", m)
        check_nonnegative("J", J)
        check_nonnegative("Jx", Jx)
        trans = ("u", "v") if self.kind == "planar" else ("u", "v", "w")
        rot = ("theta_z",) if self.kind == "planar" else ("theta_y", "theta_z")
        for s in trans:
            i = self.dof_index(node, s)
            self.M[i, i] += m
        for s in rot:
            i = self.dof_index(node, s)
            self.M[i, i] += J
        if Jx:
            if self.kind != "frame":
                raise NonPhysicalError("Jx: planar beams carry no twist dof; expected Jx = 0, "
                                       f"got {Jx!r}", name="Jx", expected=0.0, got=Jx)
            i = self.dof_index(node, "theta_x")
            self.M[i, i] += Jx

    # --- geometric stiffness ----------------------------------------------------------------
    def geometric_stiffness(self, N_elem: ArrayLike) -> FloatArray:
        """Assembled geometric stiffness for a constant axial force per element.

        ``N_elem``: (n_elements,) [N] (a scalar is broadcast), tension positive. Returns
        (ndof, ndof): sum_e int N_e psi_i' psi_j' dx on the bending dofs.

        Parameters
        ----------
        N_elem : array_like, shape (n_elements,) or float
            Axial force of each element [N], tension positive.
        """
        N = np.asarray(N_elem, dtype=float)
        if N.ndim == 0:
            N = np.full(self.n_elements, float(N))
        if N.shape != (self.n_elements,):
            raise ShapeError(f"N_elem: expected shape ({self.n_elements},), got {N.shape}",
                             name="N_elem", expected=(self.n_elements,), got=N.shape)
        blocks = np.stack([_hermite_geometric(float(n_e), float(le))
                           for n_e, le in zip(N, self.element_lengths, strict=True)])
        return self._assemble_bending(blocks)

    def geometric_stiffness_field(self, N_of_x: Callable[[FloatArray], FloatArray]) -> FloatArray:
        """Assembled geometric stiffness of a varying axial force N(x) [N].

        Integrates N(x) psi_i'(x) psi_j'(x) over each element with 4-point Gauss-Legendre:
        exact when N is a polynomial of degree <= 3 (e.g. the centrifugal force, degree 2).
        ``N_of_x`` maps an array of x [m] to N [N] elementwise.

        Parameters
        ----------
        N_of_x : callable
            Maps an array of x [m] to N(x) [N] elementwise, tension positive.
        """
        le = self.element_lengths
        x = self.nodes[:-1, None] + le[:, None] * _G4_XI[None, :]  # (ne, 4)
        N = np.asarray(N_of_x(x), dtype=float).reshape(x.shape)
        # hermite(xi, le, 1) = H'(xi) scaled per element: slope rows carry le, value rows 1/le
        B = np.stack([hermite(_G4_XI, float(l), deriv=1) for l in le])  # (ne, 4 gauss, 4)
        blocks = np.einsum("eg,eg,egi,egj->eij", N, _G4_W[None, :] * le[:, None], B, B)
        return self._assemble_bending(blocks)

    def _assemble_bending(self, blocks: FloatArray) -> FloatArray:
        """Scatter (ne, 4, 4) Hermite blocks into every bending plane of the element."""
        ne = self.n_elements
        E = np.zeros((ne, 2 * self.ndn, 2 * self.ndn))
        if self.kind == "planar":
            E[:, _PLANAR_BEND[:, None], _PLANAR_BEND[None, :]] = blocks
        else:
            E[:, _FRAME_BEND_V[:, None], _FRAME_BEND_V[None, :]] = blocks
            S = np.outer(_SIGN_W, _SIGN_W)
            E[:, _FRAME_BEND_W[:, None], _FRAME_BEND_W[None, :]] = S[None] * blocks
        return self.assemble(E)

    # --- solutions --------------------------------------------------------------------------
    def active_dofs(self, dofs: Sequence[str] | None = None) -> NDArray[np.int_]:
        """Free global dofs, restricted to the dof names ``dofs`` when given.

        Parameters
        ----------
        dofs : sequence of str, optional
            Dof names (e.g. ``("v", "theta_z")``); None: all.
        """
        free = self.free
        if dofs is None:
            return free
        return np.intersect1d(free, self.dofs_named(dofs))

    def eigen(self, n: int, K_extra: FloatArray | None = None,
              dofs: Sequence[str] | None = None,
              M: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Lowest n eigenpairs of (K + K_extra) phi = omega^2 M phi on the free dofs.

        ``dofs`` restricts the problem to the named dofs (e.g. ("v", "theta_z") for x-y
        bending: exact, the linear element decouples axial, twist and the two bending planes).
        ``M`` overrides the mass matrix (default :attr:`M`). Solved by scipy.linalg.eigh with
        ``subset_by_index`` on the inverted problem M phi = mu (K + s M) phi, s the smallest
        natural scale (e.g. EI / (rhoA L^4)), for relative accuracy ~ 1e-15 of the low modes;
        the direct form K phi = lambda M phi is the fallback when K + s M is indefinite.
        Returns (freq_hz (n,), modes_full (ndof, n)): freq =
        sign(lambda) sqrt(|lambda|) / (2 pi) (negative = unstable, e.g. beyond buckling; rigid
        modes give ~0), modes mass-normalised (phi^T M phi = 1) with zeros at held dofs.

        Parameters
        ----------
        n : int
            Number of eigenpairs (the lowest).
        K_extra : ndarray, shape (ndof, ndof), optional
            Added stiffness, e.g. a geometric stiffness [N/m, N, N m].
        dofs : sequence of str, optional
            Dof names (e.g. ``("v", "theta_z")``); None: all.
        M : ndarray, shape (ndof, ndof), optional
            Mass matrix replacing :attr:`M`.
        """
        n = _check_count("n", n)
        act = self.active_dofs(dofs)
        if n > len(act):
            raise ShapeError(f"n: expected at most {len(act)} modes, got {n}", name="n",
                             expected=f"<= {len(act)}", got=n)
        K = self.K if K_extra is None else self.K + _square(K_extra, self.ndof, "K_extra")
        Mm = self.M if M is None else _square(M, self.ndof, "M")
        Ka, Ma = K[np.ix_(act, act)], Mm[np.ix_(act, act)]
        # Jacobi scaling d = diag(M)^-1/2 (unit mass diagonal: balances translations against
        # rotations, whose entries differ by le^2), then the inverted, shifted problem
        # M phi = mu (K + s M) phi, mu = 1 / (lambda + s): the lowest lambda come out with
        # relative accuracy ~ eps, where the direct form loses eps lambda_max / lambda_1
        # (1e-7 at 64 elements).
        d = 1.0 / np.sqrt(np.diag(Ma))
        Ka = d[:, None] * Ka * d[None, :]
        Ma = d[:, None] * Ma * d[None, :]
        m = len(act)
        s = self._shift_scale(act)
        try:
            mu, vec = scipy.linalg.eigh(Ma, Ka + s * Ma, subset_by_index=[m - n, m - 1])
            lam = 1.0 / mu[::-1] - s
            vec = vec[:, ::-1]
            vec /= np.sqrt(np.einsum("ij,ik,kj->j", vec, Ma, vec))
        except np.linalg.LinAlgError:  # K + s M indefinite (beyond buckling): direct form
            lam, vec = scipy.linalg.eigh(Ka, Ma, subset_by_index=[0, n - 1])
        modes = np.zeros((self.ndof, n))
        modes[act] = d[:, None] * vec
        return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi), modes

    def _shift_scale(self, act: NDArray[np.int_]) -> float:
        """Smallest natural omega^2 scale of the dof families in ``act``: EI / (rhoA L^4)
        (bending), GJ / (rhoIp L^2) (twist), EA / (rhoA L^2) (axial)."""
        p, L = self.props, self.length
        offs = set(np.unique(act % self.ndn).tolist())
        names = {self.dof_names[k] for k in offs}
        scales = []
        if names & {"v", "theta_z"}:
            scales.append(p.EIz / (p.rhoA * L**4))
        if names & {"w", "theta_y"}:
            scales.append(p.bending("w") / (p.rhoA * L**4))
        if "theta_x" in names and p.GJ is not None and p.rhoIp is not None:
            scales.append(p.GJ / (p.rhoIp * L**2))
        if "u" in names and p.EA is not None:
            scales.append(p.EA / (p.rhoA * L**2))
        return min(scales) if scales else 1.0

    def static(self, f_full: ArrayLike) -> FloatArray:
        """Static displacement u (ndof,) solving K u = f on the free dofs (held dofs zero).

        ``f_full``: (ndof,) nodal loads [N, N m]. SingularConfigurationError if the supports
        leave a rigid-body mode (e.g. free-free).

        Parameters
        ----------
        f_full : array_like, shape (ndof,)
            Nodal loads [N, N m].
        """
        f = np.asarray(f_full, dtype=float)
        if f.shape != (self.ndof,):
            raise ShapeError(f"f_full: expected shape ({self.ndof},), got {f.shape}",
                             name="f_full", expected=(self.ndof,), got=f.shape)
        act = self.free
        u = np.zeros(self.ndof)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
                u[act] = scipy.linalg.solve(self.K[np.ix_(act, act)], f[act], assume_a="pos")
        except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning) as exc:
            raise SingularConfigurationError(
                f"static: stiffness on the free dofs is singular (bc {self.bc!r} leaves a "
                f"rigid-body mode): {exc}", bc=self.bc) from exc
        return u


def mesh_with_nodes_at(length: float, points: ArrayLike, n_elements: int) -> FloatArray:
    """Node positions on [0, L] with a node at each of ``points`` [m] (e.g. patch edges).

    The points split [0, L] into segments; each segment gets ceil(n_elements l_seg / L) equal
    elements (rounded when within 1e-9 of an integer), so points already on the equal grid of
    ``n_elements`` give exactly that grid. Returns the sorted (n + 1,) node array [m].
    """
    L = check_positive("length", length)
    n = _check_count("n_elements", n_elements)
    pts = np.asarray(points, dtype=float).ravel()
    if pts.size and (pts.min() < 0.0 or pts.max() > L or not np.all(np.isfinite(pts))):
        raise NonPhysicalError(f"points: expected positions in [0, {L}], got "
                               f"{pts.tolist()}", name="points", expected=f"[0, {L}]",
                               got=pts.tolist())
    cuts = np.unique(np.concatenate(([0.0, L], pts)))
    cuts = cuts[np.concatenate(([True], np.diff(cuts) > 1e-12 * L))]
    cuts[-1] = L
    out = [np.zeros(1)]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        r = n * (b - a) / L
        k = max(1, int(round(r)) if abs(r - round(r)) < 1e-9 else math.ceil(r))
        out.append(np.linspace(a, b, k + 1)[1:])
    return np.concatenate(out)


def _square(A: ArrayLike, ndof: int, name: str) -> FloatArray:
    A = np.asarray(A, dtype=float)
    if A.shape != (ndof, ndof):
        raise ShapeError(f"{name}: expected shape ({ndof}, {ndof}), got {A.shape}", name=name,
                         expected=(ndof, ndof), got=A.shape)
    return A


# --------------------------------------------------------------------------------------------
# Convenience: frequencies
# --------------------------------------------------------------------------------------------
RIGID_THRESHOLD = 1e-4  # omega^2 below 1e-4 EI / (rhoA L^4) counts as a rigid-body mode


def _bending_names(plane: str) -> tuple[str, str]:
    if plane == "v":
        return ("v", "theta_z")
    if plane == "w":
        return ("w", "theta_y")
    raise NonPhysicalError(f"plane: expected 'v' or 'w', got {plane!r}", name="plane",
                           expected="'v' | 'w'", got=plane)


def _elastic(beam: FEMBeam, n: int, dofs: Sequence[str], scale: float, n_rigid: int,
             K_extra: FloatArray | None = None) -> FloatArray:
    """First n eigenfrequencies above the rigid threshold RIGID_THRESHOLD * scale (omega^2)."""
    act = beam.active_dofs(dofs)
    m = min(n + n_rigid, len(act))
    f, _ = beam.eigen(m, K_extra=K_extra, dofs=dofs)
    lam = np.sign(f) * (2 * math.pi * f) ** 2
    f = f[np.abs(lam) > RIGID_THRESHOLD * scale]
    if len(f) < n:
        raise ShapeError(f"n: the mesh gives {len(f)} elastic modes, expected n = {n}; use "
                         "more elements", name="n", expected=f"<= {len(f)}", got=n)
    return f[:n]


def beam_frequencies(props: BeamProperties, bc: str, n_elements: int, n: int, plane: str = "v",
                     tip_mass: float = 0.0, tip_inertia: float = 0.0) -> FloatArray:
    """First n elastic bending frequencies [Hz] of a uniform beam, ascending.

    ``plane`` 'v' (x-y, EIz; planar elements) or 'w' (x-z, EIy; frame elements, bending dofs
    w, theta_y). Tip body at x = L: mass ``tip_mass`` [kg], rotary inertia ``tip_inertia``
    [kg m^2] about the bending axis. Rigid-body zeros (free-free, pinned-free) are excluded
    when omega^2 < RIGID_THRESHOLD EI / (rhoA L^4) (the first elastic free-free mode has
    omega^2 = 500.6 EI / (rhoA L^4)).
    """
    names = _bending_names(plane)
    beam = FEMBeam(props, n_elements, kind="planar" if plane == "v" else "frame", bc=bc)
    beam.add_point_mass(-1, tip_mass, tip_inertia)
    scale = props.bending(plane) / (props.rhoA * props.length**4)
    return _elastic(beam, _check_count("n", n), names, scale, n_rigid=2)


def torsion_frequencies(props: BeamProperties, bc: str, n_elements: int, n: int,
                        tip_polar_inertia: float = 0.0) -> FloatArray:
    """First n elastic torsional frequencies [Hz] (twist theta_x of frame elements, GJ, rhoIp).

    Twist is held at clamped and (fork) pinned ends. Tip body polar inertia
    ``tip_polar_inertia`` [kg m^2] at x = L. A free-free rigid twist is excluded (threshold
    relative to GJ / (rhoIp L^2)). Closed form (clamped-free, no tip body): omega_k =
    (2k - 1) pi / (2 L) sqrt(GJ / rhoIp).
    """
    for name in ("GJ", "rhoIp"):
        if getattr(props, name) is None:
            raise NonPhysicalError(f"{name}: torsion needs a value, got None", name=name,
                                   expected="a value", got=None)
    if props.EIy is None:  # twist is decoupled from bending: any EIy gives the same answer
        props = replace(props, EIy=props.EIz)
    beam = FEMBeam(props, n_elements, kind="frame", bc=bc)
    beam.add_point_mass(-1, 0.0, 0.0, Jx=tip_polar_inertia)
    assert props.GJ is not None and props.rhoIp is not None
    scale = props.GJ / (props.rhoIp * props.length**2)
    return _elastic(beam, _check_count("n", n), ("theta_x",), scale, n_rigid=1)


# --------------------------------------------------------------------------------------------
# Spinning cantilever
# --------------------------------------------------------------------------------------------
def centrifugal_axial_force(props: BeamProperties, Omega: float, x: ArrayLike,
                            hub_radius: float = 0.0, tip_mass: float = 0.0) -> FloatArray:
    """Axial tension N(x) [N] in a cantilever spinning at Omega [rad/s] about an axis through
    its root, perpendicular to the beam, root at radius R = ``hub_radius`` [m]:

    N(x) = Omega^2 [rhoA ((R + L)^2 - (R + x)^2) / 2 + M_t (R + L)],

    the centrifugal force of the beam beyond x plus that of the tip point mass M_t
    (Meirovitch, *Principles and Techniques of Vibrations*, sec. 7.12).
    """
    check_nonnegative("hub_radius", hub_radius)
    check_nonnegative("tip_mass", tip_mass)
    xa = np.asarray(x, dtype=float)
    R, L = hub_radius, props.length
    return Omega**2 * (props.rhoA * ((R + L) ** 2 - (R + xa) ** 2) / 2.0 + tip_mass * (R + L))


def spinning_frequencies(props: BeamProperties, n_elements: int, Omega: float,
                         plane: str = "out", n: int = 4, tip_mass: float = 0.0,
                         hub_radius: float = 0.0, bending: str = "v") -> FloatArray:
    """First n bending frequencies [Hz] of a clamped-free beam spinning at Omega [rad/s].

    The spin axis passes through the root (at ``hub_radius`` R from it), perpendicular to the
    beam. "out": bending along the spin axis, (K + K_G(Omega)) phi = omega^2 M phi; "in":
    bending in the plane of rotation, (K + K_G - Omega^2 M_t) phi = omega^2 M phi, M_t the
    consistent transverse mass int rhoA psi_i psi_j dx plus the tip mass on v (centrifugal
    softening; axial-bending Coriolis coupling neglected, inextensible axis). K_G is the exact
    integral of N(x) psi_i' psi_j' (N from :func:`centrifugal_axial_force`, quadratic in x, by
    4-point Gauss per element). ``bending`` picks the bending stiffness: 'v' (EIz, default) or
    'w' (EIy); the model is the planar Hermite beam in both cases. Southwell form for small
    Omega: omega^2 ~ omega_0^2 + S Omega^2, S_1 = 1.193 ("out") and 0.193 ("in") for mode 1
    of a uniform cantilever with R = 0, no tip mass.
    """
    if plane not in ("in", "out"):
        raise NonPhysicalError(f"plane: expected 'in' or 'out', got {plane!r}", name="plane",
                               expected="'in' | 'out'", got=plane)
    EI = props.bending(bending)
    p = BeamProperties.planar(props.length, EI, props.rhoA)
    beam = FEMBeam(p, n_elements, kind="planar", bc="clamped-free")
    beam.add_point_mass(-1, tip_mass)
    KG = beam.geometric_stiffness_field(
        lambda x: centrifugal_axial_force(p, Omega, x, hub_radius, tip_mass))
    K_extra = KG
    if plane == "in":
        M_t = beam.assemble(np.broadcast_to(planar_element(EI, 0.0, p.rhoA, beam.le)[1],
                                            (beam.n_elements, 6, 6))).copy()
        M_t[:, beam.dofs_named(("u",))] = 0.0
        M_t[beam.dofs_named(("u",)), :] = 0.0
        i = beam.dof_index(-1, "v")
        M_t[i, i] += tip_mass
        K_extra = KG - Omega**2 * M_t
    f, _ = beam.eigen(_check_count("n", n), K_extra=K_extra, dofs=("v", "theta_z"))
    return f


# Dense FEM matrices of (3 (N + 1))^2 doubles and a dense eigen-solve: 1000 elements is 72 MB
# and about 10 s; beyond that the command would exhaust memory or time for no accuracy gain.
MAX_FEM_ELEMENTS = 1000
