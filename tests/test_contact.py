"""Contact-law parameters of MODEL.md section 5, for every law in the registry."""

import math

import numpy as np
import pytest

import railvib
from railvib.contact import CONTACT_LAWS, hertz_constant, linearized_hertz_stiffness


def test_reference_derived_values(reference_case):
    res = railvib.simulate(reference_case.with_contact_law("linear-hertz-damped").with_overrides({"solver.end_time": 1e-3}))
    assert res.static_load[0] == pytest.approx(136.11e3, rel=1e-4)
    assert res.contact_stiffness[0] / 2 == pytest.approx(1.264e9, rel=1e-3)
    assert res.contact_damping[0] / 2 == pytest.approx(1.248e5, rel=1e-3)


def test_linearized_stiffness_is_the_hertz_tangent():
    """k_H of Esveld equals dF/d(delta) of F = C_H delta^1.5 at the static wheel load."""
    e_mod, nu, rw, rr, q = 2.1e11, 0.3, 0.46, 0.3, 68055.0
    c_h = hertz_constant(e_mod, nu, rw, rr)
    delta0 = (q / c_h) ** (2 / 3)
    assert 1.5 * c_h * math.sqrt(delta0) == pytest.approx(linearized_hertz_stiffness(q, e_mod, nu, rw, rr), rel=1e-12)


@pytest.mark.parametrize("name", sorted(CONTACT_LAWS))
def test_every_law_gives_static_load_at_zero_compression_and_consistent_derivatives(name, reference_case):
    law = CONTACT_LAWS[name]
    p = law.wheel_parameters(reference_case.contact, 68055.0, 1200.0, 0.46, 0.3)
    assert law.force(p, 68055.0, 0.0, 0.0) == pytest.approx(68055.0)
    kd = law.derivatives(p, 1e-5, 0.01)
    h = 1e-9
    fd = (law.force(p, 68055.0, 1e-5 + h, 0.01) - law.force(p, 68055.0, 1e-5 - h, 0.01)) / (2 * h)
    assert fd == pytest.approx(kd[0], rel=1e-5)
    assert p.damping > 0 if law.damped else p.damping == 0


def test_explicit_parameters_override_the_formulas(reference_case):
    case = reference_case.with_overrides({"contact.law": "linear-hertz-damped", "contact.stiffness": 1e9, "contact.damping": 5e4, "solver.end_time": 1e-3})
    res = railvib.simulate(case)
    np.testing.assert_allclose(res.contact_stiffness, 2e9)
    np.testing.assert_allclose(res.contact_damping, 1e5)


def test_section_moment_at_a_node_is_the_mean_of_both_elements(reference_case):
    """Fixed sections on nodes read w'' as the mean of the adjacent elements, the same value
    as the whole-track field at that node."""
    case = reference_case.with_overrides({"solver.end_time": 0.9, "output.field_every": 1, "output.sections": [25.0, 50.5]})
    res = railvib.simulate(case)
    for s, x in enumerate(case.output.sections):
        node = int(round(x / case.track.element_length))
        np.testing.assert_allclose(res.bending_moment[:, s], res.bending_moment_field[:, node], rtol=1e-9, atol=1e-9 * np.abs(res.bending_moment_field).max())
