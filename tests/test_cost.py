"""The cost guard: a run's memory and time are estimated before it starts, within a factor of
a few of what it really takes, and a run beyond the limits is refused by the key that drives
it, unless --force is given."""

import json
import subprocess
import sys

import pytest

import railvib

pytestmark = pytest.mark.filterwarnings("ignore::railvib.errors.RailvibWarning")
from railvib.run import cost
from railvib.cli import main
from railvib.errors import CaseError


@pytest.mark.parametrize("name", ["stiffness-step", "zhai-track", "newton-clark"])
def test_the_estimated_model_size_is_the_cores(name):
    case = railvib.example_case(name).with_overrides({"solver.end_time": 0.01})
    est = cost.estimate(case)
    result = railvib.simulate(case)
    # the rail's two DOFs a node, a sleeper a support, the absorbing layers and the vehicles
    assert abs(est.n_dof - result.n_dof) <= 0.1 * result.n_dof, (est.n_dof, result.n_dof)


def test_the_estimated_memory_and_time_follow_a_fine_mesh():
    """A 5 mm mesh: the cached columns of the inverse step matrix dominate (each wheel DOF's
    response over the reach of the step's effective foundation); the peak memory of a fresh
    process and the solver's time lie within a factor of three of the estimate."""
    case = {"track.element_length": 0.005, "solver.end_time": 0.2, "output.field_every": 0}
    probe = (
        "import json, resource, railvib; from railvib.run import cost\n"
        f"c = railvib.example_case('stiffness-step').with_overrides({case!r})\n"
        "e = cost.estimate(c); r = railvib.simulate(c)\n"
        "print(json.dumps([e.memory, e.column_bytes, e.seconds, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0, r.solver_seconds]))\n"
    )
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", probe], capture_output=True, text=True, check=True).stdout
    memory, columns, seconds, peak, solver = json.loads(out.strip().splitlines()[-1])
    assert columns > 0.5 * (memory - cost._BASE_MEMORY)
    assert memory / 3 < peak < 3 * memory, (memory, peak)
    # a loaded machine is slower than the calibration, never much faster
    assert seconds / 3 < solver < 10 * seconds, (seconds, solver)


def test_the_estimate_grows_with_the_keys_that_drive_it(reference_case):
    base = cost.estimate(reference_case)
    finer = cost.estimate(reference_case.with_overrides({"track.element_length": 0.125}))
    shorter = cost.estimate(reference_case.with_overrides({"solver.time_step": 5e-5}))
    assert 1.5 < finer.seconds / base.seconds < 8 and finer.memory > base.memory
    assert 1.6 < shorter.seconds / base.seconds < 2.4 and abs(shorter.n_steps - 2 * base.n_steps) <= 1


@pytest.mark.parametrize(
    "options, field",
    [
        (["--set", "track.element_length=0.001"], "track.element_length"),  # columns: about 50 GB
        (["--set", "solver.time_step=1e-7"], "solver.time_step"),  # 17 million recorded steps
        (["--set", "solver.time_step=5e-8", "--set", "track.element_length=0.01", "--set", "output.every=100000", "--set", "output.field_every=0"], "solver.time_step"),  # about 3 hours
    ],
)
def test_a_run_beyond_the_limits_is_refused_by_its_driving_key(options, field, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    main(["example", "stiffness-step", "--out", "case.toml"])
    capsys.readouterr()
    rc = main(["run", "case.toml", "--out", "r.nc", *options])
    err = capsys.readouterr().err
    assert rc == 2, err
    line = [ln for ln in err.splitlines() if ln.startswith("railvib: error:")][0]
    assert line.startswith(f"railvib: error: {field} = ") and "--force" in line and "DOF" in line, line
    assert not (tmp_path / "r.nc").exists()


def test_force_goes_on_where_the_guard_would_refuse(reference_case, monkeypatch):
    monkeypatch.setattr(cost, "MAX_SECONDS", 1e-3)
    with pytest.raises(CaseError, match="solver.time_step.*--force"):
        cost.check(reference_case)
    assert cost.check(reference_case, force=True).seconds > 1e-3


def test_a_sweep_is_refused_by_its_costliest_value_and_by_its_total(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    main(["example", "stiffness-step", "--out", "case.toml"])
    capsys.readouterr()
    rc = main(["sweep", "case.toml", "--vary", "track.element_length=0.5,0.001", "--out", "s.nc", "--workers", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "railvib: error: track.element_length = 0.001" in err and "largest case" in err, err
    monkeypatch.setattr(cost, "MAX_SWEEP_SECONDS", 30.0)
    rc = main(["sweep", "case.toml", "--vary", "train.speed=40:140:1", "--out", "s.nc", "--workers", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "railvib: error: --vary = '101 cases'" in err and "--force" in err, err
    assert not (tmp_path / "s.nc").exists()
