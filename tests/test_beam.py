"""Hermite element matrices and static beam solutions against closed forms."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from railvib.beam import (
    assemble_track,
    element_bending_stiffness,
    element_consistent_mass,
    hermite_shape,
    hermite_shape_dxx,
    interpolation_vector,
    shape_integral,
)
from conftest import uniform_track

GX, GW = np.polynomial.legendre.leggauss(6)


def gauss_integral(f, length):
    xs = 0.5 * (GX + 1)
    return 0.5 * length * sum(w * f(x) for x, w in zip(xs, GW))


@pytest.mark.parametrize("length", [0.25, 0.5, 1.3])
def test_element_matrices_equal_their_closed_forms(length):
    ej, m = 1.276e7, 120.42
    l = length
    kb_closed = ej / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l], [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
    m_closed = m * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l], [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])
    np.testing.assert_allclose(element_bending_stiffness(l, ej), kb_closed, rtol=1e-14)
    np.testing.assert_allclose(element_consistent_mass(l, m), m_closed, rtol=1e-14)
    # and both are the Galerkin integrals of the Hermite shape functions
    kb_int = gauss_integral(lambda x: ej * np.outer(hermite_shape_dxx(x, l), hermite_shape_dxx(x, l)), l)
    m_int = gauss_integral(lambda x: m * np.outer(hermite_shape(x, l), hermite_shape(x, l)), l)
    np.testing.assert_allclose(kb_int, kb_closed, rtol=1e-12, atol=1e-9 * abs(kb_closed).max())
    np.testing.assert_allclose(m_int, m_closed, rtol=1e-12, atol=1e-12 * abs(m_closed).max())
    np.testing.assert_allclose(shape_integral(l, 0, l), m_closed / m, rtol=1e-12, atol=1e-15)


def test_rigid_body_modes_carry_no_strain_energy_and_full_mass():
    l, ej, m = 0.5, 1.0e7, 100.0
    kb = element_bending_stiffness(l, ej)
    translation = np.array([1.0, 0.0, 1.0, 0.0])
    rotation = np.array([0.0, 1.0, l, 1.0])  # w = x
    assert np.abs(kb @ translation).max() < 1e-6
    assert np.abs(kb @ rotation).max() < 1e-6
    assert translation @ element_consistent_mass(l, m) @ translation == pytest.approx(m * l, rel=1e-14)


@pytest.mark.parametrize("a_frac", [0.3, 0.5])
def test_clamped_beam_point_load_matches_euler_bernoulli(a_frac):
    """Clamped-clamped span without foundation: w(a) = P a^3 b^3 / (3 EJ L^3); Hermite
    elements are exact at the nodes and reproduce the cubic deflection inside elements."""
    length, p_load = 10.0, 1.0e5
    track = uniform_track(length=length, element_length=0.5, stiffness=0.0)
    system = assemble_track(track)
    ej = track.bending_stiffness
    a = a_frac * length
    b = length - a
    f = p_load * interpolation_vector(system, a)
    u = spla.spsolve(system.sparse("stiffness").tocsc(), f)
    w_exact = p_load * a**3 * b**3 / (3 * ej * length**3)
    assert interpolation_vector(system, a) @ u == pytest.approx(w_exact, rel=1e-10)
    # deflection elsewhere (left of the load): w(x) = P b^2 x^2 (3 a L - x (3a + b)) / (6 EJ L^3)
    for x in (0.7, 1.3, 2.2):
        exact = p_load * b**2 * x**2 * (3 * a * length - x * (3 * a + b)) / (6 * ej * length**3)
        assert interpolation_vector(system, x) @ u == pytest.approx(exact, rel=1e-10)


def test_pinned_ends_leave_rotations_free():
    track = uniform_track(length=10.0, element_length=1.0, boundary="pinned")
    system = assemble_track(track)
    assert system.n_dof == 2 * 11 - 2
    assert system.node_dofs[0, 0] == -1 and system.node_dofs[0, 1] >= 0
    clamped = assemble_track(uniform_track(length=10.0, element_length=1.0))
    assert clamped.n_dof == 2 * 11 - 4
