"""Hermite beam finite elements and the assembly of the track matrices.

Element DOFs are ``[w1, w1', w2, w2']``. Consistent mass, consistent foundation stiffness and
damping (the shape-function integral of the mass, exactly integrated over each foundation
segment within the element), Kelvin–Voigt rail damping ``mu * EJ * K_bending``.
Matrices are assembled over the free DOFs (clamped: w and w' held at both ends; pinned: w
held) in symmetric banded storage with half-bandwidth 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .track import Track

HALF_BANDWIDTH = 3

# 4-point Gauss-Legendre on [0, 1]: exact for the degree-6 products N_a N_b
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def hermite_shape(xi: np.ndarray | float, length: float) -> np.ndarray:
    """Shape functions N(xi) (shape (..., 4)) on an element of length ``length``."""
    xi = np.asarray(xi, dtype=float)
    return np.stack([1 - 3 * xi**2 + 2 * xi**3, length * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, length * (xi**3 - xi**2)], axis=-1)


def hermite_shape_dx(xi, length: float) -> np.ndarray:
    xi = np.asarray(xi, dtype=float)
    return np.stack([(6 * xi**2 - 6 * xi) / length, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / length, 3 * xi**2 - 2 * xi], axis=-1)


def hermite_shape_dxx(xi, length: float) -> np.ndarray:
    xi = np.asarray(xi, dtype=float)
    return np.stack([(12 * xi - 6) / length**2, (6 * xi - 4) / length, (6 - 12 * xi) / length**2, (6 * xi - 2) / length], axis=-1)


def element_bending_stiffness(length: float, bending_stiffness: float) -> np.ndarray:
    """EJ / l^3 [[12, 6l, -12, 6l], [6l, 4l^2, -6l, 2l^2], ...]."""
    l = length
    return bending_stiffness / l**3 * np.array(
        [[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2], [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l**2, -6 * l, 4 * l**2]]
    )


def element_consistent_mass(length: float, mass_per_length: float) -> np.ndarray:
    """m l / 420 [[156, 22l, 54, -13l], ...]."""
    l = length
    return mass_per_length * l / 420 * np.array(
        [[156, 22 * l, 54, -13 * l], [22 * l, 4 * l**2, 13 * l, -3 * l**2], [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l**2, -22 * l, 4 * l**2]]
    )


def shape_integral(length: float, a: float, b: float) -> np.ndarray:
    """int_a^b N^T N dx over the local sub-interval [a, b] (in metres from the element start)."""
    xs = a + (b - a) * _GAUSS_X
    n = hermite_shape(xs / length, length)
    return (b - a) * np.einsum("q,qa,qb->ab", _GAUSS_W, n, n)


@dataclass(frozen=True)
class TrackSystem:
    """Assembled track: banded matrices over the free DOFs and the DOF maps."""

    n_dof: int
    n_elements: int
    element_length: float
    element_dofs: np.ndarray  # (n_elements, 4), -1 where constrained
    node_dofs: np.ndarray  # (n_nodes, 2), -1 where constrained
    mass: np.ndarray  # (n_dof, 4) lower band
    damping: np.ndarray
    stiffness: np.ndarray
    bending_stiffness: float
    element_matrices: np.ndarray  # (n_elements, 3, 4, 4): stiffness, damping, mass of each element

    def sparse(self, which: str) -> sp.csr_matrix:
        """A matrix ('mass', 'damping', 'stiffness') as a full symmetric sparse matrix."""
        return band_to_sparse(getattr(self, which))

    @property
    def node_positions(self) -> np.ndarray:
        return np.arange(self.n_elements + 1) * self.element_length


def band_to_sparse(band: np.ndarray) -> sp.csr_matrix:
    n, w = band.shape
    p = w - 1
    rows, cols, vals = [], [], []
    for k in range(w):
        off = p - k
        i = np.arange(off, n)
        rows.append(i)
        cols.append(i - off)
        vals.append(band[off:, k])
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    lower = sp.coo_matrix((v, (r, c)), shape=(n, n))
    strict = sp.coo_matrix((v[r != c], (r[r != c], c[r != c])), shape=(n, n))
    return (lower + strict.T).tocsr()


def assemble_track(track: Track) -> TrackSystem:
    """Assemble mass, damping and stiffness of the track beam over its free DOFs."""
    n_el = track.n_elements
    l = track.length / n_el
    n_nodes = n_el + 1
    constrained = np.zeros((n_nodes, 2), dtype=bool)
    constrained[[0, -1], 0] = True
    if track.boundary == "clamped":
        constrained[[0, -1], 1] = True
    node_dofs = -np.ones((n_nodes, 2), dtype=np.int64)
    node_dofs[~constrained] = np.arange(int((~constrained).sum()))
    n_dof = int((~constrained).sum())
    element_dofs = np.stack([node_dofs[:-1, 0], node_dofs[:-1, 1], node_dofs[1:, 0], node_dofs[1:, 1]], axis=1)

    ej = track.bending_stiffness
    kb = element_bending_stiffness(l, ej)
    me = element_consistent_mass(l, track.mass_per_length)
    mu = track.rail.retardation_time
    p = HALF_BANDWIDTH
    mass = np.zeros((n_dof, p + 1))
    damping = np.zeros((n_dof, p + 1))
    stiffness = np.zeros((n_dof, p + 1))
    bounds = [(s.start, s.end, s.stiffness, s.damping) for s in track.foundation]
    element_matrices = np.zeros((n_el, 3, 4, 4))
    for e in range(n_el):
        x0, x1 = e * l, (e + 1) * l
        kf = np.zeros((4, 4))
        cf = np.zeros((4, 4))
        for start, end, k, c in bounds:
            a, b = max(start, x0), min(end, x1)
            if b > a + 1e-12 * l:
                integral = shape_integral(l, a - x0, b - x0)
                kf += k * integral
                cf += c * integral
        ke = kb + kf
        ce = cf + mu * kb
        element_matrices[e] = (ke, ce, me)
        dofs = element_dofs[e]
        for a_ in range(4):
            i = dofs[a_]
            if i < 0:
                continue
            for b_ in range(4):
                j = dofs[b_]
                if j < 0 or j > i:
                    continue
                slot = j - i + p
                mass[i, slot] += me[a_, b_]
                damping[i, slot] += ce[a_, b_]
                stiffness[i, slot] += ke[a_, b_]
    return TrackSystem(
        n_dof=n_dof,
        n_elements=n_el,
        element_length=l,
        element_dofs=element_dofs,
        node_dofs=node_dofs,
        mass=mass,
        damping=damping,
        stiffness=stiffness,
        bending_stiffness=ej,
        element_matrices=element_matrices,
    )


def locate(system: TrackSystem, x: float) -> tuple[int, float] | None:
    """(element, xi) of position x, or None off the track."""
    total = system.n_elements * system.element_length
    if not 0 <= x <= total:
        return None
    e = min(int(np.floor(x / system.element_length)), system.n_elements - 1)
    return e, min(max((x - e * system.element_length) / system.element_length, 0.0), 1.0)


def interpolation_vector(system: TrackSystem, x: float, derivative: int = 0) -> np.ndarray:
    """Vector ``n`` over the free DOFs with ``w^(derivative)(x) = n @ u``; zero off the track."""
    out = np.zeros(system.n_dof)
    loc = locate(system, x)
    if loc is None:
        return out
    e, xi = loc
    f = (hermite_shape, hermite_shape_dx, hermite_shape_dxx)[derivative](xi, system.element_length)
    for a, d in enumerate(system.element_dofs[e]):
        if d >= 0:
            out[d] += f[a]
    return out


def nodal_displacements(system: TrackSystem, u: np.ndarray) -> np.ndarray:
    """Displacement w at every node (constrained ones 0) from free-DOF vectors ``u`` (..., n_dof)."""
    u = np.asarray(u)
    d = system.node_dofs[:, 0]
    out = np.zeros(u.shape[:-1] + (len(d),))
    out[..., d >= 0] = u[..., d[d >= 0]]
    return out
