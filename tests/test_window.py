"""The co-moving window (``track.window``): only the line near the train is modelled; elements
enter ahead and leave behind, read from the line definition at their positions. The results
equal a run on the whole line, and the line's length does not enter the cost."""

import dataclasses
import warnings

import numpy as np
import pytest

import railvib
from railvib.config import to_dict
from railvib.case import case_from_dict
from railvib.errors import CaseError, RailvibWarning
from conftest import uniform_track


def windowed(case, ahead=30.0, behind=30.0, slack=20.0):
    track = dataclasses.replace(case.track, window=railvib.Window(ahead=ahead, behind=behind, slack=slack))
    return dataclasses.replace(case, track=track, output=dataclasses.replace(case.output, field_every=0)).validate()


def long_reference(length=300.0, damping_scale=1.0):
    """The reference study on a longer line: the stiffness step at mid-line, sections around it."""
    c = railvib.example_case("stiffness-step")
    half = 0.5 * length
    segs = tuple(
        dataclasses.replace(s, start=0.0 if i == 0 else half, end=half if i == 0 else length, damping=s.damping * damping_scale) for i, s in enumerate(c.track.foundation)
    )
    c = dataclasses.replace(c, track=dataclasses.replace(c.track, length=length, foundation=segs))
    return c.with_overrides({"output.field_every": 0, "output.sections": [0.25 * length, half - 0.5, half + 0.5, 0.75 * length]})


def compare(full, win, inside):
    q = full.static_load
    force = np.abs(win.contact_force - full.contact_force)[inside] / q
    rel = lambda a, b: np.abs(a - b).max() / np.abs(b).max()
    return {
        "force": force.max(),
        "section_displacement": rel(win.track_displacement, full.track_displacement),
        "section_moment": rel(win.bending_moment, full.bending_moment),
        "deflection_envelope": rel(win.track_displacement_max, full.track_displacement_max),
        "moment_envelope": rel(win.bending_moment_max, full.bending_moment_max),
    }


def test_the_reference_study_on_a_window_equals_the_full_run():
    """The study as shipped (a 70 m train on 100 m: the window never fits inside the line, it is
    clipped at its ends) and the same train on a 300 m line with an undamped foundation (only the
    rail's damping: waves run far), where the window of +-30 m lies inside the line for most of the
    run. Contact forces within 1e-3 of the static load; sections and envelopes along the line
    within 2e-3 of their largest values."""
    c = railvib.example_case("stiffness-step").with_overrides({"output.field_every": 0})
    full, win = railvib.simulate(c), railvib.simulate(windowed(c))
    d = compare(full, win, slice(None))
    assert max(d.values()) < 1e-3, d
    assert win.window_shifts >= 2
    c = long_reference(300.0, damping_scale=0.0)
    full, win = railvib.simulate(c), railvib.simulate(windowed(c))
    x = full.wheelset_position
    inside = (x[:, -1] - 30.0 >= 0.0) & (x[:, 0] + 30.0 + 20.0 <= c.track.length)
    assert inside.mean() > 0.45
    d = compare(full, win, inside)
    assert d["force"] < 1e-3, d
    assert max(d.values()) < 2e-3, d
    assert win.n_dof < 0.75 * full.n_dof and win.window_shifts > 5
    # the dynamic part of the forces is large: the comparison is not of two static solutions
    assert np.ptp(full.contact_force_percent[inside]) > 20.0


def test_line_length_does_not_enter_the_run():
    """The same train over the same first kilometres of a 1 km and a 10 km line: the window has
    the same DOFs, moves the same number of times and gives the same forces to round-off."""
    out = {}
    for length in (1000.0, 10000.0):
        track = dataclasses.replace(uniform_track(length=length, element_length=0.25, stiffness=1.3e8, damping=2e5), window=railvib.Window())
        case = railvib.Case(
            track=track,
            train=railvib.example_case("stiffness-step").train,
            solver=railvib.Solver(time_step=2e-4, end_time=1.5),
            output=railvib.Output(preset="summary", sections=(60.0,)),
        )
        out[length] = railvib.simulate(case)
    a, b = out[1000.0], out[10000.0]
    assert a.n_dof == b.n_dof and a.window_shifts == b.window_shifts > 3
    assert a.n_dof < 2000  # the window's (190 m with its layers), not the line's 8,000 (1 km) or 80,000 (10 km)
    np.testing.assert_allclose(b.contact_force, a.contact_force, rtol=0, atol=1e-9 * a.static_load.max())
    np.testing.assert_allclose(b.track_displacement, a.track_displacement, rtol=0, atol=1e-12)
    # envelopes along the line: the passed part equals, the rest of the line is at rest
    n = len(a.track_displacement_max)
    np.testing.assert_allclose(b.track_displacement_max[:n], a.track_displacement_max, rtol=0, atol=1e-12)
    assert np.all(b.track_displacement_max[n:] == 0.0)
    reached = b.node_positions <= 60.0 * 1.5 + 60.0
    assert np.all(b.track_displacement_max[reached][20:] > 0)


def long_transition(length=240.0):
    """The transition-zone example on a longer line (soft before mid-line, stiff after a 10 m
    cosine ramp, three hanging sleepers 6 m before it)."""
    c = railvib.example_case("transition-zone")
    d = to_dict(c)
    half = 50.1 + 0.6 * round((0.5 * length - 50.1) / 0.6)  # the voids move by whole spacings
    d["track"]["length"] = length
    segs = d["track"]["supports"]["segments"]
    segs[0]["end"] = segs[1]["start"] = half
    segs[1]["end"] = length
    shift = half - 50.1
    for v in d["track"]["supports"]["voids"]:
        v["start"] += shift
        v["end"] += shift
    d["output"]["sections"] = [half - 6.3, half, half + 25.0]
    d["output"]["supports"] = [43.5 + shift, 44.1 + shift, half]
    d["output"]["field_every"] = 0
    return case_from_dict(d).validate()


def test_a_window_over_a_discrete_track_with_hanging_sleepers_equals_the_full_run():
    c = long_transition()
    full, win = railvib.simulate(c), railvib.simulate(windowed(c))
    x = full.wheelset_position
    inside = (x[:, -1] - 30.0 >= 0.0) & (x[:, 0] + 50.0 <= c.track.length)
    d = compare(full, win, inside)
    assert d["force"] < 1e-3, d
    assert max(d.values()) < 2e-3, d
    fs, ws = full.supports, win.supports
    np.testing.assert_array_equal(ws.gap_closures, fs.gap_closures)
    assert fs.gap_closures.sum() > 0
    rel = lambda a, b: np.abs(a - b).max() / np.abs(b).max()
    for q in ("pad_force", "ballast_force", "sleeper_displacement"):
        assert rel(ws.envelope[q]["max"], fs.envelope[q]["max"]) < 2e-3, q  # along the line
        assert rel(ws.history[q], fs.history[q]) < 2e-3, q  # at the recorded supports
    np.testing.assert_array_equal(ws.event_support, fs.event_support)
    np.testing.assert_allclose(ws.event_close_time, fs.event_close_time, atol=2e-4)


def test_window_input_that_cannot_work_is_refused_by_name():
    c = windowed(railvib.example_case("stiffness-step"))
    with pytest.raises(CaseError) as err:
        railvib.simulate(c, railvib.InitialState(track_displacement=np.zeros(10)))
    assert err.value.field == "initial_state.track_displacement"
    # a preset's snapshots are left out quietly, a case's own are refused (test_bad_input)
    full = dataclasses.replace(c, output=railvib.Output(preset="full")).validate()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = railvib.simulate(dataclasses.replace(full, solver=dataclasses.replace(full.solver, end_time=0.05)))
    assert r.track_state_displacement.shape[0] == 0


@pytest.mark.parametrize("start", [-150.0, -8.0])
def test_a_train_starting_before_a_clamped_line_meets_the_window_at_its_start(start):
    """The train still far before the line (on rigid track): the window waits at x = 0 with at
    least two cells, and the run equals the full one."""
    c = railvib.example_case("stiffness-step").with_overrides({"output.field_every": 0, "train.start_position": start, "solver.end_time": (100.0 - start) / 60.0})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        full, win = railvib.simulate(c), railvib.simulate(windowed(c))
    assert np.abs(win.contact_force - full.contact_force).max() < 1e-9 * full.static_load.max()
    assert win.window_shifts >= 2


@pytest.mark.parametrize("key", ["ahead", "behind", "slack"])
def test_a_window_far_longer_than_the_line_is_clipped_to_it(key):
    """track.window.<key> = 1000 km on the 100 m reference line with absorbing ends: the window is
    clipped to the stretch the train runs over (a few thousand DOF, not millions) and the forces
    equal the default window's to round-off."""
    base = railvib.example_case().with_overrides({"track.ends": "absorbing", "output.field_every": 0, "solver.end_time": 0.3})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RailvibWarning)
        ref = railvib.simulate(base.with_overrides({"track.window.ahead": 30.0}))
        res = railvib.simulate(base.with_overrides({f"track.window.{key}": 1e6}))
    assert res.n_dof < 3000
    assert np.abs(res.contact_force - ref.contact_force).max() < 1e-9 * ref.static_load[0]
