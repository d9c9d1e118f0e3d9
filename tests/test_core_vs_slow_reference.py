"""The compiled core against the independent slow formulation (tests/slow_reference.py)."""

import numpy as np
import pytest

import railvib
from slow_reference import simulate_slow


@pytest.mark.parametrize("law", ["linear-hertz", "linear-hertz-damped"])
def test_core_matches_fully_assembled_formulation(reference_case, law):
    # 0.9 s: the first vehicle is on the track, the leading wheelset crosses the step at 50 m
    case = reference_case.with_contact_law(law).with_overrides({"solver.end_time": 0.9, "solver.time_step": 4e-4, "output.field_every": 0})
    n_steps = case.n_steps
    fast = railvib.simulate(case)
    slow = simulate_slow(case, n_steps)
    for name in ("contact_force", "wheelset_displacement", "rail_displacement_under_wheel"):
        a = getattr(fast, name)
        b = slow[name]
        assert a.shape == b.shape
        scale = np.abs(b).max()
        err = np.abs(a - b).max() / scale
        assert err < 1e-9, f"{name}: relative difference {err:.2e}"
