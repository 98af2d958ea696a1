"""Space frames: straight Euler-Bernoulli members joined rigidly at nodes in 3-D, meshed with
the space-frame element of :func:`flexdyn.beam.fem.frame_element`, with clamped nodes and
rigid bodies lumped at nodes; free vibration K phi = omega^2 M phi.

Each member runs from its start node to its end node along its local x axis; its local z axis
is the component of ``up`` normal to x (default the global Z axis, or the global Y axis for a
member along Z) and y = z x x. Bending in the local x-y plane uses the section's EIz, in x-z
EIy; torsion GJ and rhoIp, axial EA. Element matrices are rotated to global axes with
T = blockdiag(R, R, R, R), R the rows of the local axes in global coordinates, K_g = T^T K_l T
(Przemieniecki, 1968, *Theory of Matrix Structural Analysis*, ch. 6; Cook, Malkus, Plesha &
Witt, 2002, *Concepts and Applications of Finite Element Analysis*, ch. 2). Global nodal dofs
(u_X, u_Y, u_Z, theta_X, theta_Y, theta_Z) [m, rad]; frequencies [Hz]; SI units.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.fem import frame_element
from flexdyn.beam.section import BeamProperties
from flexdyn.errors import NonPhysicalError, ShapeError

__all__ = ["FrameMember", "SpaceFrame", "member_axes"]

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class FrameMember:
    """A straight member between two nodes of a :class:`SpaceFrame`.

    Parameters
    ----------
    start, end : int
        Node indices.
    props : BeamProperties
        Frame-kind section (EIz, EIy, rhoA; EA, GJ, rhoIp: a missing one contributes nothing,
        and the frame then needs supports for those motions). ``props.length`` is not used:
        the member's length is the distance between its nodes.
    n_elements : int
        Equal elements along the member.
    up : array_like, shape (3,), optional
        Direction whose component normal to the member is its local z axis.
    """

    start: int
    end: int
    props: BeamProperties
    n_elements: int = 8
    up: tuple[float, float, float] | None = None


def member_axes(a: ArrayLike, b: ArrayLike, up: ArrayLike | None = None) -> FloatArray:
    """Rows (x, y, z) of a member's local axes in global coordinates, (3, 3): x from ``a`` to
    ``b``, z the component of ``up`` normal to x (default global Z, or global Y when the member
    is along Z), y = z x x."""
    d = np.asarray(b, float) - np.asarray(a, float)
    n = float(np.linalg.norm(d))
    if not n > 0.0:
        raise NonPhysicalError(f"member: expected distinct end nodes, got {a} and {b}",
                               name="member", expected="length > 0", got=n)
    x = d / n
    if up is None:
        up = (0.0, 0.0, 1.0) if abs(x[2]) < 0.9 else (0.0, 1.0, 0.0)
    u = np.asarray(up, float)
    z = u - (u @ x) * x
    nz = float(np.linalg.norm(z))
    if nz < 1e-9 * max(1.0, float(np.linalg.norm(u))):
        raise NonPhysicalError(f"member: expected 'up' not parallel to the member axis {x}, "
                               f"got {u}", name="up", expected="not parallel", got=u.tolist())
    z /= nz
    return np.vstack([x, np.cross(z, x), z])


class SpaceFrame:
    """Assembled space frame (module docstring).

    Parameters
    ----------
    nodes : array_like, shape (k, 3)
        Node positions [m].
    members : sequence of FrameMember
        The members; interior element nodes are added along each.
    clamped : sequence of int
        Nodes with all six dofs held.
    bodies : mapping of int to (float, array_like), optional
        Rigid bodies lumped at nodes: node -> (mass [kg], (3, 3) inertia [kg m^2] about the node,
        global axes).

    Attributes
    ----------
    K, M : ndarray, shape (n, n)
        Stiffness and mass over the free dofs.
    positions : ndarray, shape (N, 3)
        Every node (given ones first, then the interior nodes of each member in order).
    """

    def __init__(self, nodes: ArrayLike, members: Sequence[FrameMember],
                 clamped: Sequence[int] = (0,),
                 bodies: Mapping[int, tuple[float, ArrayLike]] | None = None) -> None:
        P = np.asarray(nodes, float)
        if P.ndim != 2 or P.shape[1] != 3:
            raise ShapeError(f"nodes: expected shape (k, 3), got {P.shape}", name="nodes",
                             expected="(k, 3)", got=P.shape)
        k = len(P)
        pos = [p for p in P]
        elements = []  # (node a, node b, member)
        for i, m in enumerate(members):
            if not (0 <= m.start < k and 0 <= m.end < k):
                raise ShapeError(f"members[{i}]: expected node indices in 0..{k - 1}, got "
                                 f"({m.start}, {m.end})", name=f"members[{i}]",
                                 expected=f"0..{k - 1}", got=(m.start, m.end))
            if int(m.n_elements) < 1:
                raise ShapeError(f"members[{i}].n_elements: expected >= 1, got {m.n_elements}",
                                 name=f"members[{i}].n_elements", expected=">= 1",
                                 got=m.n_elements)
            chain = [m.start]
            for j in range(1, m.n_elements):
                pos.append(P[m.start] + (P[m.end] - P[m.start]) * j / m.n_elements)
                chain.append(len(pos) - 1)
            chain.append(m.end)
            elements += [(a, b, m) for a, b in zip(chain[:-1], chain[1:], strict=True)]
        self.positions = np.array(pos)
        n_all = 6 * len(pos)
        K = np.zeros((n_all, n_all))
        M = np.zeros((n_all, n_all))
        for a, b, m in elements:
            R = member_axes(self.positions[a], self.positions[b], m.up)
            T = np.kron(np.eye(4), R)
            le = float(np.linalg.norm(self.positions[b] - self.positions[a]))
            Ke, Me = frame_element(m.props, le)
            idx = np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6]
            K[np.ix_(idx, idx)] += T.T @ Ke @ T
            M[np.ix_(idx, idx)] += T.T @ Me @ T
        for node, (mass, J) in (bodies or {}).items():
            Jm = np.asarray(J, float)
            if not (0 <= node < k) or Jm.shape != (3, 3):
                raise ShapeError(f"bodies[{node}]: expected a given node and a (3, 3) inertia, "
                                 f"got node {node}, inertia shape {Jm.shape}",
                                 name=f"bodies[{node}]", expected="(3, 3)", got=Jm.shape)
            M[6 * node:6 * node + 3, 6 * node:6 * node + 3] += float(mass) * np.eye(3)
            M[6 * node + 3:6 * node + 6, 6 * node + 3:6 * node + 6] += Jm
        held = {6 * c + j for c in clamped for j in range(6)}
        self.free = np.array([d for d in range(n_all) if d not in held])
        self.K = K[np.ix_(self.free, self.free)]
        self.M = M[np.ix_(self.free, self.free)]
        self.n_nodes = len(pos)

    def frequencies_hz(self, n: int) -> FloatArray:
        """The ``n`` lowest natural frequencies [Hz], ascending.

        Raises
        ------
        NonPhysicalError
            The frame is not held against every rigid motion (K not positive definite).
        """
        w2, _ = self.modes(n)
        return np.sqrt(w2) / (2.0 * np.pi)

    def modes(self, n: int) -> tuple[FloatArray, FloatArray]:
        """The ``n`` lowest (omega^2 [rad^2/s^2], mode shapes (N, 6, n) at every node in global
        dofs, mass-normalised; held dofs zero).

        Solved as the inverted problem M phi = mu K phi for the largest mu = 1 / omega^2
        (scipy.linalg.eigh, ``subset_by_index``), which keeps the low modes accurate to
        round-off of their own size although the axial and torsion modes are far stiffer.
        """
        m = len(self.free)
        if not 1 <= n <= m:
            raise ShapeError(f"modes: expected 1 <= n <= {m}, got {n}", name="n",
                             expected=f"1..{m}", got=n)
        try:
            mu, V = scipy.linalg.eigh(self.M, self.K, subset_by_index=[m - n, m - 1])
        except np.linalg.LinAlgError as exc:
            raise NonPhysicalError("space frame: expected a frame held against every rigid "
                                   f"motion (K positive definite), got {exc}", name="clamped",
                                   expected="K positive definite", got=str(exc)) from exc
        w2 = 1.0 / mu[::-1]
        V = V[:, ::-1] / np.sqrt(mu[::-1])  # mass-normalised: phi^T M phi = 1
        full = np.zeros((6 * self.n_nodes, n))
        full[self.free] = V
        return w2, full.reshape(self.n_nodes, 6, n)
