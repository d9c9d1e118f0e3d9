"""Output selection and decimation change what is kept, never the solution."""

import numpy as np

import railvib


def test_decimation_and_selection_keep_the_same_solution(reference_case):
    case = reference_case.with_overrides({"solver.end_time": 0.5, "output.field_every": 10})
    full = railvib.simulate(case)
    thin = railvib.simulate(case.with_overrides({"output.every": 25, "output.vehicles": False, "output.sections": [50.5], "output.field_every": 0}))
    np.testing.assert_array_equal(thin.time, full.time[::25])
    np.testing.assert_array_equal(thin.contact_force, full.contact_force[::25])
    np.testing.assert_array_equal(thin.track_displacement[:, 0], full.track_displacement[::25, 2])
    assert thin.vehicle_displacement.shape == (len(thin.time), 0)
    assert thin.track_displacement_field.shape[0] == 0 and full.track_displacement_field.shape[0] == 501
    # minima and contact-loss events are taken at every step, whatever is recorded
    np.testing.assert_array_equal(thin.min_contact_force, full.min_contact_force)
    assert thin.n_dof == full.n_dof
    ds = thin.to_xarray()
    assert ds.sizes["vehicle_dof"] == 0 and ds.sizes["time"] == len(thin.time)
