"""The modal-basis interface shared by analytic (assumed-modes) and FEM bases.

A basis describes n shape functions on the beam's local axis x in [0, L] (docs/architecture.md
for the frame conventions). Each shape function has components

- ``"v"``: transverse displacement along local y (bending in the x-y plane),
- ``"w"``: transverse displacement along local z (bending in the x-z plane),
- ``"phi"``: twist about local x,

and a component a basis does not carry evaluates to zeros. The modal coordinates eta (shape (n,))
give the displacement field v(x) = shapes(x, "v") @ eta, etc. Downstream code (the floating-frame
body, the assembly) uses only this interface, so analytic and FEM bases are interchangeable.

Quadrature: shape functions are smooth between consecutive ``breakpoints`` (element boundaries
for FEM, just [0, L] for analytic modes); integrals over the beam are done piecewise with Gauss
rules on those intervals, which is exact for the cubic Hermite FEM shapes.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.section import BeamProperties

COMPONENTS = ("v", "w", "phi")


class ModalBasis(ABC):
    """Abstract modal basis.

    Attributes
    ----------
    props: the beam's sectional properties.
    n: number of shape functions (columns).
    components: the components this basis carries (subset of ``COMPONENTS``).
    breakpoints: sorted x positions [m], from 0 to L, between which shapes are smooth.
    stiffness: (n, n) generalised stiffness, eta^T K eta / 2 = strain energy [J].
    mass: (n, n) generalised mass of the beam (and of any tip body the basis's boundary
        conditions include), eta_dot^T M eta_dot / 2 = kinetic energy of the elastic motion.
    frequencies_hz: (n,) natural frequencies of the basis's own problem when it is a
        true eigenbasis, else ``None``.
    """

    props: BeamProperties
    n: int
    components: tuple[str, ...]
    breakpoints: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    mass: NDArray[np.float64]
    frequencies_hz: NDArray[np.float64] | None

    @property
    def length(self) -> float:
        """Beam length L [m]."""
        return self.props.length

    @abstractmethod
    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> NDArray[np.float64]:
        """Shape functions (or their ``deriv``-th x-derivative, deriv in 0..3) at points x.

        Returns an array of shape (len(x), n); zeros for a component the basis does not carry.
        Units: [m] for v, w per unit eta (eta is then dimensionless for mass-normalised modes
        scaled by 1/sqrt(kg)), [rad] for phi; each derivative adds a factor 1/m.

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].
        component : str
            ``"v"``, ``"w"`` (bending displacements) or ``"phi"`` (twist).
        deriv : int
            Order of the x-derivative, 0 to 3.
        """

    def truncated(self, n: int) -> ModalBasis:
        """The first ``n`` shape functions as a basis of its own.

        Parameters
        ----------
        n : int
            Number of columns kept (1 <= n <= self.n).
        """
        return TruncatedBasis(self, n)


class TruncatedBasis(ModalBasis):
    """The first n columns of another basis (modal truncation).

    Parameters
    ----------
    parent : ModalBasis
        The basis whose first columns are kept.
    n : int
        Number of columns kept.
    """

    def __init__(self, parent: ModalBasis, n: int) -> None:
        if not (1 <= n <= parent.n):
            from flexdyn.errors import ShapeError

            raise ShapeError(f"truncation: expected 1 <= n <= {parent.n}, got {n}",
                             name="n", expected=f"1..{parent.n}", got=n)
        self.parent = parent
        self.props = parent.props
        self.n = n
        self.components = parent.components
        self.breakpoints = parent.breakpoints
        self.stiffness = parent.stiffness[:n, :n].copy()
        self.mass = parent.mass[:n, :n].copy()
        self.frequencies_hz = None if parent.frequencies_hz is None else parent.frequencies_hz[:n]

    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> NDArray[np.float64]:
        return self.parent.shapes(x, component, deriv)[:, : self.n]


def gauss_points(breakpoints: NDArray[np.float64], order: int = 6
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Piecewise Gauss-Legendre points and weights over the intervals of ``breakpoints``.

    ``order`` points per interval integrate polynomials of degree 2 order - 1 exactly.
    Returns (x, w), each of shape (order * (len(breakpoints) - 1),).
    """
    xi, wi = np.polynomial.legendre.leggauss(order)
    a = np.asarray(breakpoints[:-1])[:, None]
    b = np.asarray(breakpoints[1:])[:, None]
    x = 0.5 * (a + b) + 0.5 * (b - a) * xi[None, :]
    w = 0.5 * (b - a) * wi[None, :]
    return x.ravel(), w.ravel()
