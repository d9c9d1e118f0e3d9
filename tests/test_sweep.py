"""Speed sweeps: grid, metrics, onset speed, parallel runs, command line and bad input."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import railvib
from railvib import CaseError
from railvib.run.sweep import parse_vary, run_metrics, run_sweep


@pytest.fixture(scope="module")
def short_case():
    return railvib.example_case().with_overrides({"contact.one_sided": True, "output.field_every": 0})


def test_parse_vary():
    assert parse_vary("train.speed=40:60:10").values == (40.0, 50.0, 60.0)
    assert parse_vary("train.speed=40:45:10").values == (40.0,)
    assert parse_vary("contact.law=hertz,linear-hertz").values == ("hertz", "linear-hertz")
    assert parse_vary("solver.time_step=1e-4,5e-5").values == (1e-4, 5e-5)
    for bad, msg in (("train.speed=60:40:5", "empty range"), ("train.speed=40:60:0", "step"), ("train.speed=a:b:c", "numbers"), ("train.speed", "KEY="), ("contact.law=", "needs")):
        with pytest.raises(CaseError, match=msg):
            parse_vary(bad)


def test_unknown_vary_key_is_reported(short_case):
    with pytest.raises(CaseError, match="--vary train.sped"):
        run_sweep(short_case, [parse_vary("train.sped=40:60:10")])
    with pytest.raises(CaseError, match="contact.law"):
        run_sweep(short_case, [parse_vary("contact.law=hertz,nope")])


def test_sweep_grid_metrics_and_onset(short_case):
    axes = [parse_vary("train.speed=170:230:30"), parse_vary("contact.law=linear-hertz,hertz-lankarani-nikravesh")]
    ds = run_sweep(short_case, axes, workers=2)
    assert ds["peak_max_percent"].dims == ("train.speed", "contact.law", "wheelset")
    assert ds.sizes["train.speed"] == 3 and ds.sizes["wheelset"] == 12
    # metrics agree with a single run
    single = railvib.simulate(short_case.with_overrides({"train.speed": 200.0, "contact.law": "hertz-lankarani-nikravesh"}))
    m = run_metrics(single, (48.0, 70.0))
    sel = ds.sel({"train.speed": 200.0, "contact.law": "hertz-lankarani-nikravesh"})
    np.testing.assert_allclose(sel["peak_min_percent"].values, m["peak_min_percent"])
    # contact is lost at 230 m/s but not at 170 m/s, for both laws
    loss = (ds["contact_loss_count"] > 0).any("wheelset")
    assert not loss.sel({"train.speed": 170.0}).any() and loss.sel({"train.speed": 230.0}).all()
    onset = ds["contact_loss_onset_speed"]
    assert set(onset.values) <= {200.0, 230.0}
    assert (ds["contact_loss_duration"].sel({"train.speed": 230.0}) >= 0).all()


def test_sweep_command_line(tmp_path):
    subprocess.run([sys.executable, "-m", "railvib", "example", "stiffness-step", "--out", "c.toml"], cwd=tmp_path, check=True)
    proc = subprocess.run(
        [sys.executable, "-m", "railvib", "sweep", "c.toml", "--vary", "train.speed=190:230:20", "--vary", "contact.law=linear-hertz,hertz", "--set", "contact.one_sided=true", "--set", "output.field_every=0", "--out", "s.nc"],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "contact.law = hertz" in proc.stdout and "m/s" in proc.stdout
    ds = xr.load_dataset(tmp_path / "s.nc")
    assert "contact_loss_onset_speed" in ds and (tmp_path / "s.png").exists()
    replot = subprocess.run([sys.executable, "-m", "railvib", "plot", "s.nc", "--out", "figs"], cwd=tmp_path, capture_output=True, text=True)
    assert replot.returncode == 0 and (tmp_path / "figs" / "sweep.png").exists(), replot.stderr
    xr.Dataset({"x": ("a", [1.0])}).to_netcdf(tmp_path / "other.nc")
    other = subprocess.run([sys.executable, "-m", "railvib", "plot", "other.nc", "--out", "figs"], cwd=tmp_path, capture_output=True, text=True)
    assert other.returncode == 2 and "not a railvib result" in other.stderr and "Traceback" not in other.stderr
    bad = subprocess.run([sys.executable, "-m", "railvib", "sweep", "c.toml", "--vary", "train.speed=90:40:5"], cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode == 2 and "empty range" in bad.stderr and "Traceback" not in bad.stderr
    for extra, msg in ((["--workers", "-3"], "--workers"), (["--window", "200:300"], "--window"), (["--set", "train.speed=50"], "also given to --vary")):
        bad = subprocess.run([sys.executable, "-m", "railvib", "sweep", "c.toml", "--vary", "train.speed=90,100", *extra], cwd=tmp_path, capture_output=True, text=True)
        assert bad.returncode == 2 and msg in bad.stderr and "Traceback" not in bad.stderr, bad.stderr


def test_a_sweep_over_seeds_alone_and_a_resume_with_nothing_left(tmp_path):
    """--vary track.irregularity.seed alone writes its dataset and its figure (every realization
    against its seed); --resume with every case in the store runs none and says so."""
    subprocess.run([sys.executable, "-m", "railvib", "example", "irregular-track", "--out", "c.toml"], cwd=tmp_path, check=True)
    args = [sys.executable, "-m", "railvib", "sweep", "c.toml", "--vary", "track.irregularity.seed=1:3:1", "--set", "solver.end_time=0.4", "--set", "output.field_every=0", "--scheduler", "threads", "--out", "s.nc"]
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert (tmp_path / "s.png").stat().st_size > 10_000 and "3 runs" in proc.stdout
    again = subprocess.run([*args[:-4], "--scheduler", "processes", "--out", "s.nc", "--resume"], cwd=tmp_path, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert "0 runs" in again.stdout and "3 finished cases read back" in again.stdout and "nothing left to run" in again.stderr


def test_swept_values_get_the_warnings_the_base_case_gets():
    from railvib.run.sweep import swept_warnings

    case = railvib.example_case("transition-zone")
    found = swept_warnings(case, [parse_vary("track.supports.voids[0].gap=0.001,1.0"), parse_vary("train.speed=60,216")])
    assert any(w.startswith("track.supports.voids[0].gap = 1.0:") and "mm typed as m" in w for w in found), found
    assert any(w.startswith("train.speed = 216:") and "km/h" in w for w in found), found
    assert not any("gap = 0.001" in w for w in found)


def test_a_sweep_passes_its_run_warnings_on_once_with_the_cases():
    from railvib.run.sweep import run_warning_summary

    case = railvib.example_case().with_overrides(
        {"solver.end_time": 0.3, "output.field_every": 0, "train.wheel_defects": [{"kind": "wheel-flat", "wheelset": 1, "length": 0.06, "angle": 30.0}]}
    )
    ds = run_sweep(case, [parse_vary("train.speed=20,30")], workers=2)
    assert all("tension" in str(w) for w in ds["run_warnings"].values)
    summary = run_warning_summary(ds)
    assert any("tension" in line and "train.speed = 20" in line for line in summary), summary
    assert not any("never reach" in line for line in summary)  # the case's own warnings are said before the sweep


def test_the_case_store_gives_back_every_metric_as_it_was_written(tmp_path):
    """A finished case's metrics come back from its file with their values (NaN, infinities,
    the largest exact integers), types and shapes; a store written in the earlier layout (one
    variable per metric) is read too, so that --resume keeps its finished cases."""
    import netCDF4

    from railvib.run.store import CaseStore

    metrics = {
        "peak_max_percent": np.array([101.5, np.nan, 99.0, np.inf]),
        "contact_loss_count": np.array([0, 3, 2**53, 7], dtype=np.int64),
        "onset": np.float64(-np.inf),
        "newton_iterations_per_step": np.float64(1.25),
        "runs": np.int32(4),
        "lost": np.array([True, False, False, True]),
    }
    store = CaseStore(tmp_path / "cases")
    store.save("k", metrics, 1, "diverged at 0.2 s", "a warning")
    back, status, message, warnings = store.load("k")
    assert (status, message, warnings) == (1, "diverged at 0.2 s", "a warning")
    assert list(back) == list(metrics)
    for name, value in metrics.items():
        got = back[name]
        assert np.shape(got) == np.shape(value) and np.asarray(got).dtype == np.asarray(value).dtype, name
        np.testing.assert_array_equal(got, value)
    # the earlier layout
    with netCDF4.Dataset(store.path("old"), "w") as f:
        f.createDimension("wheelset", 4)
        f.createVariable("peak_max_percent", "f8", ("wheelset",))[...] = metrics["peak_max_percent"]
        f.createVariable("onset", "f8", ())[...] = 2.5
        f.setncatts({"status": 0, "message": "", "key": "old", "run_warnings": ""})
    old, status, _, _ = store.load("old")
    np.testing.assert_array_equal(old["peak_max_percent"], metrics["peak_max_percent"])
    assert (float(old["onset"]), status) == (2.5, 0)
