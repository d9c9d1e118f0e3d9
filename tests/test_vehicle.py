"""The 10-DOF vehicle on rigid track: natural frequencies against the closed-form roots of the
two-mass quartics, and the static wheelset loads."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

import railvib


def quartic_roots(k11, k12, k22, m1, m2):
    """omega^2 of det([[k11 - m1 w2, k12], [k12', k22 - m2 w2]]) = 0 with k12 k12' given as product."""
    a = m1 * m2
    b = -(k11 * m2 + k22 * m1)
    c = k11 * k22 - k12
    disc = np.sqrt(b * b - 4 * a * c)
    return np.sort([(-b - disc) / (2 * a), (-b + disc) / (2 * a)])


@pytest.fixture
def vehicle(reference_case):
    return reference_case.train.vehicles[0]


def fixed_wheelset_eigenvalues(veh):
    m, _, k = veh.matrices()
    keep = [0, 1, 2, 3, 4, 5]
    w2 = sla.eigh(k[np.ix_(keep, keep)], m[np.ix_(keep, keep)], eigvals_only=True)
    return np.sort(w2)


def test_bounce_pitch_and_bogie_pitch_frequencies(vehicle):
    v = vehicle
    ks, kp = v.secondary_stiffness, v.primary_stiffness
    Mc, Jc, Mb, Jb, lc, lb = v.body_mass, v.body_pitch_inertia, v.bogie_mass, v.bogie_pitch_inertia, v.half_bogie_distance, v.half_wheelbase
    # body bounce with both bogies in phase: Mc z'' + 2ks(z - zb) = 0, Mb zb'' + ks(zb - z) + 2kp zb = 0
    bounce = quartic_roots(2 * ks, (2 * ks) * ks, ks + 2 * kp, Mc, Mb)
    # body pitch with bogies in antiphase: Jc phi'' + 2ks lc (lc phi - zb) = 0, Mb zb'' + ks (zb - lc phi) + 2kp zb = 0
    pitch = quartic_roots(2 * ks * lc**2, (2 * ks * lc) * (ks * lc), ks + 2 * kp, Jc, Mb)
    bogie_pitch = 2 * kp * lb**2 / Jb
    expected = np.sort(np.concatenate([bounce, pitch, [bogie_pitch, bogie_pitch]]))
    np.testing.assert_allclose(fixed_wheelset_eigenvalues(v), expected, rtol=1e-10)
    # the familiar figures: body bounce near 0.6 Hz for this vehicle
    assert 0.3 < np.sqrt(bounce[0]) / (2 * np.pi) < 1.5


def test_free_vibration_in_the_time_loop_has_the_body_bounce_frequency(reference_case, vehicle):
    """The coupled stepper, vehicle standing on rigid track (before x = 0): a body bounce
    initial velocity oscillates at the lowest closed-form frequency."""
    v = dataclasses.replace(vehicle, count=1, secondary_damping=0.0, primary_damping=0.0)
    case = reference_case.with_overrides({"train.speed": 0.0, "train.start_position": -10.0, "solver.end_time": 20.0, "solver.time_step": 2e-3, "output.sections": [], "output.field_every": 0})
    case = dataclasses.replace(case, train=dataclasses.replace(case.train, vehicles=(v,)))
    m, _, k = v.matrices()
    v0 = np.zeros(10)
    v0[0] = 0.01
    res = railvib.simulate(case, railvib.InitialState(vehicle_velocity=v0))
    z = res.vehicle_displacement[:, 0]
    t = res.time
    crossings = t[1:][(z[:-1] < 0) & (z[1:] >= 0)]
    f_measured = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    ks, kp = v.secondary_stiffness, v.primary_stiffness
    w2 = quartic_roots(2 * ks, (2 * ks) * ks, ks + 2 * kp, v.body_mass, v.bogie_mass)
    # the wheelsets sit on stiff contact springs instead of being held: a shift far below 1e-3
    assert f_measured == pytest.approx(np.sqrt(w2[0]) / (2 * np.pi), rel=2e-3)


def test_static_loads(vehicle):
    q = vehicle.static_loads(9.81)
    expected = 9.81 * (vehicle.body_mass / 4 + vehicle.bogie_mass / 2 + vehicle.wheelset_mass)
    np.testing.assert_allclose(q, expected, rtol=1e-12)
    assert expected == pytest.approx(136.11e3, rel=1e-4)
    assert q.sum() == pytest.approx(9.81 * (vehicle.body_mass + 2 * vehicle.bogie_mass + 4 * vehicle.wheelset_mass), rel=1e-12)


def test_mixed_train_layout(reference_case, vehicle):
    train = dataclasses.replace(
        reference_case.train,
        vehicles=(dataclasses.replace(vehicle, count=2), railvib.MovingMass(mass=1000.0, pitch=5.0), railvib.MovingLoad(load=5e4)),
    )
    lay = train.layout()
    np.testing.assert_allclose(lay.offsets, [0, 2.5, 17.5, 20, 25, 27.5, 42.5, 45, 50, 55])
    assert list(lay.dofs) == [6, 7, 8, 9, 16, 17, 18, 19, 20, -1]
    assert lay.static_loads[-2] == pytest.approx(9810.0)
    assert lay.static_loads[-1] == 5e4
