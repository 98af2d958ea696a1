"""Concatenation of modal bases of one beam (e.g. v-bending + w-bending + torsion).

A spatial beam described by independent bases for each deformation (bending in x-y, bending in
x-z, twist; docs/architecture.md axis conventions) is one basis whose columns are the parts'
columns in order: eta = (eta_1, ..., eta_p). Because each part's components are decoupled in
the linear Euler-Bernoulli/Saint-Venant model (uniform, doubly symmetric section, shear centre
on the axis; Meirovitch, *Fundamentals of Vibrations*, ch. 8), the generalised stiffness and mass
are block diagonal. Part columns evaluate to zeros for components the part does not carry.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import block_diag

from flexdyn.beam.analytic import check_component_deriv
from flexdyn.beam.basis import COMPONENTS, ModalBasis
from flexdyn.errors import NonPhysicalError, ShapeError


class StackedBasis(ModalBasis):
    """Columns of several bases of the same beam side by side.

    Parameters
    ----------
    *bases : ModalBasis
        At least one basis, all with equal ``props`` (the same beam).

    Notes
    -----
    Attributes: ``parts`` (the bases), ``offsets`` (p + 1,) column offsets, ``n`` = sum of the
    parts' n, ``components`` = union (in COMPONENTS order), ``breakpoints`` = merged sorted
    union, ``stiffness``/``mass`` block diagonal (n, n), ``frequencies_hz`` concatenated in part
    order (not sorted) when every part has them, else ``None``.
    """

    def __init__(self, *bases: ModalBasis) -> None:
        if not bases:
            raise ShapeError("StackedBasis: expected at least one basis, got none",
                             name="bases", expected=">= 1", got=0)
        for b in bases:
            if not isinstance(b, ModalBasis):
                raise ShapeError(f"StackedBasis: expected ModalBasis parts, got {type(b).__name__}",
                                 name="bases", expected="ModalBasis", got=type(b).__name__)
        props = bases[0].props
        for b in bases[1:]:
            if b.props != props:
                raise NonPhysicalError("StackedBasis: expected bases of the same beam (equal "
                                       f"props), got {props} and {b.props}", name="props",
                                       expected=props, got=b.props)
        self.parts = tuple(bases)
        self.props = props
        sizes = [b.n for b in bases]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n = int(self.offsets[-1])
        present = {c for b in bases for c in b.components}
        self.components = tuple(c for c in COMPONENTS if c in present)
        merged = np.unique(np.concatenate([np.asarray(b.breakpoints, float) for b in bases]))
        # merge breakpoints closer than round-off (the same node reached by different sums)
        keep = np.concatenate([[True], np.diff(merged) > 1e-12 * props.length])
        self.breakpoints = merged[keep]
        self.stiffness = block_diag(*[b.stiffness for b in bases])
        self.mass = block_diag(*[b.mass for b in bases])
        freqs = [b.frequencies_hz for b in bases]
        self.frequencies_hz = (None if any(f is None for f in freqs)
                               else np.concatenate([np.asarray(f, float) for f in freqs]))

    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> NDArray[np.float64]:
        """Concatenated part shapes, shape (len(x), n); see :meth:`ModalBasis.shapes`.

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].
        component : str
            ``"v"``, ``"w"`` or ``"phi"``.
        deriv : int
            Order of the x-derivative, 0 to 3.
        """
        check_component_deriv(component, deriv)
        # each part validates x and returns zeros for components it does not carry
        return np.concatenate([b.shapes(x, component, deriv) for b in self.parts], axis=1)
